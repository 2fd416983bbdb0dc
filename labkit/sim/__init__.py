"""Simulation apart from the math: :mod:`~labkit.sim.plant` (PyBullet under torque control and three
plants on the Pinocchio model), :mod:`~labkit.sim.render` (frames, strobes, GIF, MP4), :mod:`~labkit.sim.replay`
(the offline HTML replay). :data:`PLANTS` says what each plant integrates over T_s; it lives here, without
PyBullet or Pinocchio, so ``--help`` reads it cheaply (the classes: :data:`labkit.sim.plant.PLANT_CLASSES`)."""

#: the plants by the name ``--plant`` takes, with what each integrates over one sample T_s
PLANTS = {
    "pybullet": "PyBullet, one semi-implicit Euler step",
    "model": "Pinocchio, the same step",
    "zoh": "RK4 sub-steps under the held torque",
    "kinematic": "the commanded q̈ integrated, no dynamics",
}
