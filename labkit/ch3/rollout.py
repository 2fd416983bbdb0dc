"""Rollout over base policies (beyond the thesis; issue 23): at decision instants, simulate every base
policy on the model from the current state to the end, score each complete motion, follow the best.

The base policies (:func:`base_settings`): ``labkit study-preview``'s fixed settings on that robot and
memoryless A-MBPD (ex10); each sample solves one LQ problem (3.1) by (3.8), so ``--check-qp`` applies.

    t_i = i Δ,  i = 0, 1, …  (the decision instants; Δ = ``interval``)
    π_i = argmin_{π ∈ Π} C(x_[0, t_i] ⊕ X_π(t_i → t_f)),  π_{i−1} kept on ties           (A.7)

X_π(t_i → t_f): what π would run from the state at t_i on the model plant; C, lexicographic:

    C = (unstable, peak_t ‖τ(t)‖)       (``late = 0``, the default)
    C = (unstable, late, peak_t ‖τ(t)‖)  (``late = 1``: late growth, the study's peak ratio > 2, first)

unstable (a divergence or singular task matrix) is +∞. The policies are memoryless and the model
deterministic, so continuing π_{i−1} reproduces its predicted motion: C(π_i) ≤ C(π_{i−1}) ≤ … ≤ min_π
C(π from t = 0), rollout's cost improvement (Bertsekas, "Reinforcement Learning and Optimal Control",
2019, ch. 2), checked bit for bit on the model plant by tests/math/test_rollout.py. On PyBullet every
decision re-simulates the current policy too (``reuse`` False): the property holds for the
predictions only. A candidate whose running peak reaches the incumbent's cost is stopped early.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from labkit.ch3.metrics import norm_peak_ratio, norms
from labkit.errors import DivergenceError, InputError, SingularityError

#: the study's late-growth threshold (labkit.study.preview.LATE = research.NO_PEAK)
from labkit.ch3.research import NO_PEAK as LATE


def base_settings(robot: str, task) -> list:
    """The base policies Π of (A.7): ``labkit.study.preview.settings`` of ``robot`` with ``task``'s MBPD damping."""
    from labkit.study.preview import settings

    return settings(robot, damping=float(task.method_params("mbpd").get("damping", 10.0)))


class Planner:
    """The rollout controller ``(k, q, q̇) -> (q̈_k, τ_k, x_k, ẋ_k)``: every Δ it simulates each base policy."""

    def __init__(self, robot, task, st, interval: float, late: bool = False, start: Optional[dict] = None,
                 reuse: bool = True):
        from labkit.ch3.loop import compiled_step, preview_accels, resolve
        from labkit.ch3.methods import method as get_method

        self.robot, self.task = robot, task
        self.ts, self.late = st.ts, bool(late)
        self.N = N = int(np.ceil(st.tf / st.ts - 1e-9))
        self.t = t = np.arange(N + 1) * st.ts
        self.xs, self.xds, self.xdds = task.desired(t)
        self.every = max(1, int(round(float(interval) / st.ts)))
        self.policies, self.labels, self.steps, self.xdd1 = [], [], [], []
        for s in base_settings(robot.name, task):
            pst = resolve(robot, s.on(task), get_method(s.method), ts=st.ts, tf=st.tf, kp=st.Kp, kd=st.Kd)
            step = compiled_step("solutions", robot, pst, build=True)
            if step is None:
                raise InputError(name="robot", value=robot.name,
                                 expected="a chain of revolute joints (rollout runs its base policies compiled)")
            self.policies.append(pst)
            self.labels.append(s.label)
            self.steps.append(step)
            self.xdd1.append(preview_accels(task, t, pst, self.xdds))
        from labkit.ch3.loop import DIVERGENCE_FACTOR

        self.limit = DIVERGENCE_FACTOR * float(np.linalg.norm(robot.qd_max))
        from labkit.sim.plant import make_plant

        self.plant = make_plant(robot, kind="model", dt=st.ts)  # the rollouts' model: the study's plant
        self.tn = np.full(N + 1, np.nan)  # ‖τ‖ of the motion run so far (prefix)
        self.current: Optional[int] = None
        self.plan: Optional[tuple] = None  # (cost, torque norms of the complete motion) of the incumbent
        self.decisions: list = []  # (k, chosen policy index, its cost)
        self.chosen = np.full(N + 1, -1, int)
        self.rollout_steps = 0
        self._n = robot.dof
        self._builds: dict = {}
        #: motions from t = 0 already run on the model plant (label -> τ rows, None if unstable): not re-run
        self.start = dict(start or {})
        #: the current policy's motion is its prediction (the model plant); elsewhere it is simulated anew
        self.reuse = bool(reuse)

    # -- the model ----------------------------------------------------------------------------
    def simulate_from(self, p: int, k0: int, q, qd, bound: float = math.inf):
        """Base policy ``p`` from sample ``k0`` at (q, q̇) to the end on the model plant, as
        ``simulate(plant="model")`` runs it step for step (the same plant class, the same checks).
        Returns (stable, τ rows from k0 on, the last sample reached); stops early (stable None)
        once a ‖τ‖ exceeds ``bound``."""
        step, x1, N, plant = self.steps[p], self.xdd1[p], self.N, self.plant
        xs, xds, xdds, limit = self.xs, self.xds, self.xdds, self.limit
        plant.reset(q, qd)
        taus = np.empty((N + 1 - k0, self._n))
        for k in range(k0, N + 1):
            q, qd = plant.state()
            vn = math.sqrt(qd.dot(qd))
            if not math.isfinite(vn) or vn > limit:  # the loop's divergence test
                return False, taus[:k - k0], k - 1
            try:
                qdd, tau, _, _ = step(q, qd, xdds[k], xds[k], xs[k], x1[k])
            except (SingularityError, np.linalg.LinAlgError):
                return False, taus[:k - k0], k - 1
            self.rollout_steps += 1
            taus[k - k0] = tau
            if math.sqrt(tau.dot(tau)) > bound:
                return None, taus[:k - k0 + 1], k
            if k < N:
                try:
                    plant.step(tau, qdd)
                except (DivergenceError, InputError):  # a blow-up, or a torque that is not finite
                    return False, taus[:k - k0 + 1 if np.all(np.isfinite(tau)) else k - k0], k
        return True, taus, N

    def cost(self, stable: bool, tn: np.ndarray) -> tuple:
        """C of (A.7) of a complete motion with torque norms ``tn`` (samples 0..N)."""
        if not stable:
            return (1, 1, math.inf) if self.late else (1, math.inf)
        peak = float(tn.max())
        if not self.late:
            return (0, peak)
        return (0, int(norm_peak_ratio(self.t, tn) > LATE), peak)

    def decide(self, k: int, q, qd) -> None:
        """(A.7) at sample k from (q, q̇): π = argmin C, the current policy first (it wins ties, its motion known)."""
        prefix = self.tn[:k]
        best, best_p, best_tn = None, None, None
        if self.current is not None and self.reuse:  # continuing: the motion it was chosen for (deterministic)
            best, best_p, best_tn = self.plan[0], self.current, self.plan[1]
            order = [p for p in range(len(self.steps)) if p != self.current]
        else:  # the current policy first, so that it wins ties
            order = sorted(range(len(self.steps)), key=lambda p: p != self.current)
        for p in order:
            bound = math.inf
            if best is not None and best[0] == 0 and (not self.late or best[1] == 0):
                bound = best[-1] * (1 + 1e-9)  # a candidate above the incumbent's peak cannot win
                if prefix.size and float(prefix.max()) >= best[-1]:
                    break  # the peak lies behind: no candidate can be strictly better
            if k == 0 and self.labels[p] in self.start:
                taus = self.start[self.labels[p]]
                stable, taus = taus is not None, (np.zeros((0, self._n)) if taus is None else taus)
            else:
                stable, taus, end = self.simulate_from(p, k, q, qd, bound)
            if stable is None:
                continue
            tn = np.concatenate([prefix, norms(taus)]) if taus.size else prefix.copy()
            c = self.cost(stable, tn)
            if best is None or c < best:
                best, best_p, best_tn = c, p, tn
        self.current, self.plan = best_p, (best, best_tn)
        self.decisions.append((k, best_p, best))

    def advance(self, k: int, q, qd) -> int:
        """The base policy of sample k (deciding first at a decision instant)."""
        if k % self.every == 0 or self.current is None:
            self.decide(k, q, qd)
        self.chosen[k] = self.current
        return self.current

    def record(self, k: int, tau) -> None:
        """The torque applied at sample k (the prefix of the next decisions)."""
        self.tn[k] = norms(tau)[0]

    def __call__(self, k: int, q, qd):
        p = self.advance(k, q, qd)
        out = self.steps[p](q, qd, self.xdds[k], self.xds[k], self.xs[k], self.xdd1[p][k])
        self.record(k, out[1])
        return out

    def readable_problem(self, k: int, dyn, xdd_k):
        """The chosen base policy's LQ problem (Q, r, A, b) at sample k, as written (``--check-qp``)."""
        from labkit.ch3.loop import problem_builder

        p = self.current
        if p not in self._builds:
            self._builds[p] = problem_builder("solutions", self.robot, self.policies[p])[0]
        return self._builds[p](dyn, xdd_k, self.xdd1[p][k])

    def summary(self) -> dict:
        """The decisions (t, policy, predicted cost), each policy's share of samples, the rollouts' model steps."""
        counts = np.bincount(self.chosen[self.chosen >= 0], minlength=len(self.labels))
        return {"decisions": [{"t": float(self.t[k]), "policy": self.labels[p],
                               "cost": [float(v) if math.isfinite(v) else None for v in c]}
                              for k, p, c in self.decisions],
                "share": {lab: float(c) / max(1, int(counts.sum())) for lab, c in zip(self.labels, counts)},
                "rollout_steps": int(self.rollout_steps), "interval": self.every * self.ts}


__all__ = ["Planner", "base_settings"]
