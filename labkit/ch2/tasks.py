"""Named Cartesian tasks of thesis Ch. 2 (``labkit plan --task NAME``; ``--task list``) in the one
task registry (:mod:`labkit.tasks`): a :class:`labkit.tasks.Task` plus the velocity-limit setting,
the thesis' best parameters per method (:mod:`labkit.thesis`) and, where (2.29)'s defaults do not
settle, ``--auto-q0``'s. The directions and centres of the UR10 and LWR paths, which the thesis
does not print, are labkit's choices (each task's ``note``).

Example:
    >>> from labkit.ch2.tasks import get
    >>> t = get("planar3r", "line")
    >>> t.title.split(":")[0], t.thesis_tf["acc"], t.params["pgv"]  # Table 2.1's δ = 0.005 per Δs sample
    ('Thesis (2.33)', 0.384, {'delta': 5.0})
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from labkit import methods
from labkit import tasks as registry
from labkit import thesis
from labkit.ch2.methods import thesis_delta
from labkit.errors import InputError, Param, UnknownNameError

CHAPTER = 2


@dataclass(frozen=True)
class Ch2Task(registry.Task):
    """A Ch. 2 task: the common fields plus the velocity-limit setting and the thesis' values."""

    velocity_limits: bool = True  #: False: torque bounds only (Table 2.1)
    #: the best parameters the thesis reports per method, PGV's δ in labkit's units (those of (2.12))
    params: dict = field(default_factory=dict)
    auto_q0: bool = False  #: the thesis found q0 with (2.29) for this task
    #: δ1, damping (D = d·I), t_max of (2.29) for ``auto_q0`` where labkit.ch2.start.AUTO_Q0's do not settle
    auto_q0_params: dict = field(default_factory=dict)

    @property
    def thesis_tf(self) -> dict:
        """t_f* [s] the thesis prints per method for this task."""
        return dict(self.thesis.get("tf", {}))

    @property
    def description(self) -> str:
        return self.title + (f". {self.note}" if self.note else "")

    def summary(self) -> dict:
        d = super().summary()
        d.update(description=self.description, velocity_limits=self.velocity_limits,
                 auto_q0=self.auto_q0, auto_q0_params=dict(self.auto_q0_params),
                 thesis_params=self.params, thesis_tf=self.thesis_tf)
        return d


def _thesis_params(row: dict) -> dict:
    """A row's parameters in labkit's units: a ``per_step`` one (PGV's δ, Table 2.1) as the gain of the equation."""
    p = dict(row["params"])
    for k in methods.get(row["method"]).traits.get("per_step", ()):
        if k + "_per_step" in p:
            p[k] = thesis_delta(p.pop(k + "_per_step"))
    return p


def _table(table: dict, task: str) -> tuple[dict, dict]:
    """(params, t_f) per method of one task of Table 2.5 / 2.7."""
    rows = table[task]
    return {m: dict(p) for m, (p, _) in rows.items()}, {m: tf for m, (_, tf) in rows.items()}


def _register_table_task(table: dict, name: str, **fields) -> None:
    """A task of Table 2.5 / 2.7 under its own name there, with the table's parameters and t_f."""
    params, tf = _table(table, name)
    registry.register(Ch2Task(name=name, chapter=CHAPTER, params=params,
                              thesis={"tf": tf, "table": table["source"]}, **fields))


# -- the 3R arm: path (2.33), Table 2.1 ------------------------------------------------------------
_T21 = {r["method"]: r for r in thesis.TABLE_2_1["rows"] if r["params"].get("delta_per_step") != 0.0}
_LINE = thesis.PATH_2_33
registry.register(Ch2Task(
    name="line", robot="planar3r", chapter=CHAPTER,
    title=f"Thesis (2.33): straight line x(s) = ({_LINE['a']:g} s, {_LINE['b']:g} − s) m, 1.25 m long, from "
          f"(0, {_LINE['b']:g}) to ({_LINE['a']:g}, {_LINE['b'] - 1:g}); q0 = (π/4, π/4, π/4), torque bounds only "
          f"(Table 2.1)",
    note="f(q0) = (0, 1.2071) is 7.1 mm above the path start: labkit keeps both as the thesis prints them "
         "and reports the initial task error (see --shift-path, --auto-q0)",
    spec={"type": "line", "p0": [0.0, _LINE["b"]], "p1": [_LINE["a"], round(_LINE["b"] - 1.0, 12)]},
    q0=tuple(_LINE["q0"]), velocity_limits=_LINE["velocity_limits"],
    params={m: _thesis_params(r) for m, r in _T21.items()},
    thesis={"tf": {m: r["tf"] for m, r in _T21.items()}, "table": thesis.TABLE_2_1["source"]},
    source="Sec. 2.4, eq. (2.33), Table 2.1 (PGV δ = 0.005 per Δs = 0.001 step = 5 in (2.12))",
    # not (2.29) in the thesis; δ1 = 1, D = 2..10 still creep at 20 s, δ1 = D = 10 settle (ACC γ = 0.8,
    # both readings, γ = 1, 1.3); t_max = 40 s leaves a margin
    auto_q0_params={"delta1": 10.0, "damping": 10.0, "t_max": 40.0},
))

# -- UR10: Tables 2.4-2.5 -------------------------------------------------------------------------
_UR10_Q0 = thesis.TABLE_2_4["rows"][0][1]  # q0(a)
_UR10_X0 = [0.30841298, 0.50605702, 0.99737457]  # f(q0(a)) of labkit's UR10 model
_L = thesis.UR10_PATHS["line_length"]
_R = thesis.UR10_PATHS["circle_radius"]
_register_table_task(
    thesis.TABLE_2_5, "line", robot="ur10",
    title=f"{_L:g} m straight line from x0 = f(q0(a)) ≈ (0.308, 0.506, 0.997) m downwards and outwards along "
          f"(0, 0.6, −0.8); q0 = q0(a) of Table 2.4; torque and velocity limits",
    note="the direction is labkit's choice: the thesis gives only the length",
    spec={"type": "line", "p0": list(_UR10_X0),
          "p1": [_UR10_X0[0], _UR10_X0[1] + round(0.6 * _L, 12), _UR10_X0[2] - round(0.8 * _L, 12)]},
    q0=tuple(_UR10_Q0), source="Sec. 2.4, Tables 2.4-2.5", auto_q0=True,
)
_register_table_task(
    thesis.TABLE_2_5, "circle", robot="ur10",
    title=f"circle of radius R = {_R:g} m in the xz-plane (normal +y), through x0 = f(q0(a)) ≈ (0.308, 0.506, "
          f"0.997) m, traversed once; q0 = q0(a) of Table 2.4 (the thesis used (2.29)); torque and velocity "
          f"limits",
    note=f"the centre {_R:g} m below x0 is labkit's choice",
    spec={"type": "circle", "center": [_UR10_X0[0], _UR10_X0[1], _UR10_X0[2] - _R],
          "normal": [0.0, 1.0, 0.0], "start": list(_UR10_X0)},
    q0=tuple(_UR10_Q0), source="Sec. 2.4, Table 2.5", auto_q0=True,
)

# -- KUKA LWR IV: Tables 2.6-2.7 ------------------------------------------------------------------
_LWR = thesis.LWR_PATHS
_x0 = list(_LWR["line_x0"])
_register_table_task(
    thesis.TABLE_2_7, "line", robot="lwr4",
    title=f"{_LWR['line_length']:g} m straight line from x0 = ({', '.join(f'{v:g}' for v in _x0)}) m along +x, "
          f"to ({_x0[0] + _LWR['line_length']:g}, {_x0[1]:g}, {_x0[2]:g}); q0 = q0(a) of Table 2.6 (f(q0) is 2.1 mm "
          f"from x0); torque and velocity limits",
    note="the direction is labkit's choice: the thesis gives only the length and x0",
    spec={"type": "line", "p0": _x0, "p1": [round(_x0[0] + _LWR["line_length"], 12), _x0[1], _x0[2]]},
    q0=tuple(thesis.TABLE_2_6["rows"][0][1]), source="Sec. 2.4, Tables 2.6-2.7", auto_q0=True,
)
_ra, _rb = _LWR["ellipse_axes"]
_e0 = list(_LWR["ellipse_x0"])
_register_table_task(
    thesis.TABLE_2_7, "ellipse", robot="lwr4",
    title=f"ellipse with semi-axes {_ra:g} m (along x) and {_rb:g} m (along y) in the horizontal plane "
          f"z = {_e0[2]:g} m, starting at x0 = ({', '.join(f'{v:g}' for v in _e0)}) m on the end of its major "
          f"axis; q0 = ({', '.join(f'{v:.2f}' for v in _LWR['ellipse_q0'])}); torque and velocity limits",
    note=f"the centre ({_e0[0] - _ra:g}, {_e0[1]:g}, {_e0[2]:g}) and the plane are labkit's choice: the thesis "
         f"gives the axes, x0 and q0 only; it does not say whether {_ra:g}/{_rb:g} are semi-axes",
    spec={"type": "ellipse", "center": [_e0[0] - _ra, _e0[1], _e0[2]], "major_axis_dir": [1.0, 0.0, 0.0],
          "a": _ra, "b": _rb, "normal": [0.0, 0.0, 1.0]},
    q0=tuple(_LWR["ellipse_q0"]), source="Sec. 2.4, Table 2.7",
)


# the reconstructed setups of Tables 2.4-2.7 (named variants of the tasks above)
from labkit.ch2 import fitted as _fitted  # noqa: E402,F401


def names(robot: str | None = None) -> list[str]:
    """Task names, as ``robot/name`` when no robot is given."""
    if robot is None:
        return [f"{r}/{t}" for r in registry.robots(CHAPTER) for t in registry.names(r, CHAPTER)]
    from labkit.model.robot import spec

    return registry.names(spec(robot).name, CHAPTER)


def get(robot: str, name: str) -> Ch2Task:
    """The task ``name`` of ``robot`` (UnknownNameError lists the tasks that exist)."""
    from labkit.model.robot import spec

    key = spec(robot).name
    if key not in registry.robots(CHAPTER):
        raise InputError(f"{key} has no Ch. {CHAPTER} task; {registry.elsewhere(key, CHAPTER)}",
                         hint=("or give it a path (", Param("path"), "; docs/task-file.md)"), name="robot",
                         value=key, expected=f"a robot with Ch. {CHAPTER} tasks")
    return registry.get(key, name, CHAPTER)


def listing() -> list[dict]:
    return registry.listing(CHAPTER)


def help_text() -> str:
    """One line per robot (for ``labkit plan --help``)."""
    return registry.help_text(CHAPTER)


def thesis_tf(res) -> Optional[dict]:
    """The t_f* the thesis prints for the setting of a plan (a :class:`labkit.ch2.plan.PlanResult`),
    or None: the plan must be of a registered task on its built-in robot, with the thesis' own
    parameters of the method (those the thesis states; the reading of (2.17) may be either, the
    caller compares both), the full bounds and the thesis' sample Δs. {"tf", "source", "diff_%"}.

    Example:
        >>> from types import SimpleNamespace as NS
        >>> from labkit import methods
        >>> from labkit.model.robot import load
        >>> acc = methods.get("acc")
        >>> res = NS(robot=load("planar3r"), task="line", method_record=acc, params=acc.make_params(
        ...          {"gamma": 0.8, "delta2": 0.1, "delta1_max": 100, "null_damping": 0.5}), tau_scale=1.0,
        ...          qd_scale=1.0, ds=0.001, velocity_limits=False, tf=0.3868)
        >>> d = thesis_tf(res)
        >>> d["tf"], d["source"], round(d["diff_%"], 2)
        (0.384, 'Table 2.1', 0.73)
    """
    from labkit.thesis import DS

    rob, name = res.robot, res.method_record.name
    if getattr(getattr(rob, "spec", None), "source_file", "") or not isinstance(res.task, str):
        return None
    try:
        task = get(rob.name, res.task)
    except InputError:
        return None
    tf, given = task.thesis_tf.get(name), task.params.get(name)
    source = task.thesis.get("table", task.source)
    if (res.tau_scale, res.qd_scale) != (1.0, 1.0):
        tf, source = _scaled_tf(task, name, res.tau_scale, res.qd_scale)
    if tf is None or given is None:
        return None
    same = all(math.isclose(float(getattr(res.params, k)), float(v), rel_tol=1e-9) for k, v in given.items())
    if not (same and math.isclose(res.ds, DS) and bool(res.velocity_limits) == bool(task.velocity_limits)):
        return None
    return {"tf": tf, "source": source, "diff_%": 100.0 * (res.tf / tf - 1.0)}


def _scaled_tf(task: Ch2Task, method: str, tau_scale: float, qd_scale: float) -> tuple:
    """(t_f*, source) the thesis prints under downrated bounds, or (None, None): ACC on the LWR line of Table 2.7
    (and its reconstructions) at 95 % q̇_max and a row's τ_max share (Table 2.8), line and ellipse at 95 % of both."""
    if method != "acc" or task.thesis.get("table") != thesis.TABLE_2_7["source"]:
        return None, None
    base = task.thesis.get("base", task.name)  # a reconstructed task is its base task's experiment
    if base == "line" and math.isclose(qd_scale, 0.95):
        for pct, tf, _ in thesis.TABLE_2_8:
            if math.isclose(tau_scale, pct / 100.0):
                return tf, "Table 2.8"
    if math.isclose(tau_scale, thesis.LWR_95["scale"]) and math.isclose(qd_scale, thesis.LWR_95["scale"]):
        return thesis.LWR_95["tf"].get(base), thesis.LWR_95["source"]
    return None, None


__all__ = ["Ch2Task", "get", "names", "listing", "help_text", "thesis_tf", "UnknownNameError"]
