"""Thesis Ch. 2: time-optimal motion along a Cartesian path, in two steps (Fig. 2.2).

* :mod:`~labkit.ch2.methods`: the redundancy-resolution methods PGV (2.12), WPV (2.15), ACC (2.28),
  one record each (parameters, label, colour, the exercise functions they call);
* :mod:`~labkit.ch2.start`: where the motion starts (q0 as given, the path shifted, or (2.29));
* :mod:`~labkit.ch2.joint_path`: step 1, the joint path q(s) by RK4 over s;
* :mod:`~labkit.ch2.topp`: step 2, the minimum time along q(s) under (2.3)-(2.8) (TOPP-RA);
* :mod:`~labkit.ch2.plan`: both steps for one task (``labkit plan``);
* :mod:`~labkit.ch2.limits`: joint ranges along the path (reported, not imposed);
* :mod:`~labkit.ch2.collocation`: the global minimum-time PTP reference (2.31)-(2.35);
* :mod:`~labkit.ch2.tasks`: the thesis' Ch. 2 tasks (Tables 2.1, 2.4-2.7).
"""
