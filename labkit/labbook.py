"""The lab book's helpers, so that no notebook re-implements the grader, the replay or the choice of
implementation. Notebooks run the student's own ``exercises/*.py`` (through :mod:`labkit.impl`, reloaded on
every edit), never notebook code: CLI, grader and lab book see the same files (docs/teaching.md says why).

Example:
    >>> from labkit import labbook
    >>> labbook.needs("ex02_pgv", "solutions")  # the steps it imports, itself last
    ['ex01_pinv', 'ex02_pgv']
    >>> labbook.missing("ex01", "exercises")  # doctest: +ELLIPSIS
    ['ex01_pinv.weighted_pinv', 'ex01_pinv.null_space_projector'...]
"""
from __future__ import annotations

import ast
import html
import os
import tempfile
from pathlib import Path

from labkit import methods
from labkit import impl as impl_mod
from labkit.errors import InputError, LabkitError

#: the environment variable that chooses the implementation the notebooks run
ENV_IMPL = "LABKIT_IMPL"
#: set to 1 by the notebook tests: shorter sweeps where the full ones teach nothing more
ENV_QUICK = "LABKIT_LABBOOK_QUICK"

#: the implementation the notebooks run: $LABKIT_IMPL, else what --impl means for the CLI (the
#: reference where it is installed, the student's exercises in a handout)
IMPL: str = impl_mod.default(os.environ.get(ENV_IMPL) or None, note=False)
QUICK: bool = os.environ.get(ENV_QUICK, "") == "1"


class NotWritten(Exception):
    """A step whose functions are still stubs: one line, and the notebook stops at that cell (Run All stops too)."""

    def _render_traceback_(self):  # IPython shows this instead of a traceback
        return [str(self)]


def _step_name(step: str) -> str:
    from labkit.grading import select_steps

    (name,) = select_steps(step)
    return name


def needs(step: str, impl: str | None = None) -> list[str]:
    """The steps ``step`` runs on in ``impl``: those its file imports and those its method's record calls (MBPD:
    ex08's preview_quantities), recursively, itself last; read from the source without running it."""
    impl = impl or IMPL
    folder = impl_mod.folder_of(impl)
    order = impl_mod.STEPS
    seen: list[str] = []

    def visit(s: str):
        if s in seen:
            return
        for m in methods.METHODS.values():
            if m.step == s:
                for dep in dict.fromkeys(f.split(".")[0] for f in m.functions):
                    if dep != s:
                        visit(dep)
        try:
            tree = ast.parse((folder / f"{s}.py").read_text()) if folder is not None else None
        except (OSError, SyntaxError, ValueError):
            tree = None
        for node in ast.walk(tree) if tree is not None else ():
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                names = [node.module] if node.module else [a.name for a in node.names]
                for dep in names:
                    if dep in order and dep != s:
                        visit(dep)
        seen.append(s)

    visit(_step_name(step))
    return seen


def missing(step: str, impl: str | None = None) -> list[str]:
    """The functions of ``step`` and the steps it imports still raising the stub's NotImplementedError."""
    impl = impl or IMPL
    todo = impl_mod.not_implemented(impl)
    return [f for s in needs(step, impl) for f in todo if f.startswith(s + ".")]


def _where(impl: str) -> str:
    if impl == "solutions":
        return "the reference solutions"
    if impl == "exercises":
        folder = impl_mod.folder_of(impl)
        return f"your code in {folder}" if folder is not None else "your code in exercises/"
    return f"your code in {impl}"


def start() -> str:
    """Every notebook's first cell: step files autoreload, a labkit error is one line, and it says which code runs."""
    try:
        from IPython import get_ipython
    except ImportError:
        ip = None
    else:
        ip = get_ipython()
    # labkit's figure modules select Agg when imported: imported first, the inline backend wins
    import labkit.figures.ch2  # noqa: F401
    import labkit.figures.ch3  # noqa: F401
    import labkit.figures.compare  # noqa: F401
    import labkit.figures.sweep  # noqa: F401

    if ip is not None:
        ip.run_line_magic("load_ext", "autoreload")
        ip.run_line_magic("autoreload", "2")
        ip.run_line_magic("matplotlib", "inline")

        def one_line(shell, etype, value, tb, tb_offset=None):
            # the CLI's rule: a labkit error is one line saying what is wrong and what to do
            shell._showtraceback(etype, value, [f"{etype.__name__}: {value}"])

        ip.set_custom_exc((LabkitError,), one_line)
    import matplotlib

    matplotlib.rcParams.update({"figure.dpi": 90, "figure.figsize": (8.0, 3.6), "axes.grid": True})
    how = "" if os.environ.get(ENV_IMPL) else f" (set {ENV_IMPL}=PATH before starting Jupyter to run another folder)"
    print(f"labkit lab book: running {_where(IMPL)}{how}")
    return IMPL


def step(name: str):
    """Step ``name`` ("ex02", "ex02_pgv") of :data:`IMPL`, or :class:`NotWritten` while it or an import is a stub."""
    full = _step_name(name)
    todo = missing(full)
    if todo:
        own = [f.split(".")[1] for f in todo if f.startswith(full + ".")]
        dep = list(dict.fromkeys(f.split(".")[0] for f in todo if not f.startswith(full + ".")))
        where = "exercises/" if impl_mod.package_name(IMPL) == "exercises" else f"{IMPL.rstrip('/')}/"
        files = ", ".join(where + s + ".py" for s in dep + ([full] if own else []))
        what = (f"{full} is not written yet: {', '.join(own)} still raise{'s' if len(own) == 1 else ''} "
                f"NotImplementedError" if own else f"{full} is written")
        if dep:
            what += f"{', and' if own else ', but'} it runs on {', '.join(dep)}, not written yet either" \
                if own else f", but it runs on {', '.join(dep)}, not written yet"
        raise NotWritten(f"{what}: write {files}, then run this cell again "
                         f"(labkit grade --step {(dep or [full])[0].split('_')[0]} checks it)")
    return getattr(impl_mod.load(IMPL), full)


#: characters a line of the self-check's table takes: what a notebook's output area shows unwrapped
TABLE_WIDTH = 110


def check(steps: str, impl: str | None = None):
    """The practice checks of ``steps`` ("ex02", "ex01,ex02") on ``impl`` (:data:`IMPL`) as ``labkit grade --step STEPS
    --inputs practice`` prints them, files as they are, in the sandboxed child; the :class:`labkit.grading.Report`."""
    from labkit import grading
    from labkit.cli import common
    from labkit.cli.grade import _print_table

    report = grading.grade(impl or IMPL, steps=steps, inputs="practice")
    width = common.console.width
    common.console.width = TABLE_WIDTH
    try:
        _print_table(report, None)
    finally:
        common.console.width = width
    return report


def replay(robot, t, q, *, path_xyz=None, caption: str = "", ref_q=None, info=None, height: int = 440):
    """The 3-D replay of ``q`` (rows at ``t``) inline: :func:`labkit.sim.replay.write_html`'s page in an iframe."""
    from IPython.display import HTML

    from labkit.sim.replay import write_html

    with tempfile.TemporaryDirectory(prefix="labkit-replay-") as d:
        page = write_html(Path(d) / "replay.html", robot, t, q, path_xyz=path_xyz, caption=caption,
                          ref_q=ref_q, info=info).read_text()
    # in a div: IPython warns on a bare <iframe> (it suggests IFrame, which cannot carry srcdoc)
    return HTML(f'<div><iframe title="{html.escape(caption or "labkit replay")}" srcdoc="{html.escape(page)}" '
                f'style="width:100%;height:{int(height)}px;border:1px solid #ddd"></iframe></div>')


def png(save, *args, **kwargs):
    """A figure labkit writes to a file (``save(*args, path, **kwargs)``, e.g. save_strobes) shown inline."""
    from IPython.display import Image

    with tempfile.TemporaryDirectory(prefix="labkit-figure-") as d:
        return Image(data=Path(save(*args, Path(d) / "figure.png", **kwargs)).read_bytes(), format="png")


def _cell(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def table(rows, columns=None, caption: str = ""):
    """``rows`` as an HTML table of ``columns`` (default: the first row's keys); floats to 4 digits, None as —."""
    from IPython.display import HTML

    rows = list(rows)
    columns = list(columns or (rows[0].keys() if rows else []))
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{_cell(r.get(c))}</td>" for c in columns) + "</tr>" for r in rows)
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return HTML(f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")


#: the folder of the jupytext sources in a source checkout
SOURCES = Path(__file__).resolve().parents[1] / "labbook"


def build(src=None, out=None, paired: bool = True, stale_only: bool = False) -> list[Path]:
    """The ``.ipynb`` of each jupytext ``src/NN_*.py`` (default ``labbook/``) into ``out`` (beside them), no outputs;
    ``paired``: saving writes the source too; ``stale_only``: missing or older ones only. Needs ``labkit[lab]``."""
    try:
        import jupytext
    except ImportError:
        raise InputError("building the lab book needs jupytext: pip install -c constraints.txt -e '.[lab]' "
                         "(make lab does it)") from None
    src = Path(src or SOURCES)
    out = Path(out or src)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for f in sorted(src.glob("[0-9][0-9]_*.py")):
        target = out / f"{f.stem}.ipynb"
        if stale_only and target.exists() and target.stat().st_mtime >= f.stat().st_mtime:
            continue
        nb = jupytext.read(f, fmt="py:percent")
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        if paired:
            nb.metadata.setdefault("jupytext", {})["formats"] = "ipynb,py:percent"
        else:
            nb.metadata.pop("jupytext", None)
        jupytext.write(nb, target, fmt="ipynb")
        written.append(target)
    return written


if __name__ == "__main__":  # make lab: the notebooks of a checkout's sources (a handout carries them built)
    for f in build(stale_only=True) if any(SOURCES.glob("[0-9][0-9]_*.py")) else []:
        print(f"lab book: {f}")
