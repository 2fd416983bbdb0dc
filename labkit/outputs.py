"""Where labkit writes files, the one module that does (docs/robustness.md "Files"; tests/robustness/test_outputs.py).

A command run is a :func:`session`: in every folder it writes to, a flocked staging folder
``.labkit-stage-*`` lists the names it claimed and holds each file written whole, flushed, then
renamed into place (the file it replaces kept there until the run ends). A failed or interrupted
run is undone (``keep=True`` files stay). Every OS error is one line.

Example:
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> write_text(d / "a.txt", "x") == d / "a.txt"
    True
    >>> try:
    ...     claim(d / "a.txt")
    ... except OverwriteError as e:
    ...     print("refused")
    refused
    >>> with allow_overwrite(True):
    ...     _ = write_text(d / "a.txt", "y")
    >>> (d / "a.txt").read_text(), sorted(p.name for p in d.iterdir())
    ('y', ['a.txt'])
"""
from __future__ import annotations

import collections
import contextlib
import errno
import fcntl
import json
import os
import shutil
import stat
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Optional

from labkit.errors import InputError

#: a claim is refused when the folder's file system has less free space than this [bytes]
MIN_FREE_BYTES = 1 << 20
#: the file a folder labkit wrote whole holds: ``--force`` replaces only such a folder
FOLDER_MARK = ".labkit-folder"
_STAGE = ".labkit-stage-"

_allow = False
_named_by: Optional[str] = None
_shield = 0
_sessions: list = []  #: the open sessions, innermost last
#: what failed sessions undid since :func:`reset_cleanup`, (path, is folder) pairs, and how it is said
_SAID = {"removed": "removed the {} this run wrote", "restored": "put back the {} it had replaced",
         "lost": "could not put back {}", "kept": "kept {} (this run's record)"}
_undone: dict = {k: [] for k in _SAID}
_UMASK = os.umask(0o022)
os.umask(_UMASK)


class OutputError(InputError):
    """An output cannot be written: the path, the reason, what to do."""

    FIELDS = InputError.FIELDS + ("path", "reason")


class OverwriteError(OutputError):
    """An output exists and ``--force`` was not given."""


class ClaimedError(OutputError):
    """Another live labkit run claimed the name."""


def _error(cls, p, text: str):
    return cls(text, name=str(p), path=str(p))


_HINTS = {
    errno.EACCES: "give a folder you can write to", errno.EPERM: "give a folder you can write to",
    errno.EROFS: "the file system is read-only: give a folder on another one",
    errno.ENOSPC: "the disk is full: free some space or write elsewhere",
    errno.EDQUOT: "your disk quota is used up: free some space or write elsewhere",
    errno.EFBIG: "the file is larger than the file-size limit (ulimit -f) allows",
    errno.ENAMETOOLONG: "give a shorter name", errno.ELOOP: "the path is a loop of symbolic links",
    errno.ENOTDIR: "a part of the path is a file, not a folder", errno.EISDIR: "it is a folder",
    errno.ENOENT: "a folder on the way does not exist or cannot be made",
    errno.EIO: "the device reported an I/O error",
}


def os_error(path, e: OSError, doing: str = "write") -> OutputError:
    """``e`` as one line naming ``path``: ``cannot write figs/a.png: No space left on device; …``."""
    reason, hint = e.strerror or str(e), _HINTS.get(e.errno or 0)
    return OutputError(f"cannot {doing} {path}: {reason}" + (f"; {hint}" if hint else ""), name=str(path),
                       path=str(path), reason=reason)


_KINDS = {stat.S_IFDIR: "a folder", stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFCHR: "a character device",
          stat.S_IFBLK: "a block device", stat.S_IFSOCK: "a socket", stat.S_IFREG: "a file"}
_WORDS = {".png": ("figure", "figures"), ".json": ("result file", "result files"), ".csv": ("table", "tables"),
          ".gif": ("animation", "animations"), ".mp4": ("animation", "animations"), ".html": ("page", "pages")}


def _kind(mode: int) -> str:
    return _KINDS.get(stat.S_IFMT(mode), "not a regular file")


def _kinds(paths) -> str:
    """'2 figures', '1 result file and 1 animation' ((path, is folder) pairs)."""
    counts = collections.Counter(("folder", "folders") if is_folder else _WORDS.get(Path(p).suffix.lower(),
                                 ("file", "files")) for p, is_folder in paths)
    parts = [f"{n} {one if n == 1 else many}" for (one, many), n in counts.items()]
    return " and ".join(filter(None, [", ".join(parts[:-1]), parts[-1]]))


@contextlib.contextmanager
def allow_overwrite(flag: bool = True, named_by: Optional[str] = None):
    """``--force`` within the block; ``named_by`` ("--gradebook file") ends a refusal's "or give another ..."."""
    global _allow, _named_by
    old, _allow = (_allow, _named_by), bool(flag)
    _named_by = named_by or old[1]
    try:
        yield
    finally:
        _allow, _named_by = old


@contextlib.contextmanager
def shielded():
    """No interrupt while files are moved or put back (the runner's handler asks :func:`is_shielded`)."""
    global _shield
    _shield += 1
    try:
        yield
    finally:
        _shield -= 1


def is_shielded() -> bool:
    return _shield > 0


def _remove(p) -> bool:
    """``p`` removed, a folder whole; False when it was not there or stays."""
    try:
        shutil.rmtree(p) if os.path.isdir(p) and not os.path.islink(p) else os.unlink(p)
        return True
    except OSError:
        return False


def _marked(p: Path) -> bool:
    return os.path.isfile(p / FOLDER_MARK) and not os.path.islink(p / FOLDER_MARK)


def _inside(target: str, base: str) -> bool:
    return os.path.commonpath([target, base]) == base


def _link(src: Path, dst: Path) -> None:
    """A hard link ``dst`` of ``src``: fails when ``dst`` exists, so nothing is ever clobbered."""
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError as e:
        if e.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EMLINK, errno.EXDEV):
            raise
        os.rename(src, dst)  # a file system without hard links


def _mark(text: str) -> str:
    return f"{text} {' '.join(sys.argv[1:])}"[:300]


def _flock(path, flags: int = fcntl.LOCK_EX) -> int:
    """An open descriptor of ``path`` holding an flock (OSError when ``LOCK_NB`` finds it held)."""
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, flags)
    except OSError:
        os.close(fd)
        raise
    return fd


@contextlib.contextmanager
def _locked(folder: Path, shown):
    """An flock on ``folder`` itself, so that two runs never both see a name free."""
    try:
        fd = _flock(folder)
    except OSError as e:
        raise os_error(shown, e, "write in") from None
    try:
        yield
    finally:
        os.close(fd)


class _Stage:
    """``.labkit-stage-*`` in ``folder``: the run's temporary files, the ones it replaced (``old/``),
    the names it claimed (``claims/``); flocked while the run lives."""

    def __init__(self, folder: Path, shown):
        self.folder = folder
        self.claims: dict = {}  #: name -> {"keep", "force", "folder"}
        self.done: dict = {}  #: name put in place -> whether its old entry is in old/
        with _locked(folder, shown):
            try:
                self.dir = Path(tempfile.mkdtemp(prefix=_STAGE, dir=folder))
            except OSError as e:
                raise os_error(shown, e, "write in") from None
            self.fd = _flock(self.dir)
            try:
                for sub in ("old", "claims"):
                    os.mkdir(self.dir / sub)
                (self.dir / "owner").write_text(_mark(f"pid {os.getpid()}: labkit"), encoding="utf-8",
                                                errors="backslashreplace")
            except OSError as e:
                self.close()
                raise os_error(shown, e, "write in") from None

    def claim(self, name: str, shown, how: dict) -> None:
        """Refuse ``name`` when another live run's staging folder lists it (removing those killed runs left)."""
        with _locked(self.folder, shown):
            for other in [self.folder / e for e in os.listdir(self.folder) if e.startswith(_STAGE)]:
                try:  # a killed run's: nothing in it was ever put in place
                    fd = _flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    _remove(other)
                    os.close(fd)
                except OSError:  # held by a live run, this one included (or gone)
                    if os.path.lexists(other / "claims" / name):
                        who = "unknown"
                        with contextlib.suppress(OSError):
                            who = (other / "owner").read_text(encoding="utf-8", errors="replace")
                        raise _error(ClaimedError, shown, f"{shown} is being written by another labkit run ({who}); "
                                     f"wait for it to finish, or give another name or folder") from None
            try:
                (self.dir / "claims" / name).touch()
            except OSError as e:
                raise os_error(shown, e) from None
        self.claims[name] = how

    def put(self, name: str, src: Path, shown) -> None:
        """``src`` renamed to ``folder/name``; what was there kept in ``old/`` unless it is this run's or ``keep``."""
        target, c, mine = self.folder / name, self.claims[name], name in self.done
        appeared = f"{shown} appeared while this run was writing it"
        with shielded():
            try:
                st = os.lstat(target)
            except FileNotFoundError:
                try:
                    if os.path.isdir(src):
                        os.rename(src, target)
                    else:  # a link: src itself is removed by writing() (no longer there without hard links)
                        _link(src, target)
                except FileExistsError:
                    raise _error(OverwriteError, shown, f"{appeared} (another program made it); not overwritten: "
                                 f"rerun with --force to replace it") from None
                self.done.setdefault(name, False)
                return
            if not (c["force"] or _allow or mine):
                raise _error(OverwriteError, shown, f"{appeared}; not overwritten: rerun with --force to replace it")
            is_dir = stat.S_ISDIR(st.st_mode)
            if is_dir and not _marked(target):  # made while the run worked (the claim refused one)
                raise _error(OutputError, shown, f"{shown} is a folder labkit did not write (no {FOLDER_MARK}), "
                             f"made while this run was working; it is not replaced: remove or rename it, or give "
                             f"another name")
            if not mine and not c["keep"]:
                old = self.dir / "old" / name
                os.rename(target, old) if is_dir else _link(target, old)
                self.done[name] = True
            elif is_dir:
                shutil.rmtree(target)
            os.replace(src, target)
            self.done.setdefault(name, False)  # a kept one is this run's now, as a new file is

    def end(self, ok: bool) -> None:
        """The staging folder removed; when the run failed, its new files too, the replaced ones put back."""
        new = [name for name, replaced in self.done.items() if not replaced]
        for name in [] if ok else reversed(new):
            target, c = self.folder / name, self.claims[name]
            if c["keep"]:  # a record of the failed run itself (a grade's results.json)
                _undone["kept"].append((target, False))
            elif _remove(target):
                _undone["removed"].append((target, c["folder"]))
        for name in [] if ok else [name for name, replaced in self.done.items() if replaced]:
            target, old = self.folder / name, self.dir / "old" / name
            try:
                if os.path.isdir(old) or os.path.isdir(target) and not os.path.islink(target):
                    _remove(target)  # a folder is put back whole
                os.replace(old, target)
                _undone["restored"].append((target, self.claims[name]["folder"]))
            except OSError:
                _undone["lost"].append((target, False))
        self.close()

    def close(self) -> None:
        _remove(self.dir)
        with contextlib.suppress(OSError):
            os.close(self.fd)


def reset_cleanup() -> None:
    for v in _undone.values():
        v.clear()


def last_cleanup() -> Optional[str]:
    """What failed sessions undid since :func:`reset_cleanup` ('removed the 2 figures this run wrote')."""
    return "; ".join(said.format(_kinds(v) if k in ("removed", "restored") else ", ".join(str(p) for p, _ in v))
                     for k, said in _SAID.items() if (v := _undone[k])) or None


@contextlib.contextmanager
def session(completed: tuple = (SystemExit,)):
    """One command run: its files kept when the block ends normally or by a ``completed`` exception (an
    exit code on purpose), else undone; a nested one hands its files to the outer one."""
    s = SimpleNamespace(stages=[], made=[])
    _sessions.append(s)
    ok = False
    try:
        yield
        ok = True
    except completed:
        ok = True
        raise
    finally:
        _sessions.pop()
        if ok and _sessions:
            _sessions[-1].stages += s.stages
            _sessions[-1].made += s.made
        else:
            with shielded():
                for st in reversed(s.stages):
                    st.end(ok)
                for d in [] if ok else reversed(s.made):
                    with contextlib.suppress(OSError):
                        os.rmdir(d)


def _run():
    """The current session, or one for this call alone (a write outside any command)."""
    return contextlib.nullcontext() if _sessions else session()


def _staged(folder: Path, shown, check=None) -> _Stage:
    """The current session's stage in ``folder`` (absolute), made with its parents where new (each level
    removed if the run fails; ``check()`` runs once they are there), on a disk with room."""
    missing, p = [], folder
    while not os.path.lexists(p) and p.parent != p:
        missing.append(p)
        p = p.parent
    if not os.path.isdir(p):
        try:
            kind = _kind(os.stat(p).st_mode)
        except OSError as e:
            raise os_error(shown, e, "use the folder") from None
        raise _error(OutputError, shown, f"{shown}: {p} is {kind}, not a folder; give a folder name")
    for d in reversed(missing):
        try:
            os.mkdir(d)
        except OSError as e:
            raise os_error(d, e, "create the folder") from None
        _sessions[-1].made.append(d)
    if check is not None:
        check()
    stage = next((st for st in _sessions[-1].stages if st.folder == folder), None)
    if stage is None:
        stage = _Stage(folder, shown)
        _sessions[-1].stages.append(stage)
    with contextlib.suppress(OSError):
        st = os.statvfs(folder)
        if st.f_blocks and st.f_bavail * st.f_frsize < MIN_FREE_BYTES:
            raise _error(OutputError, shown, f"cannot write in {shown}: its disk is full ({st.f_bavail * st.f_frsize} "
                         f"bytes free); free some space or write elsewhere")
    return stage


def folder(path, what: str = "--out") -> Optional[Path]:
    """The output folder ``path`` made and proved writable (its staging folder made), before any work."""
    if path is None:
        return None
    if not str(path).strip():
        raise _error(OutputError, what, f"{what} '': give a folder name")
    with _run():
        _staged(Path(os.path.abspath(path)), Path(path))
    return Path(path)


def _precious(key: Path) -> Optional[str]:
    """Why the folder ``key`` may never be replaced whole, or None."""
    real, home = os.path.realpath(key), os.path.expanduser("~")
    if real == os.path.realpath(os.sep):
        return "the root folder"
    if _inside(os.path.realpath(os.getcwd()), real):
        return "the current folder or one that holds it"
    if home not in ("~", "") and _inside(os.path.realpath(home), real):
        return "your home folder or one that holds it"
    return None


def _check_existing(p: Path, key: Path, is_folder: bool) -> None:
    """Raises when what is at ``key`` may not be replaced by this run."""
    try:
        mode = os.lstat(key).st_mode
    except FileNotFoundError:
        return
    except OSError as e:
        raise os_error(p, e) from None
    where = _named_by or ("name" if is_folder or p.suffix == ".json" else "--out folder")
    if stat.S_ISLNK(mode):
        if is_folder or not _inside(os.path.realpath(key), os.path.realpath(key.parent)):
            raise _error(OutputError, p, f"{p} is a symbolic link to {os.readlink(key)}"
                         f"{'' if is_folder else ', outside ' + str(key.parent)}: labkit does not write through "
                         f"links; remove the link or give another name")
    elif stat.S_ISDIR(mode):
        if not _marked(key):
            raise _error(OutputError, p, f"{p} is a folder labkit did not write (no {FOLDER_MARK}: never replaced, "
                         f"even with --force); remove or rename it, or give another {where}")
        if not _allow:
            raise _error(OverwriteError if is_folder else OutputError, p,
                         f"{p} is a folder labkit wrote (it has {FOLDER_MARK}): rerun with --force to replace it, "
                         f"or give another name")
        return
    elif is_folder or not stat.S_ISREG(mode):
        raise _error(OutputError, p, f"{p} is {_kind(mode)}, where labkit would write a folder; give another name"
                     if is_folder else f"{p} is {_kind(mode)}, where labkit would write a file; labkit writes regular "
                                       f"files only, or give another {where}")
    if not _allow:
        raise _error(OverwriteError, p, f"{p} exists: rerun with --force to overwrite it, or give another {where}")
    if stat.S_ISREG(mode) and os.geteuid() != 0 and not os.access(key, os.W_OK):
        raise _error(OutputError, p, f"{p} is read-only: make it writable (chmod u+w) or give another name")


def _claim(path, keep: bool, is_folder: bool) -> tuple:
    """``path`` checked and claimed in the current session (a second claim is harmless); (path, key, stage)."""
    p = Path(path)
    if not str(path).strip() or p.name in ("", ".", ".."):
        raise _error(OutputError, path, f"{str(path)!r} is not a {'folder' if is_folder else 'file'} name; give one")
    key = Path(os.path.abspath(p))
    why = _precious(key) if is_folder else None
    if why:
        raise _error(OutputError, p, f"{p} is {why}: labkit writes a new folder there, it never replaces that one; "
                     f"give a new folder name")
    for s in _sessions:
        for stage in s.stages:
            if stage.folder == key.parent and key.name in stage.claims:  # claimed by this run already
                c = stage.claims[key.name]
                c["force"] |= _allow
                c["keep"] |= keep
                return p, key, stage
    stage = _staged(key.parent, p.parent, lambda: _check_existing(p, key, is_folder))
    stage.claim(key.name, p, {"keep": keep, "force": _allow, "folder": is_folder})
    return p, key, stage


def claim(path, keep: bool = False, folder: bool = False) -> Path:
    """``path`` checked and reserved before the work; ``keep``: it stays when the run fails (results.json);
    ``folder``: for a folder written whole (the handout), never the user's, the root, home or current one."""
    with _run():
        return _claim(path, keep, folder)[0]


@contextlib.contextmanager
def writing(path, keep: bool = False, folder: bool = False):
    """Claim ``path`` and yield a temporary path beside it to fill (with ``folder``, a folder holding
    :data:`FOLDER_MARK`); flushed and renamed into place when the block ends normally, else removed.

    Example:
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> with writing(d / "v.bin") as tmp:
        ...     _ = tmp.write_bytes(b"frames")  # in labkit: ffmpeg given str(tmp)
        >>> (d / "v.bin").read_bytes()
        b'frames'
    """
    with _run():
        p, key, stage = _claim(path, keep, folder)
        try:
            if folder:
                tmp = Path(tempfile.mkdtemp(prefix="folder-", dir=stage.dir))
                os.chmod(tmp, 0o777 & ~_UMASK)  # mkdtemp makes it private; an output folder is as any other
                (tmp / FOLDER_MARK).write_text(_mark("written by labkit") + "\n", encoding="utf-8",
                                               errors="backslashreplace")
            else:  # with the suffix of the name (writers read the format from it), as readable as any output
                fd, name = tempfile.mkstemp(dir=stage.dir, prefix="part-", suffix=key.suffix)
                os.fchmod(fd, 0o666 & ~_UMASK)
                os.close(fd)
                tmp = Path(name)
        except OSError as e:
            raise os_error(p, e, "create a folder beside" if folder else "write") from None
        try:
            yield tmp
            if not folder:
                with open(tmp, "rb") as f:
                    os.fsync(f.fileno())
            stage.put(key.name, tmp, p)
        except OSError as e:
            raise os_error(p, e) from None
        finally:
            with shielded():
                _remove(tmp)


def _write(path, writer, keep: bool = False) -> Path:
    with writing(path, keep) as tmp:
        writer(tmp)
    return Path(path)


def write_bytes(path, data: bytes, keep: bool = False) -> Path:
    """``data`` into ``path``, atomically (see the module docstring)."""
    return _write(path, lambda tmp: tmp.write_bytes(data), keep=keep)


def write_text(path, text: str, keep: bool = False) -> Path:
    """``text`` as UTF-8 into ``path``, atomically; a surrogate (a byte of a non-UTF-8 name) as its escape ``\\udcff``."""
    return write_bytes(path, text.encode("utf-8", "backslashreplace"), keep=keep)


def write_json(path, obj, keep: bool = False) -> Path:
    """``obj`` as indented JSON (no NaN: it is not JSON) into ``path``, atomically."""
    return write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n", keep=keep)


def save_figure(fig, path, **savefig_kw) -> Path:
    """A matplotlib figure written to ``path`` (format from its suffix), atomically."""
    fmt = savefig_kw.pop("format", None) or Path(path).suffix.lstrip(".") or "png"
    return _write(path, lambda tmp: fig.savefig(tmp, format=fmt, **savefig_kw))


def save_image(img, path, **pil_kw) -> Path:
    """A PIL image written to ``path`` (``format=`` or the suffix; ``save_all`` for a GIF), atomically."""
    fmt = pil_kw.pop("format", None) or Path(path).suffix.lstrip(".").upper() or "PNG"
    return _write(path, lambda tmp: img.save(tmp, format=fmt, **pil_kw))


def read_regular(path, limit: int) -> Optional[bytes]:
    """The bytes of ``path`` if a regular file of at most ``limit`` bytes, else None (no link, FIFO, device)."""
    try:
        with open(os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK), "rb", buffering=0) as f:
            st = os.fstat(f.fileno())
            return f.read(limit) if stat.S_ISREG(st.st_mode) and st.st_size <= limit else None
    except OSError:
        return None


def jsonable(obj):
    """numpy arrays and scalars as plain JSON types, non-finite floats as None, paths as text."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, (np.integer, np.bool_)):
        return obj.item()
    return str(obj) if isinstance(obj, Path) else obj


class reserve:
    """Claim ``path`` and take ``size`` bytes of disk for it now (``placeholder`` padded), so the report at
    the end of a long run cannot fail for a full disk: :meth:`commit` writes ``data`` there, :meth:`abort`."""

    def __init__(self, path, placeholder: bytes, size: int, keep: bool = False):
        self.path, self._open = Path(path), contextlib.ExitStack()
        self.tmp = self._open.enter_context(writing(path, keep))
        try:
            with open(self.tmp, "wb") as f:
                f.write(placeholder.ljust(size))
                os.fsync(f.fileno())
        except OSError as e:
            self.abort()
            raise _error(OutputError, self.path, f"{self.path}: cannot reserve {size >> 10} kB for it "
                         f"({e.strerror or e}); free some disk space or write elsewhere") from None

    def commit(self, data: bytes) -> Path:
        """``data`` over the placeholder, put in place (an OSError as one line, as :func:`writing` says it)."""
        with self._open, open(self.tmp, "r+b") as f:
            f.write(data)
            f.truncate()
        return self.path

    def abort(self) -> None:
        self._open.__exit__(RuntimeError, RuntimeError("aborted"), None)


@contextlib.contextmanager
def scratch_image(img, suffix: str = ".png"):
    """A PIL image in a temporary file (no output, no claim) for PyBullet's textures, removed after the block."""
    with tempfile.NamedTemporaryFile(suffix=suffix, prefix="labkit-scratch-") as f:
        img.save(f.name, format=suffix.lstrip(".").upper())
        yield Path(f.name)


def write_crash_report(text: str) -> Optional[Path]:
    """A bug's trace in a new file (labkit's state folder, or the temporary one); None when none takes it."""
    state = os.environ.get("XDG_STATE_HOME") or (os.path.join(os.path.expanduser("~"), ".local", "state")
                                                 if os.environ.get("HOME") else None)
    for base in ([Path(state) / "labkit"] if state else []) + [Path(tempfile.gettempdir())]:
        try:
            base.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile("w", encoding="utf-8", errors="backslashreplace", dir=base,
                                             prefix=f"labkit-crash-{time.strftime('%Y%m%d-%H%M%S')}-", suffix=".txt",
                                             delete=False) as f:
                f.write(text)
            return Path(f.name)
        except OSError:
            continue
    return None
