"""Simulation apart from the math: :mod:`~labkit.sim.plant` (the PyBullet plant under torque control
and the model plant that integrates the Pinocchio dynamics), :mod:`~labkit.sim.render` (headless
frames, strobes, GIF and MP4) and :mod:`~labkit.sim.replay` (the offline HTML replay of a run)."""
