"""Thesis Ch. 2: time-optimal motion along a Cartesian path, in two steps (Fig. 2.2): the methods PGV
(2.12), WPV (2.15), ACC (2.28) (:mod:`~labkit.ch2.methods`) from a start (:mod:`~labkit.ch2.start`)
give the joint path q(s) (:mod:`~labkit.ch2.joint_path`), TOPP the minimum time along it under
(2.3)-(2.8) (:mod:`~labkit.ch2.topp`); :mod:`~labkit.ch2.plan` runs both, :mod:`~labkit.ch2.limits`
reports joint ranges, :mod:`~labkit.ch2.collocation` is the global PTP reference (2.31)-(2.35) and
:mod:`~labkit.ch2.tasks` holds the thesis' tasks (Tables 2.1, 2.4-2.7)."""
