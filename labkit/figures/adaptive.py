"""A figure like Fig. 3.4 for A-MBPD (ex10, beyond the thesis): ‖q̇‖ and ‖τ‖ of MBP and MBPD at fixed windows
beside A-MBPD, and A-MBPD's window over time, which :func:`chosen_windows` recomputes from the recorded
states (the rule (A.4) is a function of the state at t_k, so this is the controller's choice).

Example:
    >>> from labkit.ch3.loop import simulate
    >>> run = simulate("planar3r-hs", "long", "ambpd", plant="model", tf=0.01)
    >>> t, T = chosen_windows(run)
    >>> t.shape == T.shape == run.t.shape
    True
"""
from __future__ import annotations

import numpy as np

from labkit.ch3 import tasks as TT
from labkit.ch3.metrics import norms
from labkit.figures.ch3 import _clip_axis, _label, _save, _suptitle, colour, plt, style  # the Agg backend
from labkit.model.robot import load


def chosen_windows(run, task=None, params=None):
    """(t_k, T_k): the window A-MBPD chose at every sample of ``run``, recomputed from its states with its own
    implementation; ``task``: default the registered one of the run; ``params``: in place of the run's own."""
    from labkit import impl as impl_mod
    from labkit.ch3.loop import resolve

    robot = load(run.robot)
    task = task if task is not None else TT.get(run.robot, run.task)
    mp = run.params["method_params"] if params is None else params
    st = resolve(robot, task, "ambpd", ts=run.params["ts"], tf=run.params["tf"], kp=np.diag(run.params["Kp"]),
                 kd=np.diag(run.params["Kd"]), **{k: v for k, v in mp.items()})
    mod = impl_mod.load(run.params.get("impl", "solutions"))
    ex10, task_accel = mod.ex10_adaptive, mod.ex06_mtn.task_accel
    W = np.asarray(st.windows, float)
    p = st.params
    Dk, Dk1 = p.damping * np.eye(robot.dof), p.damping_next * np.eye(robot.dof)
    xs_d, xds_d, xdds_d = task.desired(run.t)
    xdds_d1 = np.stack([task.desired(run.t + w)[2] for w in W], axis=1)
    out = np.empty(len(run.t))
    for k in range(len(run.t)):
        dyn = robot.dynamics(run.q[k], run.qd[k])
        xdd_k = task_accel(xdds_d[k], xds_d[k], xs_d[k], dyn.xd, dyn.x, st.Kp, st.Kd)
        out[k] = ex10.adaptive_problem(dyn, ex10.preview_set(robot, dyn, W), xdd_k, xdds_d1[k], W, Dk, Dk1,
                                       p.wk, p.wk1, p.eta, p.v0, p.candidate_families())[4]
    return np.asarray(run.t, float), out


def rollout_windows(run, task=None):
    """(t_k, T_k) in effect in a rollout ``run`` (A.7): the followed setting's, or :func:`chosen_windows`."""
    from labkit.ch3.rollout import base_settings

    task = task if task is not None else TT.get(run.robot, run.task)
    base = {s.label: s for s in base_settings(run.robot, task)}
    t = np.asarray(run.t, float)
    starts = [(d["t"], base[d["policy"]]) for d in run.params["rollout"]["decisions"]]
    T = np.empty(len(t))
    amb = None  # A-MBPD's choice at every state of the run, computed once where it was followed
    for i, (t0, s) in enumerate(starts):
        on = (t >= t0 - 1e-12) & (t < (starts[i + 1][0] if i + 1 < len(starts) else np.inf) - 1e-12)
        if s.method == "ambpd":
            if amb is None:
                amb = chosen_windows(run, task, params=s.on(task).method["ambpd"])[1]
            T[on] = amb[on]
        else:
            T[on] = s.params["preview"]
    return t, T


def adaptive_window_figure(runs, adaptive, windows=None, title: str = "A-MBPD and fixed preview windows",
                           rollout=None):
    """‖q̇(t)‖ and ‖τ(t)‖ of the fixed ``runs``, ``adaptive`` (A-MBPD) and ``rollout`` ((A.7) or None), and below
    the window A-MBPD chose (``windows``, :func:`chosen_windows` when None) and the rollout's, candidates dotted."""
    t, T = chosen_windows(adaptive) if windows is None else windows
    allr = list(runs) + [adaptive] + ([rollout] if rollout is not None else [])
    fig, (ax_v, ax_t, ax_w) = plt.subplots(3, 1, figsize=(8.0, 8.6), sharex=True,
                                           gridspec_kw={"height_ratios": [1.0, 1.0, 0.8]})
    dashes = ("-", "--", ":", "-.")
    seen: dict = {}
    for r in allr:
        lw = 2.2 if r is adaptive else 1.8 if r is rollout else 1.3
        # the record's colour; runs of one method at several windows told apart by their dashes
        if r is adaptive or r is rollout:
            ls = style(r)
        else:
            ls = dashes[seen.get(r.method, 0) % len(dashes)]
            seen[r.method] = seen.get(r.method, 0) + 1
        for ax, of in ((ax_v, "qd"), (ax_t, "tau")):
            ax.plot(r.t, norms(getattr(r, of)), ls, color=colour(r), lw=lw, label=_label(r))
    _clip_axis(ax_v, [norms(r.qd) for r in allr])
    _clip_axis(ax_t, [norms(r.tau) for r in allr])
    ax_v.set_ylabel(r"$\|\dot q\|$ [rad/s]")
    ax_t.set_ylabel(r"$\|\tau\|$ [Nm]")
    ax_v.legend(fontsize=7, ncol=2, frameon=False)
    for c in _candidates(adaptive):
        ax_w.axhline(c, color="0.75", lw=0.8, ls=":")
    ax_w.step(t, T, where="post", color=colour(adaptive), lw=1.6, label=_label(adaptive))
    if rollout is not None:
        tr, Tr = rollout_windows(rollout)
        ax_w.step(tr, Tr, where="post", color=colour(rollout), lw=1.4, ls=style(rollout),
                  label=f"{_label(rollout)} (window in effect)")
        ax_w.legend(fontsize=7, frameon=False)
    ax_w.set_yscale("log")
    ax_w.set_ylabel("chosen window $T_k$ [s]")
    ax_w.set_xlabel("$t$ [s]")
    for ax in (ax_v, ax_t, ax_w):
        ax.grid(alpha=0.3)
    _suptitle(fig, title)
    fig.tight_layout()
    return fig


def _candidates(run) -> np.ndarray:
    from labkit.ch3.methods import AMBPD

    p = AMBPD.make_params({k: v for k, v in run.params["method_params"].items() if v is not None})
    return p.resolved(run.params["ts"]).windows()


def standard_runs(robot: str = "planar3r-hs", task: str = "long", previews=(None, 0.05, 0.5), plant: str = "model",
                  impl: str = "solutions", rollout: bool = False):
    """The figure's runs on a registered task: MBP at ``previews`` (None: T = T_s, MTN's behaviour), MBPD and
    A-MBPD; returns (fixed runs, A-MBPD run), and with ``rollout`` the rollout run (A.7) third."""
    from labkit.ch3.loop import simulate

    fixed = [simulate(robot, task, "mbp", plant=plant, impl=impl, preview=T) for T in previews]
    fixed.append(simulate(robot, task, "mbpd", plant=plant, impl=impl))
    out = (fixed, simulate(robot, task, "ambpd", plant=plant, impl=impl))
    return (*out, simulate(robot, task, "rollout", plant=plant, impl=impl)) if rollout else out


def save_adaptive_window(runs, adaptive, path, windows=None, title: str = "A-MBPD and fixed preview windows",
                         rollout=None):
    return _save(adaptive_window_figure(runs, adaptive, windows, title, rollout), path, "tight")
