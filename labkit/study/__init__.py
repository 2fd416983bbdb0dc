"""Studies over many plans: the sweeps, the fair tuning and the comparison procedure of thesis
Sec. 2.4 ("the best values are searched on a discretized grid by evaluating a large number of
simulations", Figs. 2.3, 2.11-2.12, Tables 2.3-2.7).

One module a job:

* :mod:`~labkit.study.axes`: the grid axes (a method parameter from its record, or the τ/q̇
  fractions), parsed from ``gamma=0:1.5:31`` and checked against the parameter's range;
* :mod:`~labkit.study.problem`: one plan's settings as data a worker process can receive, and
  :func:`~labkit.study.problem.evaluate`, which plans one point and returns its row;
* :mod:`~labkit.study.causes`: why a point has no t_f (TOPP infeasible, Q_γ not a valid
  weight, the path left the workspace, singular, ...), read from the error's type and fields;
* :mod:`~labkit.study.explain`: why a plan takes the time it takes (joint path length, the
  bound that saturates and for how long, null-space motion);
* :mod:`~labkit.study.runner`: where the points run: in this process, on the local cores
  (``concurrent.futures``) or on a Dask distributed cluster (the optional extra ``cluster``);
* :mod:`~labkit.study.store`: rows written as they finish (CSV and JSON lines), so an
  interrupted sweep keeps them and a resumed one skips them;
* :mod:`~labkit.study.sweep`: ``labkit sweep``; :mod:`~labkit.study.tune`: ``labkit tune``
  (a grid, then a coordinate search, within a budget of plans, the same for every method);
  :mod:`~labkit.study.compare`: ``labkit compare`` (the Fig. 2.3 procedure for any start and goal).
"""
