"""Thesis Chapter 3: stable torque optimization along a Cartesian path.

- :mod:`~labkit.ch3.methods`: one record per method, MTN (3.10)-(3.12), MTND (3.23)-(3.26),
  MBP (3.13)-(3.22), MBPD (3.27), each reaching its exercise step through ``labkit.impl``;
- :mod:`~labkit.ch3.loop`: the closed loop of Sec. 3.2-3.3 (one LQ problem (3.1) per sample,
  solved by (3.8), τ = M q̈ + n (3.1b) applied to the plant);
- :mod:`~labkit.ch3.metrics`: the indices of Sec. 3.5 (mean torque norm of Tables 3.1-3.3, the
  late peak of Fig. 3.3, the oscillation of Figs. 3.7, 3.12);
- :mod:`~labkit.ch3.tasks`: the tracking tasks of Sec. 3.5 as data (path, timing law
  (3.28)-(3.33), controller, method parameters), and tasks from a TOML task file;
- :mod:`~labkit.ch3.research`: how labkit chose the starts the thesis does not print.
"""
