"""``labkit plan``: time-optimal motion along a Cartesian path (thesis Ch. 2); thin: parses, calls
:func:`labkit.ch2.plan.plan`, prints or writes figures. The method options (``--delta``, ...) come from
the Ch. 2 records: one per parameter, its help from the metadata; an option the method lacks is warned
about and ignored. A method registered before this import gets its options too."""
from __future__ import annotations

import inspect
from pathlib import Path
from typing import Optional

from rich.markup import escape

from labkit import impl as impl_mod
from labkit import methods, outputs
from labkit.ch2 import tasks as plan_tasks
from labkit.ch2.methods import DEFAULT_METHOD, applies_to, parameter_names
from labkit.ch2.tasks import thesis_tf
from labkit.cli import choices, media
from labkit.cli import vocabulary as V
from labkit.cli.common import (busy, comma_list, console, method_list, parse_vector, print_files, print_json,
                               print_pairs, print_rows, set_signature, warn)
from labkit.cli.errors import namer, option_for
from labkit.cli.vocabulary import renamed
from labkit.errors import InputError, LabkitError, UnknownNameError
from labkit.figures import labels
from labkit.methods import spec_of
from labkit.model.robot import load

#: the ``labkit plan`` command function, once registered (labkit.cli.execute reuses its options)
PLAN_COMMAND = None


def _option_help(name: str) -> tuple:
    """A method option's help, one line from the records (methods meaning the same share a text: 'WPV, ACC:
    exponent γ of Q_γ (2.17); ≥ 0'), and its default as ``--help`` shows it ('0 (PGV), 0.5 (ACC)')."""
    groups: dict = {}
    for m in applies_to(name):
        f = next(f for f in m.param_fields() if f.name == name)
        meta = spec_of(f)
        rng = "" if meta["choices"] else (f"in [{meta['lo']:g}, {meta['hi']:g}]" if meta["hi"] is not None
                                          else f"≥ {meta['lo']:g}" if meta["lo"] is not None else "")
        default = f"{f.default:g}" if isinstance(f.default, float) else f.default
        groups.setdefault((meta["help"], meta["eq"], rng), []).append((m.label, default))
    text = "; ".join(f"{', '.join(lb for lb, _ in ms)}: {t} {eq}" + (f", {rng}" if rng else "")
                     for (t, eq, rng), ms in groups.items())
    defaults = [d for ms in groups.values() for d in ms]
    shown = defaults[0][1] if len({d for _, d in defaults}) == 1 else \
        ", ".join(f"{d} ({lb})" for lb, d in defaults)
    return text, shown


def plan_command(**kw):
    """Time-optimal motion along a Cartesian path: a redundancy method (PGV, WPV, ACC, ...) makes the
    joint path, TOPP times it under the torque (and velocity) bounds (thesis Ch. 2)."""
    from labkit.figures.plan import FIGURES, tag, write_figures
    from labkit.model.robotfile import robot_from_options

    which = comma_list(kw["figures"], "--figures", FIGURES)
    opts = {k: kw[k] for k in plan_options()}
    rob = robot_from_options(kw["robot"], kw["robot_file"]) if kw["robot_file"] is not None else None
    folder = outputs.folder(kw["out"])
    settings = media.check(kw, folder)
    if folder is not None:  # an existing figure refused before the plan's seconds of work, not after them
        stem = expected_stem(**opts, robot_obj=rob)
        if stem is not None:
            for f in [folder / f"{stem}_{w.replace('-', '_')}.png" for w in which] + media.paths(
                    settings, folder, f"{stem}_planned"):
                outputs.claim(f)
    with busy("planning: the method's joint path, then TOPP"):
        res, names = plan_from_options(**opts, robot_obj=rob, with_names=True)
    if folder is not None:
        write_figures(res, folder, which)
        if settings:  # the planned motion, played kinematically (no plant)
            from labkit.figures.plan import stem as figure_stem

            stem = f"{figure_stem(res)}_planned"
            tp = res.topp
            cap = f"{tag(res)} (planned): t_f = {res.tf:.4f} s, {bounds_text(res)}"
            res.figures.extend(media.write(settings, res.robot, tp.t, tp.q, folder, stem, cap,
                                           path_xyz=[res.robot.task_point(q) for q in tp.q[::20]],
                                           extra={"t_f [s]": res.tf, "method": res.method_record.label}))
    summ = res.summary(namer=namer(names))
    summ["thesis"] = against_thesis(res, opts, rob)
    if kw["as_json"]:
        print_json(summ)
        return
    _print_summary(console, res.method_record, summ)


def bounds_text(res) -> str:
    """'1·τ_max, 0.95·q̇_max': the bounds a plan was timed under (q̇ only where velocity limits applied)."""
    return f"{res.tau_scale:g}·τ_max" + (f", {res.qd_scale:g}·q̇_max" if res.velocity_limits else "")


#: a plan within this of the thesis' t_f [%] matches it; beyond, the other reading of (2.17) is tried
_CLOSE_PCT = 5.0


def against_thesis(res, opts, rob):
    """The thesis' t_f of this setting and, when ours is over _CLOSE_PCT away and the method has Q_γ, t_f under
    the other reading of (2.17), which explains the thesis' 3R WPV and ACC times (docs/results.md)."""
    th = thesis_tf(res)
    if th is None or abs(th["diff_%"]) <= _CLOSE_PCT or not res.method_record.traits.get("q_gamma"):
        return th
    other = "elementwise" if res.params.gamma_mode == "matrix" else "matrix"
    try:
        alt = plan_from_options(**{**opts, "gamma_mode": other}, robot_obj=rob)
    except LabkitError:
        return th
    th["other_reading"] = {"gamma_mode": other, "tf": alt.tf, "diff_%": 100.0 * (alt.tf / th["tf"] - 1.0)}
    return th


def thesis_line(s: dict) -> str | None:
    """One line: the thesis' t_f beside ours and, where the other reading of (2.17) gives it, how."""
    th = s.get("thesis")
    if not th:
        return None
    line = f"the thesis prints t_f = {th['tf']:.4f} s ({th['source']}); ours is {th['diff_%']:+.1f} %"
    alt = th.get("other_reading")
    # offered only where it explains the gap: a reading that moves t_f by a rounding (Q_γ diagonal,
    # or γ = 1) is no explanation, and the model's is the one to give
    if alt and (abs(alt["diff_%"]) <= _CLOSE_PCT or abs(alt["diff_%"]) < abs(th["diff_%"]) - _CLOSE_PCT):
        how = ("the element-wise reading, MATLAB's Q.^γ" if alt["gamma_mode"] == "elementwise"
               else "the matrix power exp(γ ln Q) as (2.17) writes it")
        line += (f"; {how} (--gamma-mode {alt['gamma_mode']}) gives {alt['tf']:.4f} s ({alt['diff_%']:+.1f} %)"
                 + ("; labkit's default is (2.17) as written" if alt["gamma_mode"] == "elementwise" else ""))
    elif abs(th["diff_%"]) > _CLOSE_PCT and s["robot"] in ("ur10", "lwr4"):
        line += f"; our {s['robot']} dynamic model is not the thesis' identified one (docs/robots.md)"
    return line


def plan_from_options(robot_obj=None, with_names=False, **options):
    """The plan :func:`plan_request` asks for (``robot_obj`` for ``--robot-file``; ``with_names``: and the names)."""
    from labkit.ch2.plan import plan

    kwargs, names = plan_request(**options, robot_obj=robot_obj)
    try:
        res = plan(**kwargs)
    except LabkitError as e:
        raise e.rename(names)  # labkit.cli.errors names the rest by their options
    return (res, names) if with_names else res


def expected_stem(robot_obj=None, **options):
    """The stem these options' plan will have (labkit.figures.plan.stem), without planning; None if not known here."""
    from labkit.ch2.plan import DEFAULT_METHOD

    try:
        kwargs, _ = plan_request(**options, robot_obj=robot_obj)
        rob = kwargs.get("robot", "planar3r")
        rob = rob if hasattr(rob, "dof") else load(rob)
        m = methods.get(kwargs.get("method") or DEFAULT_METHOD)
        task, path = kwargs.get("task", "line"), kwargs.get("path")
        name = task if path is None else (task or "custom")
        base = (dict(plan_tasks.get(rob.name, task).params.get(m.name, {}))
                if path is None and task is not None and kwargs.get("task_defaults", True) else {})
        p = m.make_params({k: v for k, v in kwargs.items() if k in m.param_names()}, base=base)
        return labels.stem(rob.name, name, labels.tag(m, p))
    except (LabkitError, KeyError, TypeError, ValueError):
        return None


def plan_request(robot=None, task=None, task_file=None, method=None, impl="solutions", q0=None,
                 auto_q0=False, q0_delta1=None, q0_damping=None, q0_tmax=None, shift_path=False,
                 tau_scale=None, qd_scale=None, velocity_limits=None, ds=0.001, topp_grid=1000, robot_obj=None,
                 **method_params) -> tuple[dict, dict]:
    """(plan()'s keywords, the names of a task file's values) for these options, without planning (sweep, tune)."""
    from labkit.ch2.plan import check_path_dimension, robots_of_dimension
    from labkit.model.robotfile import robot_for_task

    spec = {"robot": {}, "method": {}, "limits": {}}
    path, tfile = None, None
    if task_file is not None:
        if task is not None:
            raise InputError("give either --task or --task-file, not both")
        from labkit.paths import load_task_file

        spec = tfile = load_task_file(task_file)  # a folder, a FIFO, a missing file: one line each
        path = spec["path"]
    # --robot, --robot-file (robot_obj), the file's [robot] file or name, or planar3r
    rob = robot_obj if robot_obj is not None else robot_for_task(robot, None, tfile, "planar3r")
    if path is not None:
        try:
            check_path_dimension(rob, path)
        except InputError:
            if robot is None and robot_obj is None and not spec["robot"]:  # not chosen: say so
                m = int(path.m)
                raise InputError(f"the path is {m}-D but {rob.name} (the default robot: no --robot, no [robot] "
                                 f"name) is {rob.m}-D; pick a {m}-D robot ({', '.join(robots_of_dimension(m))}) with "
                                 f"--robot NAME or [robot] name = \"NAME\"") from None
            raise
    meth = dict(spec["method"])
    method = method or meth.pop("name", None) or DEFAULT_METHOD
    meth.pop("name", None)
    _check_method_keys(meth, task_file)
    if str(method).strip().lower() not in methods.names(2):
        raise UnknownNameError("method", method, methods.names(2))
    record = methods.get(method)
    unknown = sorted(set(method_params) - set(parameter_names()))
    if unknown:
        raise InputError(f"unknown method option(s) {', '.join(unknown)}; the method options are "
                         f"{', '.join(parameter_names())}")
    given = {k: method_params.get(k) for k in parameter_names()}
    chosen = set(record.param_names())
    _warn_unused(record, given, meth, auto_q0=auto_q0, shift_path=shift_path,
                 q0_opts={"q0_delta1": q0_delta1, "q0_damping": q0_damping, "q0_tmax": q0_tmax},
                 qd_scale=qd_scale, velocity_limits=velocity_limits)
    params = {k: v for k, v in meth.items() if k in chosen}
    params.update({k: v for k, v in given.items() if v is not None and k in chosen})
    qv = parse_vector(q0, "--q0", rob.dof)
    names = {}  # the values a task file gave, by the file and key the user wrote
    if qv is None and "q0" in spec["robot"]:
        names["q0"] = f"{task_file}: [robot] q0"
        qv = rob.check_q(spec["robot"]["q0"], names["q0"])
    names.update({k: f"{task_file}: [method] {k}" for k in meth if given.get(k) is None})
    lim = spec["limits"]
    names.update({k: f"{task_file}: [limits] {k}" for k, v in (("tau_scale", tau_scale), ("qd_scale", qd_scale))
                  if v is None and k in lim})
    impl = impl_mod.chosen(impl)
    kwargs = dict(robot=rob, task=(task or "line") if path is None else task_file.stem, method=record.name,
                  path=path, q0=qv, impl=impl, q0_policy="shift" if shift_path else "keep", auto_q0=auto_q0,
                  tau_scale=tau_scale if tau_scale is not None else lim.get("tau_scale", 1.0),
                  qd_scale=qd_scale if qd_scale is not None else lim.get("qd_scale", 1.0),
                  velocity_limits=velocity_limits if velocity_limits is not None else lim.get("velocity_limits"),
                  ds=ds, grid=topp_grid, q0_delta1=q0_delta1, q0_damping=q0_damping, q0_tmax=q0_tmax, **params)
    return kwargs, names


def plan_options() -> tuple:
    """The options that choose a plan (``labkit execute`` takes them too): :func:`plan_request`'s and one per
    Ch. 2 method parameter."""
    fixed = [n for n in inspect.signature(plan_request).parameters if n not in ("robot_obj", "method_params")]
    return (*fixed, *parameter_names())


#: :func:`plan_options` of the methods registered when the CLI was built
PLAN_OPTIONS = plan_options()


def _signature() -> inspect.Signature:
    """The options of ``labkit plan``: the fixed ones, and one per Ch. 2 method parameter."""

    def opt(name, default, typ, *decls, help=None, panel=None, complete=None, **kw):
        return inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, annotation=typ,
                                 default=V.opt(decls[0], default, *decls[1:], help=help, panel=panel,
                                               autocompletion=complete, **kw))

    # a name several methods share: the first one's field
    fields = {f.name: f for m in reversed(methods.of_chapter(2)) for f in m.param_fields()}
    method_opts = []
    method_panel = f"{V.METHOD}: {method_list(methods.of_chapter(2), DEFAULT_METHOD)}; a parameter's default is the task's thesis value where " \
                   "it has one, else the one shown"
    for name in parameter_names():
        f = fields[name]
        typ = Optional[str] if isinstance(f.default, str) or spec_of(f)["choices"] else Optional[float]
        text, default = _option_help(name)
        decl = "--" + name.replace("_", "-")
        method_opts.append(opt(name, None, typ, decl, help=None if decl in V.SHARED else text,
                               panel=method_panel, show_default=default))
    task_panel = plan_task_panel()
    start_panel = f"{V.START}: (2.29) moves q0 onto x(0) and optimizes it before planning"
    return inspect.Signature([
        opt("robot", None, Optional[str], "--robot", panel=task_panel, complete=choices.robots),
        opt("task", None, Optional[str], "--task", panel=task_panel, complete=choices.ch2_tasks),
        opt("task_file", None, Optional[Path], "--task-file", panel=task_panel),
        opt("robot_file", None, Optional[Path], "--robot-file", panel=task_panel),
        opt("q0", None, Optional[str], "--q0", panel=task_panel),
        opt("shift_path", False, bool, "--shift-path", panel=task_panel),
        opt("method", None, Optional[str], "--method", panel=method_panel, complete=choices.ch2_methods),
        opt("impl", None, Optional[str], "--impl", panel=method_panel),
        *method_opts,
        opt("auto_q0", False, bool, "--auto-q0", panel=start_panel, help="find q0 on the path by (2.29) first"),
        opt("q0_delta1", None, Optional[float], "--q0-delta1", panel=start_panel,
            help="δ1 ≥ 0 of (2.29) (default 1, or the task's)"),
        opt("q0_damping", None, Optional[float], "--q0-damping", panel=start_panel,
            help="D = d·I of (2.29) (default 10)"),
        opt("q0_tmax", None, Optional[float], "--q0-tmax", panel=start_panel,
            help="seconds of simulated motion (2.29) may take (default 20)"),
        opt("tau_scale", None, Optional[float], "--tau-scale"),
        opt("qd_scale", None, Optional[float], "--qd-scale"),
        opt("velocity_limits", None, Optional[bool], "--velocity-limits/--no-velocity-limits", panel=V.LIMITS,
            show_default="the task's",
            help="impose |q̇| ≤ q̇_max (2.7)"),
        opt("ds", 0.001, float, "--ds"),
        opt("topp_grid", 1000, int, "--topp-grid"),
        opt("as_json", False, bool, "--json"),
        opt("out", None, Optional[Path], "--out"),
        opt("figures", ",".join(FIGURES_WRITTEN), str, "--figures"),
        opt("force", False, bool, "--force"),
    ])


def print_task_list(as_json: bool) -> None:
    """``--task list`` of the commands that plan: the named Ch. 2 tasks."""
    print_rows(plan_tasks.listing(), as_json, lambda r: f"[bold]{r['robot']} {r['name']}[/bold]: {r['description']}")


def plan_task_panel() -> str:
    """The Task panel's title of the commands that plan (plan, execute, sweep, tune): the named tasks, the default."""
    return f"{V.TASK}: {plan_tasks.help_text()}; default planar3r line"


#: the figures ``labkit plan --out`` writes
FIGURES_WRITTEN = ("phase", "strobe", "normalized-s", "normalized-t")


def register(app):
    global PLAN_COMMAND
    set_signature(plan_command, list(_signature().parameters.values()) + renamed_options())
    app.command("plan", lists=print_task_list)(media.with_options(plan_command))  # --gif, --mp4, --html and their settings
    PLAN_COMMAND = plan_command  # its options are labkit execute's too (labkit.cli.execute)


def _check_method_keys(meth: dict, task_file) -> None:
    """A task file's [method] keys must be method parameters (a typo would be silently dropped)."""
    allowed = parameter_names()
    bad = sorted(set(meth) - set(allowed))
    if bad:
        # a renamed parameter (record trait ``renamed``: old name -> new) is told its new name
        renamed = {o: n for m in methods.of_chapter(2) for o, n in m.traits.get("renamed", {}).items()}
        now = {old: new for old, new in renamed.items() if old in bad and old not in allowed}
        said = "".join(f"; {old} is now {new}" for old, new in now.items())
        raise InputError(f"{task_file}: [method] {', '.join(bad)} {'is not a' if len(bad) == 1 else 'are not'} "
                         f"method parameter{'' if len(bad) == 1 else 's'}{said}; allowed: name, "
                         f"{', '.join(allowed)} (labkit plan --help describes each)")


#: the old option names, each a hidden option that refuses itself with what it is called now
RENAMED_OPTIONS = {
    "--grid": "--topp-grid (TOPP grid points); labkit sweep's parameter axes are --axis",
    "--damping": "--null-damping (ACC's null-space D of (2.24)); labkit track's --damping is the damping torque of "
                 "(3.23)"}


def renamed_options(now: dict | None = None) -> list:
    """The hidden parameters of renamed options (vocabulary.renamed); ``now``: option -> its name, where it differs."""
    said = {**RENAMED_OPTIONS, **(now or {})}
    return [inspect.Parameter("old_" + o[2:], inspect.Parameter.KEYWORD_ONLY, annotation=Optional[str],
                              default=renamed(o, said[o])) for o in RENAMED_OPTIONS]


def _warn_unused(record, given, from_file, auto_q0, shift_path, q0_opts, qd_scale, velocity_limits):
    """One line on stderr per option that the chosen run ignores (not an error: the run goes on)."""
    def users(k):  # the methods that have parameter k (what --k applies to)
        return " and ".join(m.label for m in applies_to(k))

    mine = set(record.param_names())
    now = record.traits.get("renamed", {})  # what the chosen method calls a parameter now, if it has it renamed
    notes = [f"{option_for(k)} applies to {users(k)} only; ignored with --method {record.name}"
             + (f" ({record.label}'s is {option_for(now[k])} now)" if k in now else "")
             for k, v in given.items() if v is not None and k not in mine]
    notes += [f"[method] {k} of the task file applies to {users(k)} only; ignored with --method {record.name}"
              + (f" ({record.label}'s is {now[k]} now)" if k in now else "")
              for k in from_file if k not in mine and given.get(k) is None]
    if not auto_q0:
        notes += [f"{option_for(k)} applies with --auto-q0 only; ignored" for k, v in q0_opts.items() if v is not None]
    elif shift_path:
        notes.append("--shift-path is ignored with --auto-q0 (q0 is moved onto the path instead)")
    if qd_scale is not None and velocity_limits is False:
        notes.append("--qd-scale is ignored with --no-velocity-limits")
    warn(notes)


def _ratio_text(r: float, scale: float, nominal: str) -> str:
    """The peak against the nominal limit, and against TOPP's bound when that is a fraction (--tau/--qd-scale)."""
    if scale == 1:
        return f"{r:.4f}  (bound 1)"
    return f"{r * scale:.4f}  (imposed bound {scale:g}·{nominal}; {r:.4f} of it)"


def params_text(params: dict) -> str:
    """'gamma = 0.8, gamma_mode = matrix, D = 0.5·I, ...': a plan's parameters as its header says them."""
    from labkit.study.axes import point_text

    return point_text({k: v for k, v in params.items() if k != "null_damping"})  # D says it (D = d·I)


def _print_summary(console, record, s: dict) -> None:
    from labkit.ch2.limits import ranges_text

    console.print(f"[bold]{record.label}[/bold] on [bold]{s['robot']}[/bold], task "
                  f"[bold]{s['task']}[/bold] ({s['impl']}): {params_text(s['params'])}")
    lim = "torque and velocity" if s["velocity_limits"] else "torque only"
    rows = [
        ("t_f", f"{s['tf']:.4f} s"),
        ("joint path length", f"{s['joint_path_length']:.4f} rad"),
        ("max |τ|/τ_max", _ratio_text(s["max_tau_ratio"], s["tau_scale"], "τ_max") + f"; {lim}"),
        ("max |q̇|/q̇_max", _ratio_text(s["max_qd_ratio"], s["qd_scale"], "q̇_max") if s["velocity_limits"]
         else f"{s['max_qd_ratio'] * s['qd_scale']:.4f}  (not bounded)"),
        ("q0", ", ".join(f"{v:.4f}" for v in s["q0"]) + f"  ({s['q0_policy']})"),
        ("task error", f"initial {s['initial_task_error'] * 1000:.2f} mm, final {s['final_task_error'] * 1000:.3f} mm"),
        ("samples", f"Δs = {s['ds']:g}, TOPP grid {s['grid']}" + (
            f" ({s['topp_grid']} segments after refinement)" if s.get("topp_grid", s["grid"]) != s["grid"] else "")),
        ("joint ranges", "none (the robot has no position limits)" if not s.get("has_joint_ranges", True) else
         ranges_text(s["q_limit_violations"]) + ("" if not s["q_limit_violations"] else
                                                                   " (not imposed by the plan)")),
        ("wall time", f"joint path {s['timing_s']['joint_path']:.3f} s, TOPP {s['timing_s']['topp']:.3f} s"),
    ]
    print_pairs(rows, console)
    line = thesis_line(s)
    if line:
        console.print(f"• {escape(line)}", soft_wrap=True)
    warn(s.get("warnings", []), console)
    for n in s["notes"]:
        console.print(f"• {escape(str(n))}")
    print_files(s["figures"], "figure")
