"""ex10 — beyond the thesis: MBPD with a preview window chosen at every sample (A-MBPD).

The thesis closes Ch. 3 with "Future work will address an adaptive choice of the preview
window". Fig. 3.4 shows why: too short a T behaves like MTN (a late torque peak), too long a T
brings the peaks back, and "the best choice for T will depend on the desired trajectory and on
the dynamics of the specific robot". A-MBPD keeps every sample an LQ problem (3.1) solved in
closed form (3.8); what it adds is a choice among candidate windows, weights and dampings, made
from quantities the MBPD problem (3.27) already yields, and a damping target restricted to the
self-motion:

    T_j = T_min (T_max / T_min)^((j−1)/(J−1)),  j = 1 … J                               (A.1)
    (λ_l, μ_l) ∈ {(1, 1), (1, ¼), (1/10, 0)},  l = 1 … L  (L = 3)                        (A.6)

    z_j = (q̈_k, q̈_k+1)_j  solves (3.27) with window T_j, weights (ω_k, λ_l ω_k+1) and the
          dampings μ_l D_k, μ_l D_k+1 of (A.5) (3.8); below, j stands for the pair (j, l)
    E_j = v_jᵀ M_k v_j,  v_j = P_k (q̇_k + T_1 q̈_k,j);   E_k = (P_k q̇_k)ᵀ M_k (P_k q̇_k)      (A.2)
    t_j = ‖τ_k,j‖ = ‖M_k q̈_k,j + n_k‖                                                        (A.3)

    𝒜_k = {j : E_j ≤ η E_k  or  ‖v_j‖ ≤ v₀},
    j* = argmin_{j ∈ 𝒜_k} t_j  (the first on ties);  j* = argmin_j E_j  if 𝒜_k = ∅         (A.4)

    τ_D,k = −D_k M_k P_k q̇_k,   τ_D,k+1 = −D_k+1 M_k+ P_k+ (q̇_k + T_j q̈_k),   P = I − J⁺J (1.13)   (A.5)

and the controller applies q̈_k of z_j* (as MBPD applies q̈_k, text after (3.22)). Both measures
are taken at instants common to every candidate, so no window is judged by what it alone foresees:
t_j is the torque each candidate applies now, the thesis' own objective at t_k; E_j is (twice)
the kinetic energy of the self-motion one step T_1 ahead (T_1 = T_s by default: the next sample,
where q̇_k+1 = q̇_k + T_s q̈_k holds exactly for the applied q̈_k, (3.13)). The self-motion is what
MTN lets grow ("the associated drift in joint velocities", the thesis' conclusion), so (A.4)
first asks that a candidate not increase its energy (η = 1) — a decrease condition, checked on
the solution — and among those that pass takes the least torque; where none passes it takes the
candidate that brakes the self-motion most. v₀ [rad/s] admits a candidate whose self-motion stays
below v₀ (at rest E_k = 0, and no candidate could pass otherwise).

(A.6) answers the thesis' second open question, "the use of different weights for the torques
at the two instants", in the same way: the weights and the damping are chosen with the window,
by the same rule. With the full damping alone every candidate chases the target −D M P q̇ of
(A.5), a decay at the rate D, however little braking the line needs to pass (A.4); the family
μ = ¼ (the study's second damping, D/4) offers a weaker brake, and the family (λ, μ) = (1/10, 0)
an MTN-like one: no damping, and a tenth of the weight at the preview instant (ω_k+1 → 0 with
D = 0 turns (3.27) into MTN (3.10); not 0 itself, which makes Q of (3.19) singular, App. C).
Each is taken only where (A.4) admits it and it costs the least torque now. The order of (A.6)
settles ties: the full damping and the shortest window first. With L = 1 (the family (1, 1)
alone) this is A-MBPD without (A.6).

A first rule, kept in the history (docs/results.md), chose argmin ‖τ_k+1,j‖/‖τ_k,j‖ among the
windows with T_j‖q̈_k,j‖ ≤ η(‖q̇_k‖ + v₀). It compared each window with its own future instant
t_k + T_j: a longer window that sees a torque rise coming reports the larger growth although its
solution acts on it, so that rule almost always kept T_1, and on the LWR it was unstable where a
fixed T = 0.05 s is stable. (A.2)-(A.4) compare all windows at the same instants instead.

(A.5) is the damping target of (3.23)/(3.27) applied to the self-motion P q̇ only, with P the
null-space projector of ex01 at J_k (and at J_k+ for the preview instant). The thesis introduces
(3.23) as "dynamic damping in the null space" (Sec. 3.3), but −D M q̇ damps the whole joint
velocity, including the part J⁺ẋ the task itself demands: on a fast line the LQ then chases a
torque −D M J⁺ẋ the task constraint forbids, and spends the null-space acceleration on it (on 7
of the 200 random 3R lines of ``labkit study-preview``, seed 0, MBPD at every window peaks 2 to
30 times above MBP at T = 0.5 s). The self-motion is what MTN lets grow (O'Neil and Chen, cited
in the thesis' Ch. 1; damping it in the null space is (1.31), and the dynamic controller of
P. Hsu, J. Hauser, S. Sastry, "Dynamic control of redundant manipulators", J. Robotic Systems
6(2), 1989). Since P q̇ = P(P q̇), −D M P q̇ = −D̃ M q̇ with

    D̃ = D M P M⁻¹                                                                        (A.5')

so each candidate is ex09's ``mbpd_problem`` with D̃_k and D̃_k+1 (M_k+, P_k+) in place of D_k,
D_k+1: still (3.27), the same LQ problem in closed form.

Where it comes from. Choosing the horizon on line by checking at every sample a condition the
solution itself yields is the idea of adaptive-horizon MPC (A. J. Krener, "Adaptive Horizon
Model Predictive Control", IFAC-PapersOnLine 51(13), 2018: a horizon is accepted when a
Lyapunov-like decrease condition holds on its solution); (A.4) takes its decrease condition from
the quantity MTN lets grow, the self-motion's kinetic energy, and its cost from the thesis' own
(3.10), the torque now. M. Alamir ("On relaxing the N-reachability implicit requirement in NMPC
design", arXiv 2504.15704, 2025) likewise trades a long horizon for a contraction condition
checked on a short one. The torque-minimization literature on redundant arms since the thesis
(J. Woolfrey, W. Lu, D. Liu, J. Intell. Robot. Syst. 96:3-16, 2019; P. T. Hoang et al., Intell.
Serv. Robot., 2021) stays with one-step (instantaneous) schemes, where there is no window to
choose.

The grid (A.1) is the method record's (``labkit.ch3.methods``, ``AMBPDParams.windows``): a
setting, like T of MBP, and so is the table (A.6) (``AMBPDParams.candidate_families``); the
functions below take both as given. A sample costs J·L closed-form solves and J k+ model
evaluations (the families share each window's model terms). ω_k, ω_k+1 and D_k, D_k+1 are MBPD's
settings, which (A.6) scales; with D_k = D_k+1 = 0 and L = 1 this is MBP with an adaptive window.

Hints: ``self_motion_damping`` is your ex01 ``null_space_projector`` and one linear solve (no
inverse needed: Mᵀ D̃ᵀ = (D M P)ᵀ). Build each candidate with your ex09
``mbpd_problem`` on the k+ quantities of that window (``plus`` holds them stacked: ``plus[0][j]``
is M_k+ of window j), with D̃_k from (M_k, J_k) and D̃_k+1 from (M_k+, J_k+) of that window, and
solve it with your ex05 ``lq_solve``; z[:n] is q̈_k, z[n:] is q̈_k+1. ``window_measures`` takes
P_k (your ``null_space_projector(J_k)``, once per sample) and the common step T_1 = windows[0].
A family l scales ω_k+1 by λ_l = ``families[l][0]`` and both dampings by μ_l = ``families[l][1]``
(D̃ is linear in D: scale D̃_k and D̃_k+1).
"""
from __future__ import annotations

import math

import numpy as np

from .ex01_pinv import null_space_projector
from .ex05_lq import lq_solve
from .ex08_mbp import preview_quantities
from .ex09_mbpd import mbpd_problem


def preview_set(robot, dyn, windows):
    """The k+ quantities of (3.15)-(3.16) for every window, stacked: (M_k+ (J, n, n),
    S_k+ (J, n, n), g_k+ (J, n), J_k+ (J, m, n), h_k+ (J, m)); entry j is ex08's
    ``preview_quantities(robot, dyn, windows[j])``.

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r-hs")
        >>> dyn = r.dynamics(r.home, np.array([0.1, -0.2, 0.3]))
        >>> Mp, Sp, gp, Jp, hp = preview_set(r, dyn, np.array([0.01, 0.1]))
        >>> Mp.shape, hp.shape, bool(np.allclose(Mp[1], r.M(dyn.q + 0.1 * dyn.qd)))
        ((2, 3, 3), (2, 2), True)
    """
    each = [preview_quantities(robot, dyn, float(T)) for T in windows]
    return tuple(np.stack([p[i] for p in each]) for i in range(5))


def window_measures(dyn, P, z, T1):
    """(t, E) of one candidate z = (q̈_k, q̈_k+1): the torque norm t = ‖M_k q̈_k + n_k‖ it applies
    now (A.3), and E = vᵀ M_k v with v = P (q̇_k + T_1 q̈_k) (A.2), twice the kinetic energy of
    its self-motion one common step T_1 ahead; P is the null-space projector (1.13) of J_k.

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r-hs")
        >>> dyn = r.dynamics(r.home, np.zeros(3))  # at rest, no gravity: n_k = 0
        >>> P = np.eye(3) - np.linalg.pinv(dyn.J) @ dyn.J
        >>> z = np.concatenate([P @ np.ones(3), np.zeros(3)])  # a pure self-motion acceleration
        >>> t, E = window_measures(dyn, P, z, 0.1)
        >>> bool(np.isclose(t, np.linalg.norm(dyn.M @ z[:3]))), bool(np.isclose(E, 0.01 * z[:3] @ dyn.M @ z[:3]))
        (True, True)
    """
    n = dyn.M.shape[0]
    qdd_k = z[:n]
    tau_k = dyn.M.dot(qdd_k) + dyn.n
    v = P.dot(dyn.qd + T1 * qdd_k)
    return math.sqrt(tau_k.dot(tau_k)), v.dot(dyn.M.dot(v))


def self_motion_damping(D, M, J):
    """D̃ = D M P M⁻¹ (A.5'), with P = I − J⁺J the null-space projector (1.13) of J: the damping
    matrix that makes ex07's target −D̃ M q̇ (3.23) the self-motion damping −D M P q̇ (A.5).

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r-hs")
        >>> q, qd = np.array([0.3, 1.0, -0.5]), np.array([1.0, -2.0, 0.5])
        >>> M, J = r.M(q), r.J(q)
        >>> Dt = self_motion_damping(10.0 * np.eye(3), M, J)
        >>> P = np.eye(3) - np.linalg.pinv(J) @ J
        >>> bool(np.allclose(Dt @ M @ qd, 10.0 * M @ P @ qd)), bool(np.allclose(Dt @ M @ J.T, 0.0))
        (True, True)
    """
    P = null_space_projector(J)
    return np.linalg.solve(M.T, D.dot(M).dot(P).T).T  # D̃ = D M P M⁻¹: solve Mᵀ D̃ᵀ = (D M P)ᵀ


def adaptive_problem(dyn, plus, xdd_k, xdd_k1, windows, Dk, Dk1, wk=1.0, wk1=1.0, eta=1.0, v0=0.05,
                     families=((1.0, 1.0),)):
    """The A-MBPD problem of this sample: (Q, r, A, b, T) with (Q, r, A, b) the MBPD problem
    (3.27) with the self-motion dampings (A.5) of the candidate (T_j*, l*) chosen by (A.4), in
    z = (q̈_k, q̈_k+1), and T = T_j*.

    The candidates are every family l of ``families`` (rows (λ_l, μ_l) of (A.6); the default, one
    family (1, 1), is the windows alone) with every window T_j of ``windows`` (ascending, T_1
    first): the MBPD problem with window T_j, weights (w_k, λ_l w_k+1) and dampings μ_l D_k,
    μ_l D_k+1, solved in closed form (3.8) and measured by ``window_measures`` with P_k and the
    common step T_1 (A.2)-(A.3). The admitted candidates 𝒜_k = {j : E_j ≤ η E_k or
    ‖P_k(q̇_k + T_1 q̈_k,j)‖ ≤ v₀} are those whose self-motion energy does not grow beyond η times
    today's, and j* is the least torque t_j among them, the first (family, then window) on ties;
    with 𝒜_k empty, the least E_j (A.4). ``plus`` is ``preview_set(robot, dyn, windows)``;
    ``xdd_k`` is ẍ_k with the PD term (3.12); ``xdd_k1`` holds ẍ_d(t_k + T_j) row by row (J, m);
    w_k, w_k+1 as in (3.27); D_k, D_k+1 the gains of (A.5): every candidate is ``mbpd_problem``
    with μ_l D̃_k, D̃_k = ``self_motion_damping(D_k, M_k, J_k)``, and μ_l D̃_k+1, D̃_k+1 =
    ``self_motion_damping(D_k+1, M_k+, J_k+)`` of its window (A.5').

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r-hs")
        >>> dyn = r.dynamics(r.home, np.array([0.5, -1.0, 1.5]))
        >>> W = np.array([0.01, 0.05, 0.2, 0.5])
        >>> Q, rr, A, b, T = adaptive_problem(dyn, preview_set(r, dyn, W), np.zeros(2), np.zeros((4, 2)), W,
        ...                                   np.zeros((3, 3)), np.zeros((3, 3)))
        >>> Q.shape, A.shape, bool(T in W)
        ((6, 6), (4, 6), True)
        >>> F = np.array([[1.0, 1.0], [1.0, 0.25], [0.1, 0.0]])  # (A.6)
        >>> *_, T = adaptive_problem(dyn, preview_set(r, dyn, W), np.zeros(2), np.zeros((4, 2)), W,
        ...                          np.eye(3), np.eye(3), families=F)
        >>> bool(T in W)
        True
    """
    Mp, Sp, gp, Jp, hp = plus
    n = dyn.M.shape[0]
    P = null_space_projector(dyn.J)
    v = P.dot(dyn.qd)
    E_k = v.dot(dyn.M.dot(v))  # the self-motion's (twice) kinetic energy now (A.2)
    Dk = self_motion_damping(Dk, dyn.M, dyn.J)  # D̃_k (A.5')
    D1 = np.empty((windows.shape[0], n, n))  # D̃_k+1 of each window, the same in every family
    for j in range(windows.shape[0]):
        D1[j] = self_motion_damping(Dk1, Mp[j], Jp[j])
    best, best_l, best_t, best_E, admitted = 0, 0, math.inf, math.inf, False
    for l in range(len(families)):
        lam, mu = families[l][0], families[l][1]
        for j in range(windows.shape[0]):
            pj = (Mp[j], Sp[j], gp[j], Jp[j], hp[j])
            z = lq_solve(*mbpd_problem(dyn, pj, xdd_k, xdd_k1[j], windows[j], mu * Dk, mu * D1[j], wk, lam * wk1))
            t, E = window_measures(dyn, P, z, windows[0])
            w = P.dot(dyn.qd + windows[0] * z[:n])
            if E <= eta * E_k or math.sqrt(w.dot(w)) <= v0:  # j ∈ 𝒜_k (A.4)
                if not admitted or t < best_t:  # strict: the earlier candidate on ties
                    best, best_l, best_t, admitted = j, l, t, True
            elif not admitted and E < best_E:  # 𝒜_k empty so far: the candidate that brakes the self-motion most
                best, best_l, best_E = j, l, E
    T = windows[best]
    lam, mu = families[best_l][0], families[best_l][1]
    pj = (Mp[best], Sp[best], gp[best], Jp[best], hp[best])
    Q, r, A, b = mbpd_problem(dyn, pj, xdd_k, xdd_k1[best], T, mu * Dk, mu * D1[best], wk, lam * wk1)
    return Q, r, A, b, T
