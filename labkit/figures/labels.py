"""What titles, legends and file names call a method run, read from its record
(:meth:`labkit.methods.Method.used`): its label with the parameters that tell runs apart, as mathtext
(``PGV $\\delta$ = 5``) and as a file-name tag (``pgv_delta5``). Titles show searched parameters (a
``sweep`` range) and any off the default; file names only the latter; the rest are in the JSON.

Example:
    >>> from labkit import methods
    >>> pgv = methods.get("pgv")
    >>> p = pgv.make_params({"delta": 5.0})
    >>> title(pgv, p), tag(pgv, p)
    ('PGV $\\\\delta$ = 5', 'pgv_delta5')
    >>> wpv = methods.get("wpv")
    >>> p = wpv.make_params({"gamma": 1.3, "gamma_mode": "elementwise"})
    >>> title(wpv, p), tag(wpv, p)
    ('WPV $\\\\gamma$ = 1.3, $Q_\\\\gamma = Q^{\\\\circ\\\\gamma}$ (entry-wise)', 'wpv_gamma1.3_elementwise')
"""
from __future__ import annotations

import contextlib
import contextvars
import dataclasses

#: mathtext symbol of each parameter name (the thesis' letters)
SYMBOLS = {"delta": r"\delta", "gamma": r"\gamma", "delta2": r"\delta_2", "delta1_max": r"\delta_{1,\max}",
           "damping": "d", "null_damping": "d", "delta_qp0": r"\delta_{q'0}", "kp": "K_p", "kd": "K_d", "preview": "T", "ts": "T_s"}

#: the readings of Q_γ (2.17), as titles say them
READINGS = {"matrix": r"$Q_\gamma = \exp(\gamma \ln Q)$ (matrix)",
            "elementwise": r"$Q_\gamma = Q^{\circ\gamma}$ (entry-wise)"}

#: the parameter whose value is a reading, not a number: shown by name, in a tag only when it
#: is not the default reading
_READING = "gamma_mode"


def shown(record, p, changed_only: bool = False) -> dict:
    """A title's parameters, in record order: searched ones and any off the default (``changed_only``: the latter)."""
    if p is None:
        return {}
    values = dataclasses.asdict(p) if dataclasses.is_dataclass(p) else dict(p)
    try:
        default = dataclasses.asdict(record.defaults())
    except TypeError:
        default = {}
    out = {}
    for f in record.param_fields():
        k = f.name
        if k not in values:
            continue
        changed = values[k] != default.get(k)
        named = record.param_spec(k).get("sweep") or k == _READING and record.traits.get("q_gamma")
        if changed or not changed_only and named:
            out[k] = values[k]
    return out


def _num(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


def title(record, p) -> str:
    """'PGV $\\delta$ = 5', 'ACC $\\gamma$ = 0.8, $Q_\\gamma = Q^{\\circ\\gamma}$ (entry-wise)'."""
    parts = []
    for k, v in shown(record, p).items():
        if k == _READING:
            parts.append(READINGS.get(v, str(v)))
        else:
            sym = SYMBOLS.get(k)
            parts.append(f"${sym}$ = {_num(v)}" if sym else f"{k} = {_num(v)}")
    head = f"{record.label} {parts[0]}" if parts else record.label
    return ", ".join([head] + parts[1:])


#: mathtext commands as the letters a caption outside matplotlib (GIF, HTML replay) prints
_PLAIN = {r"\delta": "δ", r"\gamma": "γ", r"\circ": "∘", r"\exp": "exp", r"\ln": "ln", r"\max": "max"}


def plain(text: str) -> str:
    """A title's mathtext as plain text.

    Example:
        >>> plain(r"PGV $\\delta$ = 5, $Q_\\gamma = Q^{\\circ\\gamma}$ (entry-wise)")
        'PGV δ = 5, Q_γ = Q^∘γ (entry-wise)'
    """
    import re

    def one(m) -> str:
        s = m.group(1)
        for tex, letter in _PLAIN.items():
            s = s.replace(tex, letter)
        return s.replace("{", "").replace("}", "").replace("\\", "")

    return re.sub(r"\$([^$]*)\$", one, text)


def stem(robot: str, task, *rest: str) -> str:
    """A file-name stem ``robot_task_rest…``; a task already named after its robot (a task file
    ``planar4r_line.toml`` for the robot ``planar4r``) does not repeat it.

        >>> stem("planar3r", "line", "pgv_delta5"), stem("planar4r", "planar4r_line", "acc")
        ('planar3r_line_pgv_delta5', 'planar4r_line_acc')
    """
    task = str(task)
    head = task if task == robot or task.startswith(f"{robot}_") else f"{robot}_{task}"
    return "_".join([head, *rest]).replace("/", "-")


def tag(record, p) -> str:
    """'pgv_delta5', 'wpv_gamma1.3_elementwise': what file names carry (the parameters off the record's defaults)."""
    parts = [record.name] + [str(v) if k == _READING else f"{k}{_num(v)}"
                             for k, v in shown(record, p, changed_only=True).items() if k != _READING or v != "matrix"]
    return "_".join(parts).replace("/", "-").replace(" ", "")


#: the variant the figures drawn now belong to ("quick"), said in their titles; None: the full run
_VARIANT: contextvars.ContextVar = contextvars.ContextVar("labkit_figure_variant", default=None)


@contextlib.contextmanager
def variant(name):
    """Within this block every figure saved says ``name`` in its title ("quick": a coarse run)."""
    token = _VARIANT.set(name)
    try:
        yield
    finally:
        _VARIANT.reset(token)


def mark_variant(fig) -> None:
    """Say :func:`variant` in ``fig``'s title: its suptitle, else its first titled axes (once, however often saved)."""
    name = _VARIANT.get()
    if not name:
        return
    tag = f" [{name} variant]"
    sup = getattr(fig, "_suptitle", None)
    if sup is not None and sup.get_text():
        if tag not in sup.get_text():
            sup.set_text(sup.get_text() + tag)
        return
    for ax in fig.axes:
        for loc in ("center", "left", "right"):
            t = ax.get_title(loc)
            if t:
                if tag not in t:
                    ax.set_title(t + tag, loc=loc)
                return
    fig.suptitle(tag.strip(" []"))
