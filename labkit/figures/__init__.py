"""Every figure, a module a family: :mod:`~labkit.figures.ch2` (phase plane, strobe, normalized
velocities and torques), :mod:`~labkit.figures.plan` (the figures of one plan),
:mod:`~labkit.figures.execute` (planned against executed, Figs. 2.16-2.21),
:mod:`~labkit.figures.compare` (the optimum and the methods, Figs. 2.8-2.10, 2.12),
:mod:`~labkit.figures.sweep` (Fig. 2.11) and :mod:`~labkit.figures.ch3` (Ch. 3 norms, joints,
strobes and preview sweeps)."""
