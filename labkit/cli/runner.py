"""The one place that runs a labkit command: what a user sees when something goes wrong.

:func:`run` is the console entry, :func:`invoke` runs one command line; every command registered
through :class:`LabkitTyper` runs in :func:`command_body`. Exit codes (docs/robustness.md): 0 done,
1 a failed run on valid input, 2 refused input or an OS error (one line), 70 a bug (one line, the
trace in a file), 130 interrupted (the run's files undone). ``LABKIT_DEBUG=1`` prints warnings and traces.
"""
from __future__ import annotations

import codecs
import contextlib
import errno
import functools
import io
import os
import pathlib
import signal
import sys
import threading
import traceback
import typing
import warnings
from typing import Optional

import typer

from labkit import outputs
from labkit.errors import InputError, LabkitError
from labkit.outputs import OutputError, os_error

#: exit codes
OK, FAILED_RUN, BAD_INPUT, BUG, INTERRUPTED = 0, 1, 2, 70, 130


class Interrupted(BaseException):
    """SIGINT, SIGTERM or SIGHUP, the signal its argument (no ``except Exception`` swallows it; typer
    would turn a KeyboardInterrupt into exit 130 without a word)."""


# -- ASCII spellings for streams that cannot encode labkit's symbols ---------------------------------
_ASCII = {
    **dict(zip("τδΔγσπθωλμαβερφ", "tau delta Delta gamma sigma pi theta omega lambda mu alpha beta eps rho phi".split())),
    "µ": "u", "\u0307": "dot", "\u0308": "ddot", "ṡ": "sdot", "ẋ": "xdot", "ẍ": "xddot", "q̇": "qdot",
    "‖": "||", "≤": "<=", "≥": ">=", "≠": "!=", "≈": "~", "×": "x", "·": "*", "—": "--", "–": "-", "→": "->",
    "←": "<-", "±": "+/-", "°": "deg", "²": "^2", "³": "^3", "⁻": "^-", "¹": "^1", "•": "*", "…": "...",
    "′": "'", "″": "''", "∈": "in", "√": "sqrt", "∞": "inf", "∇": "grad", "’": "'", "‘": "'", "“": '"',
    "”": '"', "₀": "0", "₁": "1", "₂": "2", "ₖ": "k", "⊤": "T", "ᵀ": "T", "⁺": "+", "∂": "d", "∑": "sum",
    **dict.fromkeys("━─", "-"), **dict.fromkeys("│┃▏▕", "|"), **dict.fromkeys("╭╮╰╯┏┓┗┛┡┩╇┳┻╋┼├┤┬┴", "+"),
    "█": "#", "✓": "ok", "✗": "x",
}


def _ascii_spelling(err: UnicodeError):
    if not isinstance(err, UnicodeEncodeError):
        raise err
    s = err.object[err.start:err.end]
    return "".join(_ASCII.get(ch, "?") for ch in s), err.end


codecs.register_error("labkit-ascii", _ascii_spelling)


# -- the process ---------------------------------------------------------------------------------------
_state = threading.local()


def _encodes(stream, text: str) -> bool:
    try:
        text.encode(getattr(stream, "encoding", None) or "utf-8")
        return True
    except (UnicodeEncodeError, LookupError):
        return False


def prepare_process() -> dict:
    """Closed standard streams, streams that cannot encode τ or q̇ and MPLBACKEND made safe; returns
    what was wrong (``{"stdout_closed": True}``)."""
    found = {}
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            found[("stdin_closed", "stdout_closed", "stderr_closed")[fd]] = True
            nfd = os.open(os.devnull, os.O_RDWR)  # the lowest free descriptor: fd itself
            if nfd != fd:
                os.dup2(nfd, fd)
                os.close(nfd)
    if sys.stdin is None or found.get("stdin_closed"):
        sys.stdin = open(0, "r", closefd=False)  # noqa: SIM115 — reads nothing (/dev/null)
    for name, fd in (("stdout", 1), ("stderr", 2)):
        if getattr(sys, name) is None:
            setattr(sys, name, io.TextIOWrapper(open(fd, "wb", closefd=False), encoding="utf-8",  # noqa: SIM115
                                                line_buffering=True))
        stream = getattr(sys, name)
        # an ASCII or Latin-1 stream spells the symbols out; a file name of non-UTF-8 bytes (surrogates to
        # Python) is printed as those bytes on stdout, as the shell gave them, and escaped on stderr
        errors = "labkit-ascii" if not _encodes(stream, "τq̇‖≤—") else None if getattr(
            stream, "errors", "strict") != "strict" else "surrogateescape" if name == "stdout" else "backslashreplace"
        if errors:
            with contextlib.suppress(AttributeError, ValueError, io.UnsupportedOperation):
                stream.reconfigure(errors=errors)
    os.environ["MPLBACKEND"] = "Agg"
    if "matplotlib" in sys.modules:
        with contextlib.suppress(Exception):
            sys.modules["matplotlib"].use("Agg")
    return found


@contextlib.contextmanager
def interrupts():
    """SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` (main thread), except while files are moved."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if outputs.is_shielded():
            return
        raise Interrupted(signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def debug() -> bool:
    return os.environ.get("LABKIT_DEBUG", "") not in ("", "0")


# -- saying it -------------------------------------------------------------------------------------------
def one_line(text: str) -> str:
    r"""``text`` with every control character and line or paragraph separator as its escape (``\n``,
    ``\x85``, ``\u2028``): a message echoes what the user typed, and must stay one line.

        >>> one_line("--axis a\x85b: expected NAME=LO:HI:N")
        '--axis a\\x85b: expected NAME=LO:HI:N'
    """
    from labkit.schema import is_control

    if text.isprintable():
        return text
    return "".join(repr(c)[1:-1] if is_control(c) else c for c in text)


#: how :func:`say` opens each kind of line, and its style (an interrupt's line says it itself)
_KINDS = {"error": ("error:", "red"), "bug": ("labkit bug:", "red bold"), "interrupted": ("", "yellow")}


def say(line: str, kind: str = "error") -> None:
    """One line on stderr, never wrapped, its control characters spelled out (:func:`one_line`)."""
    from rich.text import Text

    from labkit.cli.common import err_console

    head, style = _KINDS[kind]
    text = Text.assemble((head, style), " " + one_line(line)) if head else Text(one_line(line), style)
    try:
        err_console.print(text, soft_wrap=True, highlight=False)
    except OSError:
        pass
    except UnicodeError:  # a stream that refuses a character of the line (never prepared by run())
        with contextlib.suppress(OSError, ValueError):
            sys.stderr.write(text.plain.encode("ascii", "backslashreplace").decode("ascii") + "\n")


def _with_cleanup(line: str) -> str:
    done = outputs.last_cleanup()
    return f"{line} ({done})" if done else line


def _raw_value(argv, opts) -> Optional[str]:
    """The value the user gave an option (``--ds abc`` or ``--ds=abc``), from the command line."""
    argv = list(argv or [])
    for i, a in enumerate(argv):
        o, eq, value = a.partition("=")
        if o in opts and (eq or i + 1 < len(argv)):
            return value if eq else argv[i + 1]
    return None


def _kind_of(p) -> str:
    """'float', 'integer', 'boolean', 'path' or '' for a typer parameter (from its annotation)."""
    ann = getattr(getattr(p, "type_descriptor", None), "annotation", None)
    args = [a for a in typing.get_args(ann) if a is not type(None)] if typing.get_origin(ann) is not None else []
    ann = args[0] if len(args) == 1 else ann
    return {float: "float", int: "integer", bool: "boolean", pathlib.Path: "path"}.get(ann, "")


def usage_line(e, argv=None) -> str:
    """click's usage error (three lines and a box) as one line saying what to do."""
    from typer._click import exceptions as ce

    ctx = getattr(e, "ctx", None)
    p = getattr(e, "param", None)  # the option or argument of a BadParameter (MissingParameter is one)
    where = ctx.command_path if ctx is not None else "labkit"
    helps = f"{where} --help lists {'the commands' if where == 'labkit' else 'the options'}"
    if isinstance(e, ce.NoSuchOption):
        # a hidden option (one renamed, labkit.cli.vocabulary.renamed) is no suggestion
        hidden = {o for q in (ctx.command.params if ctx is not None else ()) if getattr(q, "hidden", False)
                  for o in q.opts + q.secondary_opts}
        near = sorted(set(e.possibilities or ()) - hidden)
        alt = f" (did you mean {', '.join(near)}?)" if near else ""
        return f"{where} has no option {e.option_name}{alt}; {helps}"
    if isinstance(e, ce.MissingParameter):
        name = p.opts[0] if p is not None and p.opts and p.param_type_name == "option" else \
            getattr(p, "human_readable_name", None) or (getattr(p, "name", None) or "").upper() or "an argument"
        return f"{where} needs {name}; {helps}"
    if isinstance(e, ce.BadParameter):
        opt = (p.opts[0] if p.opts else p.human_readable_name) if p is not None else "a value"
        raw = _raw_value(argv, p.opts + p.secondary_opts) if p is not None else None
        # (a float, integer or path option's value never gets here: guard() refused it as typed)
        return f"{opt if raw is None else f'{opt} {raw!r}'}: {e.message}; {helps}"
    msg = " ".join(e.format_message().split())
    if msg.startswith("Got unexpected extra argument"):
        return _extra_line(e.format_message(), ctx, argv, where, helps)
    return f"{msg.rstrip('.')}; {helps}"


def _extra_line(msg: str, ctx, argv, where: str, helps: str) -> str:
    """click's "Got unexpected extra argument(s) ()" as the arguments quoted, and, when one follows a
    flag (``--gif ''``), that the flag takes no value."""
    msg = msg.replace("argument(s)", "arguments")
    inside = msg[msg.find("(") + 1:msg.rfind(")")] if "(" in msg else ""
    extra = inside.split(" ") if inside else [""]
    argv = list(argv or [])
    flags = {o for p in (getattr(getattr(ctx, "command", None), "params", None) or [])
             if getattr(p, "is_flag", False) for o in p.opts + p.secondary_opts}
    hint = next((f" ({argv[i - 1]} is a flag: it takes no value)" for i, a in enumerate(argv[1:], 1)
                 if a == extra[0] and argv[i - 1] in flags), "")
    shown = " ".join(repr(x) for x in extra)
    return f"{where}: unexpected argument{'s' if len(extra) > 1 else ''} {shown}{hint}; {helps}"


def _student_trace(e: BaseException) -> tuple[list, int]:
    """``e``'s frames from the first one in a student's step files on, and the index among them of the
    innermost student frame, when the innermost of labkit's, the reference's and the student's frames
    is the student's; ([], 0) when labkit's own code (or the reference's) raised."""
    names = [n if isinstance(n := frame.f_globals.get("__name__"), str) else ""
             for frame, _ in traceback.walk_tb(e.__traceback__)]
    from labkit.impl import is_students

    mine = [is_students(n) for n in names]
    ours = [b or n.split(".")[0] in ("labkit", "solutions") for n, b in zip(names, mine)]
    last = max((i for i, o in enumerate(ours) if o), default=None)
    if last is None or not mine[last]:
        return [], 0
    first = mine.index(True)
    return traceback.extract_tb(e.__traceback__)[first:], last - first


def _students_error(e: BaseException, trace: list, at: int, argv) -> int:
    """An exception the student's own code raised: what and where (their innermost frame), then its
    trace from their first frame on, without labkit's; exit code 1."""
    try:
        try:
            what = " ".join(str(e).split())[:300]
        except Exception:  # noqa: BLE001 — the student's __str__ may raise too
            what = "(its message could not be read)"
        f = trace[at]
        say(_with_cleanup(f"your code raised {type(e).__name__}: {what} (at {f.filename}:{f.lineno})") + "; its trace:")
        with contextlib.suppress(OSError, ValueError):
            sys.stderr.write("".join(traceback.format_list(trace)))
    except BaseException:  # noqa: BLE001 — nothing may escape the last handlers
        return _bug(e, argv)
    return FAILED_RUN


def _bug(e: BaseException, argv) -> int:
    """An exception labkit did not expect: one line, the trace in a file, exit code 70, whatever fails in it."""
    try:
        tb = traceback.format_exception(type(e), e, e.__traceback__)
        where = ""
        for fr in reversed(traceback.extract_tb(e.__traceback__)):
            parts = fr.filename.replace(os.sep, "/").split("/")
            # the innermost frame of labkit's own folders (a venv in /opt/labkit-env is not one)
            k = max((i for i, x in enumerate(parts) if x in ("labkit", "solutions", "exercises")), default=None)
            if k is not None:
                where = f" (at {'/'.join(parts[k:])}:{fr.lineno})"
                break
        report = [f"labkit {' '.join(argv or sys.argv[1:])}\n", f"python {sys.version.split()[0]}\n\n", *tb]
        recorded = getattr(_state, "warnings", None) or []
        if recorded:
            report.append("\nwarnings before it:\n")
            report += [f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}\n" for w in recorded]
        saved = outputs.write_crash_report("".join(report))
        if isinstance(e, MemoryError):
            what = "out of memory (a work budget should have refused this run)"
        elif isinstance(e, RecursionError):
            what = "RecursionError: " + str(e)[:200]
        else:
            what = " ".join(f"{type(e).__name__}: {e}".split())[:300]
        if debug():
            sys.stderr.write("".join(tb))
        say(_with_cleanup(f"{what}{where}; the full trace is in {saved or '(no folder could take it)'}: please "
                          f"report it"), "bug")
    except BaseException:  # noqa: BLE001 — nothing may escape the last handler
        with contextlib.suppress(BaseException):
            sys.stderr.write(f"labkit bug: {type(e).__name__} (and the crash report failed too); please report it\n")
    return BUG


# -- the command body --------------------------------------------------------------------------------------
def command_body(fn, lists=None):
    """``fn`` (a command's callback) run inside a :func:`labkit.outputs.session`, under its ``--force``,
    warnings recorded, stdout flushed before the files are kept (a full stdout fails the run);
    ``lists(as_json)`` prints the command's tasks for ``--task list`` instead."""
    @functools.wraps(fn)
    def body(*args, **kwargs):
        call = fn if lists is None or kwargs.get("task") != "list" else \
            lambda *_, **kw: lists(kw.get("as_json", False))

        with warnings.catch_warnings(record=True) as recorded:
            warnings.simplefilter("default")
            _state.warnings = recorded
            with outputs.session(completed=(SystemExit, typer.Exit)), \
                    outputs.allow_overwrite(bool(kwargs.get("force"))):
                try:
                    rv = call(*args, **kwargs)
                finally:
                    if debug():
                        for w in recorded:
                            sys.stderr.write(warnings.formatwarning(w.message, w.category, w.filename, w.lineno))
                _flush_stdout()
                return rv

    body.__labkit_runner__ = True
    return body


def _flush_stdout() -> None:
    """stdout flushed; a full or failing one is one line (the results did not reach it)."""
    try:
        sys.stdout.flush()
    except OSError as e:
        if e.errno == errno.EPIPE:
            raise
        _quiet_stdout()
        raise OutputError(_stdout_line(e), name="stdout", path="stdout") from None


def _stdout_line(e: OSError) -> str:
    return (f"cannot write to stdout: {e.strerror or e}; the results were not printed (redirect stdout to a file "
            f"with room, or > /dev/null)")


class LabkitTyper(typer.Typer):
    """The app's Typer: every command registered through it runs inside :func:`command_body`."""

    def command(self, *args, **kwargs):
        from labkit.cli.vocabulary import PanelCommand

        kwargs.setdefault("cls", PanelCommand)  # --help in panels
        lists = kwargs.pop("lists", None)  # the command's printer of --task list
        deco = super().command(*args, **kwargs)

        def register(fn):
            deco(command_body(fn, lists))
            return fn

        return register


# -- names ----------------------------------------------------------------------------------------------------
#: options whose values are names labkit knows (robots, tasks, methods, ...): matched without
#: regard to case by every command, and never blank
NAME_OPTIONS = ("--robot", "--task", "--method", "--plant", "--controller", "--figures", "--gamma-mode", "--step",
                "--joint-limits", "--only")


def normalize_names(argv: list) -> list:
    """``argv`` with the values of :data:`NAME_OPTIONS` stripped and in lower case; a blank one
    (``--figures ','``) is refused with the option's name."""
    out, i = list(argv), 0
    while i < len(out) and out[i] != "--":
        opt, eq, val = out[i].partition("=")
        at = i if eq else i + 1  # --robot=LWR4 or --robot LWR4
        if opt in NAME_OPTIONS and at < len(out):
            val = val if eq else out[at]
            if not val.replace(",", " ").strip():
                raise InputError(f"{opt} {val!r}: give a name (labkit {out[0]} --help lists the choices)")
            out[at] = f"{opt}={val.strip().lower()}" if eq else val.strip().lower()
            i = at
        i += 1
    return out


# -- values of the options, as typed --------------------------------------------------------------------
def _checked_value(p, kind: str, value, ctx) -> None:
    """A path or number option's value as typed, refused in one line before typer reads it: an empty
    path (typer reads '' as the current folder), a path with a control character, a number
    :mod:`labkit.literals` does not read (typer would take 1_000 and refuse ５)."""
    from labkit import literals
    from labkit.schema import control_character

    if not isinstance(value, str):
        return  # a default, or no value
    opt = p.opts[0] if p.opts else (p.name or "a value")
    where = ctx.command_path if ctx is not None else "labkit"
    if kind == "path":
        if not value.strip():
            raise InputError(f"{opt} {value!r}: an empty path; give a name (. for the current folder)", name=opt,
                             value=value, expected="a path")
        if control_character(value):
            raise InputError(f"{opt} '{one_line(value)}': the path holds a control character (a newline, a tab, ...), "
                             f"which would break every line that names it; rename it", name=opt, value=value,
                             expected="a path without control characters")
        return
    why = literals.hint(value, integer=kind == "integer")
    if why is not None:  # worded as click's usage errors are (usage_line), with the reason when there is one
        expected = "a whole number (such as 1000)" if kind == "integer" else "a number (such as 0.001, 1e-3)"
        raise InputError(f"{opt} {one_line(repr(value))}: expected {expected}{': ' + why if why else ''}; {where} "
                         f"--help lists the options", name=opt, value=value, expected=expected)


def guard(cmd):
    """``cmd`` (the click command of the app) with every path, float and integer option of every
    command checked as typed (:func:`_checked_value`); returns it."""
    for sub in getattr(cmd, "commands", {}).values():
        guard(sub)
    for p in getattr(cmd, "params", []):
        kind = _kind_of(p)  # (a list of values arrives as a tuple, which _checked_value lets pass)
        if kind not in ("path", "float", "integer") or getattr(p, "__labkit_guard__", False):
            continue
        def process_value(ctx, value, _p=p, _kind=kind, _orig=p.process_value):
            _checked_value(_p, _kind, value, ctx)
            return _orig(ctx, value)

        p.process_value = process_value
        p.__labkit_guard__ = True
    return cmd


_COMMAND: dict = {}


def command():
    """The app as one click command, its options guarded (:func:`guard`); built once for the commands
    registered (a test's command added or removed builds it again)."""
    import typer.main

    from labkit.cli.app import app

    key = tuple(app.registered_commands)
    if key not in _COMMAND:
        _COMMAND.clear()
        _COMMAND[key] = guard(typer.main.get_command(app))
    return _COMMAND[key]


# -- running -------------------------------------------------------------------------------------------------
def invoke(argv) -> int:
    """Run one command line in this process and return its exit code, every error one line.
    Re-entrant (``labkit demo``'s steps): a nested run re-raises an interrupt, which ends the demo."""
    from typer._click import exceptions as ce

    nested = getattr(_state, "depth", 0) > 0
    if not nested:
        outputs.reset_cleanup()
    _state.depth = getattr(_state, "depth", 0) + 1
    try:
        rv = command()(args=normalize_names(argv), standalone_mode=False, prog_name="labkit")
        return rv if isinstance(rv, int) else OK
    except Interrupted as e:
        if nested:
            raise
        signum = e.args[0] if e.args else signal.SIGINT
        name = {signal.SIGINT: "", signal.SIGTERM: " (SIGTERM)"}.get(signum, f" (signal {signum})")
        done = outputs.last_cleanup()
        say(f"interrupted{name}; " + (done if done else "no file was written"), "interrupted")
        return INTERRUPTED
    except typer.Abort:
        say("interrupted; no file was written", "interrupted")
        return INTERRUPTED
    except typer.Exit as e:
        return e.exit_code
    except ce.NoArgsIsHelpError as e:
        with contextlib.suppress(OSError):
            e.show()
        return BAD_INPUT
    except ce.ClickException as e:
        say(usage_line(e, argv))
        return BAD_INPUT
    except LabkitError as e:
        from labkit.cli.errors import user_message

        say(_with_cleanup(" ".join(user_message(e).split("\n"))))
        return BAD_INPUT
    except SystemExit as e:
        ctx = e.__context__
        if e.code == 1 and isinstance(ctx, OSError) and ctx.errno == errno.EPIPE:  # typer's own exit on a closed pipe (| head)
            return _quiet_stdout(141)
        if e.code is None or isinstance(e.code, int):
            return e.code or OK
        say(str(e.code))
        return BAD_INPUT
    except OSError as e:
        if e.errno == errno.EPIPE:  # the reader of our output went away (| head): as if killed by SIGPIPE
            return _quiet_stdout(141)
        if e.filename is not None:
            line = os_error(e.filename, e, "use").message
        else:
            line = _stdout_line(e) if _stdout_broken(e) else f"{e.strerror or e}"
        say(_with_cleanup(line))
        return BAD_INPUT
    except (Exception, RecursionError, MemoryError) as e:  # noqa: BLE001 — the bug line is the point
        trace, at = _student_trace(e)
        return _students_error(e, trace, at, argv) if trace else _bug(e, argv)
    finally:
        _state.depth -= 1


def _stdout_broken(e: OSError) -> bool:
    """Whether stdout failed: an OSError without a file name raised where rich or labkit's printers write."""
    frames = traceback.extract_tb(e.__traceback__)
    broken = any(f.filename.replace(os.sep, "/").endswith(("rich/console.py", "labkit/cli/common.py")) for f in frames)
    if broken:
        _quiet_stdout()
    return broken


def _quiet_stdout(code: int = BAD_INPUT) -> int:
    """stdout pointed at /dev/null, so the interpreter's final flush does not print 'Exception ignored'; ``code``."""
    with contextlib.suppress(OSError, ValueError):
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, 1)
        os.close(fd)
    return code


def run(argv=None) -> int:
    """The console entry: prepare the process, run the command line, return the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    found = prepare_process()
    if found.get("stdout_closed"):
        say("stdout is closed, so labkit's results would be lost; redirect it instead (> FILE, or > /dev/null "
            "to drop them)")
        return BAD_INPUT
    with interrupts():
        try:
            code = invoke(argv)
        except Interrupted:  # between commands (demo's loop): the same clean exit
            say("interrupted", "interrupted")
            code = INTERRUPTED
        try:
            sys.stdout.flush()
        except OSError as e:
            if e.errno == errno.EPIPE:
                return _quiet_stdout(141)
            _quiet_stdout()
            say(f"cannot write to stdout: {e.strerror or e}")
            return BAD_INPUT
        except Interrupted:
            return INTERRUPTED
    return code


def main(argv=None) -> int:
    """``labkit`` and ``python -m labkit``: exit with :func:`run`'s code (0 returns)."""
    code = run(argv)
    if code:
        sys.exit(code)
    return 0
