"""Thesis Chapter 3: stable torque optimization along a Cartesian path: the method records MTN
(3.10)-(3.12), MTND (3.23)-(3.26), MBP (3.13)-(3.22), MBPD (3.27) (:mod:`~labkit.ch3.methods`), the
closed loop of Sec. 3.2-3.3 (:mod:`~labkit.ch3.loop`: (3.1) per sample, solved by (3.8), τ = M q̈ + n
(3.1b)), the indices of Sec. 3.5 (:mod:`~labkit.ch3.metrics`), the tracking tasks (3.28)-(3.33)
(:mod:`~labkit.ch3.tasks`) and how labkit chose their starts (:mod:`~labkit.ch3.research`)."""
