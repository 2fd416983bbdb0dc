"""The Cartesian tracking tasks of thesis Sec. 3.5 in :mod:`labkit.tasks`, the thesis' parameters as
defaults. A :class:`TrackTask` is a path (``[path]``), a rest-to-rest timing law (3.28)-(3.33)
(``[timing]``), q0, the controller (``[controller]``: T_s and the PD gains of (3.12)) and the methods'
parameters (``[method]``: shared values and a sub-table per method). What the thesis leaves out is
labkit's choice, in each ``note`` (how: :mod:`labkit.ch3.research`); ``half-circle-fit``, ``line-fit``,
``circle-fit`` are the setups reconstructed for Tables 3.1-3.3 (:mod:`labkit.ch3.reconstruct`).

Example:
    >>> task = get("planar3r-hs", "long")
    >>> round(task.length, 4), round(task.tf, 3), task.ts
    (1.1738, 1.822, 0.001)
    >>> task.method_params("mtnd"), task.method_params("mtn")
    ({'damping': 10.0}, {})
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from labkit import tasks as registry
from labkit import thesis
from labkit.errors import InputError, UnknownNameError
from labkit.tasks import Task, translate_spec

CHAPTER = 3
#: the controller settings a task file may leave out: the thesis' LWR values (Sec. 3.5)
CONTROLLER_DEFAULTS = {"ts": thesis.CH3_LWR["ts"], "kp": thesis.CH3_LWR["kp"], "kd": thesis.CH3_LWR["kd"]}


@dataclass(frozen=True, kw_only=True)
class TrackTask(Task):
    """A Ch. 3 tracking task (see the module docstring); gains as scalars: K = k I."""

    timing: dict  #: timing-law spec: law = "trapezoid" | "bang-bang" and v_max, a_max or t_f
    controller: dict  #: ts [s], kp, kd of (3.12)
    #: method parameters: values for every method that has them, and per-method tables by name
    method: dict = field(default_factory=dict)
    #: the robot's task ``labkit track`` runs when none is named
    default: bool = False

    @cached_property
    def _path(self):
        return Task.path(self)

    def path(self):
        """The Cartesian path x(s) (built once)."""
        return self._path

    @cached_property
    def law(self):
        """The timing law σ(t) (3.31) along the path's arc length."""
        from labkit.paths.timing import law_from_spec

        return law_from_spec(dict(self.timing), self.length)

    @property
    def length(self) -> float:
        return float(self._path.length)

    @property
    def tf(self) -> float:
        return float(self.law.tf)

    @property
    def ts(self) -> float:
        return float(self.controller["ts"])

    @property
    def kp(self):
        return self.controller["kp"]

    @property
    def kd(self):
        return self.controller["kd"]

    def method_params(self, name: str) -> dict:
        """The values this task sets for method ``name``: the shared ones it has, updated by its own table."""
        from labkit.methods import get

        known = set(get(name).param_names())
        out = {k: v for k, v in self.method.items() if not isinstance(v, dict) and k in known}
        out.update(self.method.get(name.lower(), {}))
        return out

    def desired(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x_d, ẋ_d, ẍ_d (3.28)-(3.29) at the times ``t``, (N, m) each; outside [0, t_f] the end points at rest."""
        from labkit.paths.timing import desired

        t = np.atleast_1d(np.asarray(t, float))
        x, xd, xdd = desired(self._path, self.law, t)
        return np.atleast_2d(x), np.atleast_2d(xd), np.atleast_2d(xdd)

    def starting_at(self, q0, robot, shift_path: bool = False) -> "TrackTask":
        """The same task from ``q0``; ``shift_path`` translates the path to x(0) = f(q0) (same arc length, same law)."""
        q0 = tuple(float(v) for v in q0)
        spec = self.spec
        if shift_path:
            spec = translate_spec(self.spec, robot.fk(np.asarray(q0)) - self._path.x(0.0))
        return dataclasses.replace(self, q0=q0, spec=spec)

    def summary(self) -> dict:
        return {**super().summary(), "timing": dict(self.timing), "controller": dict(self.controller),
                "method": {k: dict(v) if isinstance(v, dict) else v for k, v in self.method.items()},
                "tf": self.tf, "length": self.length}


def names(robot: str | None = None) -> list[str]:
    """The Ch. 3 task names of ``robot`` (or "robot task" for every robot)."""
    if robot is None:
        return [f"{t.robot} {t.name}" for t in registry.of_chapter(CHAPTER)]
    return registry.names(_robot_name(robot), CHAPTER)


def robots() -> list[str]:
    return registry.robots(CHAPTER)


def all_tasks() -> list[TrackTask]:
    return registry.of_chapter(CHAPTER)


def _robot_name(robot: str) -> str:
    from labkit.model.robot import spec

    return spec(robot).name


def get(robot: str, task: str) -> TrackTask:
    """The task registered for ``robot`` under ``task`` (e.g. ``get("planar3r-hs", "long")``)."""
    rname = _robot_name(robot)
    try:
        return registry.get(rname, task, CHAPTER)
    except UnknownNameError as e:
        if rname == "planar3r" and e.kind.startswith("robot"):
            # the Ch. 2 arm (0.5 m / 1 kg) has no Ch. 3 task: the thesis tracks with the heavier one
            e.args = (f"{e.args[0]} (the 3R arm of Ch. 3 is planar3r-hs)",)
        raise


def default_task(robot: str) -> str:
    """The task ``labkit track`` runs on ``robot`` unnamed: the one marked ``default``, else its first."""
    name = _robot_name(robot)
    found = [t for t in all_tasks() if t.robot == name]
    if not found:
        said = f"{name} has no Ch. {CHAPTER} task; {registry.elsewhere(name, CHAPTER)}" + (
            " (the 3R arm of Ch. 3 is planar3r-hs)" if name == "planar3r" else "")
        raise UnknownNameError(f"robot with Ch. {CHAPTER} tasks", robot, robots(),
                               plural=f"robots with Ch. {CHAPTER} tasks", said=said)
    return next((t for t in found if t.default), found[0]).name


def _renamed(e: InputError, where: str) -> InputError:
    """The error ``e`` of a parameter check, naming the value by where it was written."""
    return InputError(name=f"{where} {e.name}", value=e.value, expected=e.expected)


def check_method_table(table: dict, prefix: str = "") -> dict:
    """A Ch. 3 ``[method]`` table: optional ``name``, values shared by the methods that have them, a
    sub-table per method (``[method.mtnd]``); every key a parameter in range, an error naming it as
    written (``prefix`` + ``[method.mtnd] damping``). Returns the table without ``name``."""
    from labkit.ch3.methods import chapter_methods, method as get_method

    methods = chapter_methods()
    out = {}
    for k, v in table.items():
        if k == "name":
            continue
        if isinstance(v, dict):
            m = get_method(k, name=f"{prefix}[method.{k}]")
            try:
                m.make_params(v)
            except InputError as e:
                raise _renamed(e, f"{prefix}[method.{k}]") from None
            out[m.name] = dict(v)
            continue
        having = [m for m in methods if k in m.param_names()]
        if not having:
            allowed = sorted({p for m in methods for p in m.param_names()})
            raise InputError(name=f"{prefix}[method] {k}", value=v,
                             expected="a parameter of a Ch. 3 method: " + ", ".join(allowed)
                             + " (or a table [method.NAME] of one method's values)")
        try:
            having[0].make_params({k: v})  # the range check, by the first method that has it
        except InputError as e:
            raise _renamed(e, f"{prefix}[method]") from None
        out[k] = v
    return out


# -- the registered tasks -----------------------------------------------------------------------
# 3R (Hollerbach & Suh case), _NOTE_3R; of the starts showing every claim, q0 is one where MBP also has
# the lowest mean torque, as the thesis reports. The points are f(q0), f(q0) + L (1, 1)/√2 computed once
# (test_ch3_tasks checks them against fk).
Q0_3R = (math.pi, math.pi / 2, -2 * math.pi / 3)
DIR_3R = (1.0, 1.0)
_P0_3R = [-1.8660254037844388, -0.49999999999999994]

_NOTE_3R = ("planar3r-hs: the thesis prints neither q0 nor the direction. The 45° line (Δx = Δy = 0.2 / "
            "0.83 m) is inferred from L1 = 0.2√2, L2 = 0.83√2 and a_max = √2 (1 m/s² per axis); "
            "q0 = (π, π/2, −2π/3) was chosen by a scripted grid search (labkit.ch3.research.search_3r) "
            "as a start where all the claims of Sec. 3.5 show.")



def _common(robot: str, q0: tuple, c: dict, damping_next: str = "damping_next", damping: str = "damping",
            gains: dict | None = None, sub: dict | None = None, **timing) -> dict:
    """The fields a robot's Ch. 3 tasks share, from its record ``c`` in :mod:`labkit.thesis` (``CH3_*``): the
    timing law (``timing``: values other than the record's v_max, a_max), the controller (``gains``: another
    record's kp, kd) and the shared method values (``sub``: per-method tables)."""
    gains = gains or c
    return dict(robot=robot, chapter=CHAPTER, q0=q0,
                timing={"law": c["law"], **(timing or {"v_max": c["v_max"], "a_max": c["a_max"]})},
                controller={"ts": c["ts"], "kp": gains["kp"], "kd": gains["kd"]},
                method={"preview": c["preview"], "damping": c[damping], "damping_next": c[damping_next],
                        "wk": c["weights"][0], "wk1": c["weights"][1], **(sub or {})})


#: a_max = √2 (printed 1.4142): 1 m/s² along each axis of the 45° line
_COMMON_3R = _common("planar3r-hs", Q0_3R, thesis.CH3_3R, damping_next="damping", a_max=math.sqrt(2.0))

registry.register(TrackTask(
    name="short", title="3R planar arm, short line L = 0.2828 m, bang-bang a_max = √2",
    spec={"type": "line", "p0": _P0_3R, "p1": [-1.6660254037844389, -0.29999999999999993]},
    source="Sec. 3.5, Figs. 3.1-3.2", note=_NOTE_3R,
    thesis={"figure": "Fig. 3.2", "task_error": "order 1e-4 m"}, **_COMMON_3R))

registry.register(TrackTask(
    name="long", title="3R planar arm, long line L = 1.1738 m, bang-bang a_max = √2",
    spec={"type": "line", "p0": _P0_3R, "p1": [-1.036025403784439, 0.3299999999999999]}, default=True,
    source="Sec. 3.5, Figs. 3.1, 3.3-3.4", note=_NOTE_3R, **_COMMON_3R,
    thesis={"figure": "Fig. 3.3", "task_error": "order 1e-4 m"}))

# UR10 / LWR starts (the thesis prints none): the home pose (q0(a), Tables 2.4 / 2.6) is far from a
# null-space rest and every method would start with a violent swing, so q0 is where it settles holding
# f(home) under MTND (D = 10 I, 10 s, model plant; research.settle_start).
Q0_UR10 = (0.7403, -0.2906, -1.1742, -2.9084, -1.5525)
Q0_LWR = (-0.5578, 1.9693, 0.0196, 1.7259, 2.3962, 0.1938)

_UR = thesis.CH3_UR10
# the half circle in the horizontal plane through f(q0), its centre R = 0.6 m from f(q0) towards the
# base axis: it sweeps around the base at constant height (points as computed once from fk(Q0_UR10))
registry.register(TrackTask(
    name="half-circle", title="UR10 half circle R = 0.6 m (1.885 m), trapezoid v_max = a_max = 0.2 (t_f = 10.4 s)",
    spec={"type": "arc", "center": [-0.0038243224074554494, -0.00627520846869678, 0.9973754617484377],
          "start": [0.30841964609848377, 0.5060759446788902, 0.9973754617484377],
          "angle": math.pi, "normal": [0.0, 0.0, 1.0]},
    # the thesis gives no task gains for the UR10: the LWR's (same V-REP setup at T_s = 10 ms)
    **_common("ur10", Q0_UR10, _UR, "damping_mbpd", "damping_mbpd", gains=thesis.CH3_LWR,
              sub={"mtnd": {"damping": _UR["damping_mtnd"]}}),
    source="Sec. 3.5, Figs. 3.5-3.9, Table 3.1",
    note="ur10: the thesis gives no q0, centre or task gains. q0 = the settled home pose "
         "(labkit.ch3.research.settle_start), the half circle in the horizontal plane through f(q0) "
         "with its centre 0.6 m towards the base axis; Kp = 300, Kd = 50 (the thesis' LWR gains, "
         "same V-REP setup at T_s = 10 ms).",
    thesis={"table": thesis.TABLE_3_1["source"], "mean_tau_norm": thesis.TABLE_3_1["mean_tau_norm"],
            "peak_tau_norm": thesis.TABLE_3_1["peak_tau_norm"]}))

_LWR_P0 = [-0.39974684763951984, 0.24799926853483675, 0.3003353290815749]  # f(Q0_LWR)
_LWR_COMMON = _common("lwr4", Q0_LWR, thesis.CH3_LWR)
_LWR_NOTE = ("lwr4: the thesis gives no q0 or placement. q0 = the settled home pose "
             "(labkit.ch3.research.settle_start); the line runs 0.5 m along −y, the circle's centre "
             "is 0.2 m from f(q0) at 45° in the horizontal plane (of the 8 directions tried, ones "
             "where every method completes and MTN's oscillation stands out; the other directions "
             "run into the workspace boundary or the wrist alignment q6 ≈ 0).")

registry.register(TrackTask(
    name="line", title="LWR line 0.5 m, trapezoid v_max = a_max = 0.2 (t_f = 3.5 s)",
    spec={"type": "line", "p0": _LWR_P0, "p1": [_LWR_P0[0], -0.2520007314651632, _LWR_P0[2]]},
    source="Sec. 3.5, Figs. 3.10-3.13, Table 3.2", note=_LWR_NOTE,
    thesis={"table": thesis.TABLE_3_2["source"], "mean_tau_norm": thesis.TABLE_3_2["mean_tau_norm"],
            "experiment": thesis.TABLE_3_2["experiment"]},
    **_LWR_COMMON))

registry.register(TrackTask(
    name="circle", title="LWR circle R = 0.2 m (1.256 m), trapezoid v_max = a_max = 0.2 (t_f = 7.28 s)",
    spec={"type": "arc", "center": [-0.25832549140221034, 0.38942062477214623, _LWR_P0[2]],
          "start": _LWR_P0, "angle": 2 * math.pi, "normal": [0.0, 0.0, 1.0]},
    source="Sec. 3.5, Figs. 3.14-3.17, Table 3.3",
    # which joints leave their limits, and how far, the scenarios say from the runs (scenarios/ch3.py)
    note=_LWR_NOTE,
    thesis={"table": thesis.TABLE_3_3["source"], "mean_tau_norm": thesis.TABLE_3_3["mean_tau_norm"],
            "experiment": thesis.TABLE_3_3["experiment"]},
    **_LWR_COMMON))


# -- the reconstructed setups (labkit.ch3.reconstruct) ---------------------------------------------
# As `python -m labkit.ch3.reconstruct` computed them (tests/cli/test_scenarios_ch3.py holds them to a
# fresh search; task files examples/ch3_*_fit.toml). The thesis ran these on V-REP's static mode.
_FIT_NOTE = ("reconstructed (labkit.ch3.reconstruct): {unknown} = {z:.4f} m fitted to the thesis' MBPD "
             "mean ‖τ‖ of {table}; q0 = where the start point settles under MTND; labkit reproduce {tag} "
             "shows the held-out numbers.")

_FITS = (  # (robot, base task, title, q0, spec, the unknown, its fitted value, table, scenario)
    ("ur10", "half-circle",
     "UR10 half circle R = 0.6 m about the base axis at z = 0.328 m (reconstructed for Table 3.1)",
     (0.7582578452, 0.9081475347, -2.1214971378, -2.5856689403, -1.6427892545),
     {"type": "arc", "center": [0.0, 0.0, 0.3282196497225389],
      "start": [0.3122439685011215, 0.5123511531405419, 0.3282196497225389], "angle": math.pi,
      "normal": [0.0, 0.0, 1.0]},
     "the height of the half circle's plane (its centre on the base axis)", 0.32821964973170087, "Table 3.1",
     "table-3.1"),
    ("lwr4", "line", "LWR line 0.5 m along −y from (−0.4, 0.25, 0.400) (reconstructed for Table 3.2)",
     (-0.5610158121, 1.7204326773, 0.023204387, 1.5189852556, 2.5366148814, 0.2725381381),
     {"type": "line", "p0": [-0.3999999744240548, 0.2499999833381186, 0.39968944065726353],
      "p1": [-0.3999999744240548, -0.2500000166618814, 0.39968944065726353]},
     "the height of the line's start (−0.4, 0.25, z)", 0.39968943799848583, "Table 3.2", "table-3.2"),
    ("lwr4", "circle", "LWR circle R = 0.2 m from (−0.4, 0.25, 0.224) (reconstructed for Table 3.3)",
     (-0.561026124, 2.1595715316, 0.0173848245, 1.8403519605, 2.2999380023, 0.1542255739),
     {"type": "arc", "center": [-0.2585786407824995, 0.39142135431723263, 0.22391881437541142],
      "start": [-0.399999997019809, 0.24999999807992315, 0.22391881437541142], "angle": 2 * math.pi,
      "normal": [0.0, 0.0, 1.0]},
     "the height of the circle's start (−0.4, 0.25, z)", 0.22391881306801092, "Table 3.3", "table-3.3"),
)
for _robot, _base, _title, _q0, _spec, _unknown, _z, _table, _tag in _FITS:
    registry.register(dataclasses.replace(get(_robot, _base), name=f"{_base}-fit", title=_title, q0=_q0, spec=_spec,
                                          note=_FIT_NOTE.format(unknown=_unknown, z=_z, table=_table, tag=_tag)))


# -- tasks from a TOML task file ------------------------------------------------------------------
def from_task_file(tf, robot) -> TrackTask:
    """The tracking task of a :class:`labkit.paths.taskfile.TaskFile` on ``robot``: path, ``[timing]`` (required),
    ``[controller]`` (:data:`CONTROLLER_DEFAULTS`), ``[method]``, q0 (home); errors name the file's key."""
    from labkit.paths.timing import LAWS, law_from_spec
    from labkit.tasks import check_q0

    if not tf.timing:
        raise InputError(name=tf.key("timing"), value=None,
                         expected=f"a [timing] table for labkit track: law = one of {', '.join(LAWS)}, with "
                                  "two of v_max, a_max, t_f (trapezoid) or one of a_max, t_f (bang-bang)")
    try:
        law = law_from_spec(dict(tf.timing), tf.path.length)
    except InputError as e:
        raise _renamed(e, tf.key("timing")) from None
    controller = {**CONTROLLER_DEFAULTS, **tf.controller}
    method = check_method_table(tf.method, prefix=f"{tf.source}: ")
    q0 = check_q0(robot, tf.robot["q0"], tf.key("robot", "q0")) if "q0" in tf.robot else robot.home
    speed = (f"v_max = {law.v_max:g} m/s, " if math.isfinite(law.v_max) else "") + f"a_max = {law.a_max:.4g} m/s²"
    return TrackTask(
        name=tf.stem, robot=robot.name, chapter=CHAPTER,
        title=f"task file {Path(tf.source).name}: {tf.path_spec['type']} {tf.path.length:.4g} m, "
              f"{tf.timing['law']} {speed} (t_f = {law.tf:.4g} s)",
        spec=dict(tf.path_spec), q0=tuple(float(v) for v in q0), timing=dict(tf.timing),
        controller=controller, method=method, source=tf.source)
