"""Named Cartesian tasks of thesis Ch. 2 (``labkit plan --task NAME``; ``--task list`` prints them).

A task is a path x(s), s ∈ [0, 1], given as data (the same dictionaries a task file holds, built
by :func:`labkit.paths.from_spec`), an initial configuration q0, whether the experiment imposes
joint-velocity limits, and the best parameters the thesis reports for each method on it.

The thesis prints lengths and shapes but not the directions or centres of its UR10 and LWR paths;
labkit's choices are written in each task's description (they keep the arm inside its workspace
and away from singularities from the thesis' q0).

Example:
    >>> from labkit.ch2.tasks import get
    >>> get("planar3r", "line").description.split(":")[0]
    'Thesis (2.33)'
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from labkit.errors import UnknownNameError


@dataclass(frozen=True)
class Task:
    name: str
    robot: str
    description: str
    spec: dict  # path data for labkit.paths.from_spec
    q0: tuple  # initial configuration [rad]
    velocity_limits: bool = True  # False: torque bounds only (Table 2.1)
    #: the best parameters the thesis reports for each method (table of t_f in ``thesis_tf``);
    #: PGV δ is given in labkit's units (those of (2.12)); see ``thesis_delta_note``
    params: dict = field(default_factory=dict)
    thesis_tf: dict = field(default_factory=dict)
    source: str = ""
    auto_q0: bool = False  # the thesis found q0 with (2.29) for this task
    #: δ1, damping (D = d·I), kp, kd, t_max of (2.29) for ``--auto-q0`` where labkit.ch2.plan.AUTO_Q0's
    #: do not settle within t_max (measured from the task's q0 with the reference solutions)
    auto_q0_params: dict = field(default_factory=dict)

    def path(self):
        """The task's Cartesian path (a labkit.paths object)."""
        from labkit import paths

        return paths.from_spec(dict(self.spec))

    def summary(self) -> dict:
        return {"name": self.name, "robot": self.robot, "description": self.description,
                "q0": list(self.q0), "velocity_limits": self.velocity_limits,
                "auto_q0_params": dict(self.auto_q0_params),
                "thesis_params": self.params, "thesis_tf": self.thesis_tf, "source": self.source}


_PI4 = math.pi / 4

TASKS: dict[str, dict[str, Task]] = {
    "planar3r": {
        "line": Task(
            name="line", robot="planar3r",
            description="Thesis (2.33): straight line x(s) = (0.75 s, 1.2 − s) m, 1.25 m long, from "
                        "(0, 1.2) to (0.75, 0.2); q0 = (π/4, π/4, π/4), torque bounds only (Table 2.1). "
                        "f(q0) = (0, 1.2071) is 7.1 mm above the path start: labkit keeps both as the "
                        "thesis prints them and reports the initial task error (see --shift-path, --auto-q0)",
            spec={"type": "line", "p0": [0.0, 1.2], "p1": [0.75, 0.2]},
            q0=(_PI4, _PI4, _PI4), velocity_limits=False,
            params={"pgv": {"delta": 5.0}, "wpv": {"gamma": 1.3},
                    "acc": {"gamma": 0.8, "delta2": 0.1, "delta1_max": 100.0, "damping": 0.5}},
            thesis_tf={"pgv": 0.5535, "wpv": 0.4346, "acc": 0.3840},
            source="Sec. 2.4, eq. (2.33), Table 2.1 (PGV δ = 0.005 per Δs = 0.001 step = 5 in (2.12))",
            # the thesis did not use (2.29) here; with δ1 = 1, D = 2..10 the self-motion still
            # creeps at 20 s (‖q̇‖ ≈ 4e-3..1e-2); δ1 = 10, D = 10 settles by 17 s (ACC γ = 0.8),
            # 11 s (γ = 1), 9 s (γ = 0.8 elementwise), 1 s (γ = 1.3), k1 0.0073 -> 0.0051 at
            # γ = 0.8; t_max = 40 s leaves a margin
            auto_q0_params={"delta1": 10.0, "damping": 10.0, "t_max": 40.0},
        ),
    },
    "ur10": {
        "line": Task(
            name="line", robot="ur10",
            description="0.75 m straight line from x0 = f(q0(a)) ≈ (0.308, 0.506, 0.997) m downwards "
                        "and outwards along (0, 0.6, −0.8) (labkit's choice: the thesis gives only the "
                        "length); q0 = q0(a) of Table 2.4; torque and velocity limits",
            spec={"type": "line", "p0": [0.30841298, 0.50605702, 0.99737457],
                  "p1": [0.30841298, 0.50605702 + 0.45, 0.99737457 - 0.60]},
            q0=(0.87, -0.28, -1.29, -2.05, -2.49),
            params={"pgv": {"delta": 0.3}, "wpv": {"gamma": 0.3},
                    "acc": {"gamma": 1.0, "delta2": 0.1, "delta1_max": 1000.0, "damping": 1.0}},
            thesis_tf={"pgv": 0.9231, "wpv": 0.7786, "acc": 0.5924},
            source="Sec. 2.4, Tables 2.4-2.5", auto_q0=True,
        ),
        "circle": Task(
            name="circle", robot="ur10",
            description="circle of radius R = 0.25 m in the xz-plane (normal +y), through x0 = f(q0(a)) "
                        "≈ (0.308, 0.506, 0.997) m with its centre 0.25 m below x0 (labkit's choice), "
                        "traversed once; q0 = q0(a) of Table 2.4 (the thesis used (2.29)); torque and "
                        "velocity limits",
            spec={"type": "circle", "center": [0.30841298, 0.50605702, 0.99737457 - 0.25],
                  "normal": [0.0, 1.0, 0.0], "start": [0.30841298, 0.50605702, 0.99737457]},
            q0=(0.87, -0.28, -1.29, -2.05, -2.49),
            params={"pgv": {"delta": 0.2}, "wpv": {"gamma": 0.4},
                    "acc": {"gamma": 1.0, "delta2": 0.2, "delta1_max": 1000.0, "damping": 1.0}},
            thesis_tf={"pgv": 1.7034, "wpv": 1.883, "acc": 1.1293},
            source="Sec. 2.4, Table 2.5", auto_q0=True,
        ),
    },
    "lwr4": {
        "line": Task(
            name="line", robot="lwr4",
            description="0.66 m straight line from x0 = (−0.4, 0.25, 0.3) m along +x (labkit's choice: "
                        "the thesis gives only the length and x0), to (0.26, 0.25, 0.3); q0 = q0(a) of "
                        "Table 2.6 (f(q0) is 2.1 mm from x0); torque and velocity limits",
            spec={"type": "line", "p0": [-0.4, 0.25, 0.3], "p1": [0.26, 0.25, 0.3]},
            q0=(-1.12, 1.80, -0.55, 1.71, 2.43, 0.29),
            params={"pgv": {"delta": 0.3}, "wpv": {"gamma": 1.0},
                    "acc": {"gamma": 0.5, "delta2": 0.4, "delta1_max": 100.0, "damping": 5.0}},
            thesis_tf={"pgv": 0.6901, "wpv": 0.6127, "acc": 0.4743},
            source="Sec. 2.4, Tables 2.6-2.7", auto_q0=True,
        ),
        "ellipse": Task(
            name="ellipse", robot="lwr4",
            description="ellipse with semi-axes 0.2 m (along x) and 0.1 m (along y) in the horizontal "
                        "plane z = 0.2 m, starting at x0 = (0.2, 0.6, 0.2) m on the end of its major axis "
                        "(centre (0.0, 0.6, 0.2); labkit's choice: the thesis gives the axes, x0 and q0 "
                        "only; it does not say whether 0.2/0.1 are semi-axes); q0 = (1.15, −0.54, 0.10, "
                        "1.47, −0.30, 0.76); torque and velocity limits",
            spec={"type": "ellipse", "center": [0.0, 0.6, 0.2], "major_axis_dir": [1.0, 0.0, 0.0],
                  "a": 0.2, "b": 0.1, "normal": [0.0, 0.0, 1.0]},
            q0=(1.15, -0.54, 0.10, 1.47, -0.30, 0.76),
            params={"pgv": {"delta": 0.6}, "wpv": {"gamma": 0.35},
                    "acc": {"gamma": 0.5, "delta2": 0.4, "delta1_max": 100.0, "damping": 5.0}},
            thesis_tf={"pgv": 1.2, "wpv": 1.2, "acc": 1.0245},
            source="Sec. 2.4, Table 2.7",
        ),
    },
}


def names(robot: str | None = None) -> list[str]:
    """Task names, as ``robot/name`` when no robot is given."""
    if robot is None:
        return [f"{r}/{t}" for r, ts in TASKS.items() for t in ts]
    from labkit.model.robot import spec

    return list(TASKS.get(spec(robot).name, {}))


def get(robot: str, name: str) -> Task:
    """The task ``name`` of ``robot`` (UnknownNameError lists the tasks that exist)."""
    from labkit.model.robot import spec

    key = spec(robot).name
    tasks = TASKS.get(key, {})
    if not tasks:
        from labkit.errors import InputError

        raise InputError(f"{key} has no named plan tasks (those exist for {', '.join(TASKS)}); give "
                         f"it a path with --task-file FILE (format: labkit/paths.py module docstring), "
                         f"or pick one of those robots")
    if name not in tasks:
        err = UnknownNameError("task", name, list(tasks), plural=f"tasks for {key}")
        err.args = (f"{err} (labkit plan --task list shows every robot's tasks)",)
        raise err
    return tasks[name]


def listing() -> list[dict]:
    return [t.summary() for ts in TASKS.values() for t in ts.values()]


def help_text() -> str:
    """One line per task (for ``labkit plan --help``)."""
    return "; ".join(f"{r}: {', '.join(ts)}" for r, ts in TASKS.items())


def unit_tangent(xp) -> np.ndarray:
    """t = x'/‖x'‖ (the t of (2.14), (2.23))."""
    xp = np.asarray(xp, float)
    n = float(np.linalg.norm(xp))
    return xp / n if n > 0 else xp
