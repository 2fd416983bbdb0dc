"""Where labkit writes files: the one module that writes them (a test checks that no other
module under ``labkit/`` calls ``savefig``, ``write_text``, ``open(..., "w")`` and the like).

What it promises, for every figure, result file, animation and page a command writes:

- **Names are checked and claimed before the work** (:func:`claim`): an existing file is refused
  unless the run says ``--force`` (:func:`allow_overwrite`); a folder, a device or a FIFO where
  a file would go, and a symbolic link that points outside the output folder, are refused
  whatever the flag; the folder is made and proved writable (the claim creates a lock file in
  it), so a read-only folder or a full disk fails at once, not after minutes of computing. A
  claim is exclusive: a second labkit run that claims the same name while the first holds it is
  refused with the name (an ``flock`` on ``.NAME.labkit-lock``, released by the kernel even when
  the holder is killed).
- **Writes are atomic**: the content goes to a temporary file in the same folder, is flushed to
  disk, and is renamed over the name (a new name is linked, so a file that appeared meanwhile is
  never clobbered). A file replaced under ``--force`` is the old one or the complete new one
  whatever happens during the write: a full disk, a file-size limit, SIGKILL.
- **A failed or interrupted run leaves nothing behind** (:func:`session`): the files it wrote are
  removed, the files it replaced are put back (a hard link keeps the old content until the run
  ends), the folders it made are removed when empty. Files written with ``keep=True`` (the
  grader's results.json, which must exist even when grading breaks) are left.
- **Every OS error becomes one line naming the path** (:class:`OutputError`).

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

import contextlib
import errno
import json
import os
import shutil
import stat
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

from labkit.errors import InputError

try:  # the claims' locks; without fcntl (not POSIX) names are still checked, not locked
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

__all__ = ["OutputError", "OverwriteError", "ClaimedError", "allow_overwrite", "claim", "claim_folder",
           "staging_folder", "commit_folder", "folder", "session", "reserve", "Reserved",
           "write_text", "write_bytes", "write_json", "save_figure", "save_image", "writing", "appending",
           "write_crash_report", "last_cleanup", "reset_cleanup"]

#: a claim is refused when the folder's file system has less free space than this [bytes]
MIN_FREE_BYTES = 1 << 20
_LOCK = ".labkit-lock"
_PART = ".labkit-part-"
_OLD = ".labkit-old-"
#: the file a folder labkit wrote whole carries (the student handout): ``--force`` replaces only
#: such a folder, never one of the user's
FOLDER_MARK = ".labkit-folder"
#: folders claimed with :func:`claim_folder` (what messages call "folder")
_FOLDERS: set = set()

_allow = False
_sessions: list = []
#: what failed sessions undid since :func:`reset_cleanup` (the runner reports it)
_undone: dict = {"removed": [], "restored": [], "lost": []}
_shield = 0


def _umask() -> int:
    m = os.umask(0o022)
    os.umask(m)
    return m


_UMASK = _umask()


# -- errors ------------------------------------------------------------------------------------------
class OutputError(InputError):
    """An output cannot be written: the path, the reason, what to do, in one line."""

    FIELDS = InputError.FIELDS + ("path", "reason")


class OverwriteError(OutputError):
    """An output file exists and the user did not ask to overwrite it."""


class ClaimedError(OutputError):
    """Another labkit run is writing the same file."""


_HINTS = {
    errno.EACCES: "give a folder you can write to",
    errno.EPERM: "give a folder you can write to",
    errno.EROFS: "the file system is read-only: give a folder on another one",
    errno.ENOSPC: "the disk is full: free some space or write elsewhere",
    errno.EDQUOT: "your disk quota is used up: free some space or write elsewhere",
    errno.EFBIG: "the file is larger than the file-size limit (ulimit -f) allows",
    errno.ENAMETOOLONG: "give a shorter name",
    errno.ELOOP: "the path is a loop of symbolic links",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EISDIR: "it is a folder",
    errno.ENOENT: "a folder on the way does not exist or cannot be made",
    errno.EIO: "the device reported an I/O error",
}


def os_error(path, e: OSError, doing: str = "write") -> OutputError:
    """``e`` as one line naming ``path``: ``cannot write figs/a.png: No space left on device; …``."""
    reason = e.strerror or str(e)
    hint = _HINTS.get(e.errno) if e.errno is not None else None
    return OutputError(f"cannot {doing} {path}: {reason}" + (f"; {hint}" if hint else ""),
                       name=str(path), value=None, expected=None, path=str(path), reason=reason)


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _kinds(paths) -> str:
    """'2 figures', '1 result file and 1 animation'."""
    names = {".png": ("figure", "figures"), ".json": ("result file", "result files"),
             ".gif": ("animation", "animations"), ".mp4": ("animation", "animations"),
             ".html": ("page", "pages"), ".csv": ("table", "tables")}
    counts: dict = {}
    for p in paths:
        one, many = ("folder", "folders") if Path(p) in _FOLDERS else names.get(Path(p).suffix.lower(),
                                                                                  ("file", "files"))
        c = counts.setdefault(one, [0, many])
        c[0] += 1
    parts = [f"{n} {one if n == 1 else many}" for one, (n, many) in counts.items()]
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


# -- the overwrite policy ------------------------------------------------------------------------------
@contextlib.contextmanager
def allow_overwrite(flag: bool = True):
    """Within this block, existing output files may be replaced (``--force``)."""
    global _allow
    old, _allow = _allow, bool(flag)
    try:
        yield
    finally:
        _allow = old


# -- a run's outputs -------------------------------------------------------------------------------------
@dataclass
class _Claim:
    path: Path  #: as the user gave it (messages)
    key: Path  #: absolute, the last component not resolved
    lock: Optional[Path]
    fd: Optional[int]
    keep: bool = False
    force: bool = False  #: claimed under allow_overwrite: the run may replace it later


@dataclass
class Session:
    """What one command run claimed and wrote; :func:`session` closes it."""

    claims: dict = field(default_factory=dict)  #: key -> _Claim
    new: list = field(default_factory=list)  #: keys of files that did not exist before the run
    replaced: dict = field(default_factory=dict)  #: key -> backup of the old content (or None)
    temps: set = field(default_factory=set)
    made: list = field(default_factory=list)  #: folders this run created
    kept: set = field(default_factory=set)

    def written(self) -> list:
        return list(self.new) + [k for k in self.replaced if k not in self.new]

    def merge_into(self, parent: "Session") -> None:
        parent.claims.update(self.claims)
        parent.new += [k for k in self.new if k not in parent.new]
        for k, b in self.replaced.items():
            if k in parent.replaced or k in parent.new:
                _unlink(b)
            else:
                parent.replaced[k] = b
        parent.temps |= self.temps
        parent.made += self.made
        parent.kept |= self.kept

    def commit(self) -> None:
        with shielded():
            for b in self.replaced.values():
                _unlink(b)
            self.release()

    def rollback(self) -> str:
        """Undo the run's writes; returns what was done, for the user ('removed the 2 figures
        this run wrote')."""
        with shielded():
            removed, restored, lost = [], [], []
            for k in reversed(self.new):
                if k in self.kept:
                    continue
                if _unlink(k):
                    removed.append(k)
            for k, b in self.replaced.items():
                if k in self.kept or k in self.new:
                    _unlink(b)
                    continue
                if b is not None:
                    try:
                        if os.path.isdir(b) and not os.path.islink(b):
                            _unlink(k)  # a folder is put back whole: the new one goes first
                        os.replace(b, k)
                        restored.append(k)
                        continue
                    except OSError:
                        pass
                lost.append(k)
            for t in list(self.temps):
                _unlink(t)
            self.release()  # the lock files go before the folders they are in
            for d in reversed(self.made):
                with contextlib.suppress(OSError):
                    os.rmdir(d)
        _undone["removed"] += removed
        _undone["restored"] += restored
        _undone["lost"] += lost
        return _describe(removed, restored, lost)

    def release(self) -> None:
        for c in self.claims.values():
            _release(c)
        self.claims.clear()


@contextlib.contextmanager
def shielded():
    """No interrupt while undoing or committing (the runner's signal handler looks here)."""
    global _shield
    _shield += 1
    try:
        yield
    finally:
        _shield -= 1


def is_shielded() -> bool:
    return _shield > 0


def current() -> Optional[Session]:
    return _sessions[-1] if _sessions else None


def _describe(removed, restored, lost) -> str:
    parts = []
    if removed:
        parts.append(f"removed the {_kinds(removed)} this run wrote")
    if restored:
        parts.append(f"put back the {_kinds(restored)} it had replaced")
    if lost:
        parts.append(f"could not put back {', '.join(str(k) for k in lost)}")
    return "; ".join(parts)


def reset_cleanup() -> None:
    for v in _undone.values():
        v.clear()


def last_cleanup() -> Optional[str]:
    """What failed sessions undid since :func:`reset_cleanup` ('removed the 2 figures this run
    wrote'), or None."""
    return _describe(_undone["removed"], _undone["restored"], _undone["lost"]) or None


@contextlib.contextmanager
def session(completed: tuple = (SystemExit,)):
    """One command run: what is written inside is kept when the block ends normally (or by one
    of the ``completed`` exceptions: a command that exits with a code on purpose), and undone
    when it ends by any other exception or an interrupt (:meth:`Session.rollback`; what was undone
    is :func:`last_cleanup`). Nested sessions hand their files to the outer one on success."""
    s = Session()
    _sessions.append(s)
    ok = False
    try:
        yield s
        ok = True
    except BaseException as e:
        ok = isinstance(e, completed)
        raise
    finally:
        _sessions.pop()
        parent = current()
        if ok and parent is not None:
            s.merge_into(parent)
        elif ok:
            s.commit()
        else:
            s.rollback()


# -- folders and claims ------------------------------------------------------------------------------------
def _unlink(p) -> bool:
    """``p`` removed (a folder with what is in it: a staged or replaced folder output); False when
    it was not there or could not be removed."""
    if p is None:
        return False
    try:
        os.unlink(p)
        return True
    except IsADirectoryError:
        pass
    except PermissionError:
        if not (os.path.isdir(p) and not os.path.islink(p)):  # unlink of a folder is EPERM on some systems
            return False
    except OSError:
        return False
    try:
        shutil.rmtree(p)
        return True
    except OSError:
        return False


def _make_folder(path: Path, shown) -> None:
    """``path`` (absolute) made with its parents; each level this run created is recorded."""
    s = current()
    missing = []
    p = path
    while True:
        try:
            st = os.stat(p)
        except FileNotFoundError:
            missing.append(p)
            if p.parent == p:
                break
            p = p.parent
            continue
        except OSError as e:
            raise os_error(shown, e, "use the folder") from None
        if not stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{shown}: {p} is {_kind(st.st_mode) if _kind(st.st_mode) != 'not a regular file' else 'a file'}"
                              f", not a folder; give a folder name", name=str(shown), path=str(p))
        break
    for d in reversed(missing):
        try:
            os.mkdir(d)
        except FileExistsError:
            continue
        except OSError as e:
            raise os_error(d, e, "create the folder") from None
        if s is not None:
            s.made.append(d)


def folder(path, what: str = "--out") -> Optional[Path]:
    """The output folder ``path`` made (with its parents) and proved writable, before any work;
    None when ``path`` is None. Nothing in it is touched."""
    if path is None:
        return None
    p = Path(path)
    if str(path).strip() == "":
        raise OutputError(f"{what} '': give a folder name", name=what, path="")
    key = Path(os.path.abspath(p))
    _make_folder(key, p)
    try:
        fd, probe = tempfile.mkstemp(dir=key, prefix=".labkit-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise os_error(p, e, "write in the folder") from None
    _check_space(key, p)
    return p


def _check_space(key: Path, shown) -> None:
    try:
        st = os.statvfs(key)
    except OSError:
        return
    if st.f_blocks and st.f_bavail * st.f_frsize < MIN_FREE_BYTES:
        raise OutputError(f"cannot write in {shown}: its disk is full ({st.f_bavail * st.f_frsize} bytes free); "
                          f"free some space or write elsewhere", name=str(shown), path=str(shown))


def _marked(key: Path) -> bool:
    """Whether the folder ``key`` is one labkit wrote whole (it holds :data:`FOLDER_MARK`)."""
    return os.path.isfile(key / FOLDER_MARK) and not os.path.islink(key / FOLDER_MARK)


def _inside(target: str, base: str) -> bool:
    try:
        return os.path.commonpath([target, base]) == base
    except ValueError:
        return False


def _check_name(p: Path, key: Path) -> Optional[os.stat_result]:
    """Why ``p`` cannot be written (raises), or its lstat (None when it does not exist)."""
    try:
        st = os.lstat(key)
    except FileNotFoundError:
        return None
    except OSError as e:
        raise os_error(p, e) from None
    if stat.S_ISDIR(st.st_mode) and _allow and _marked(key):
        return st  # a folder labkit wrote whole, where --force lets a file go: replaced at the commit
    if stat.S_ISLNK(st.st_mode):
        target = os.path.realpath(key)
        base = os.path.realpath(key.parent)
        if not _inside(target, base):
            raise OutputError(f"{p} is a symbolic link to {os.readlink(key)}, outside {key.parent}: labkit does not "
                              f"write through links; remove the link or give another name", name=str(p), path=str(p))
    elif not stat.S_ISREG(st.st_mode):
        what = _kind(st.st_mode)
        if stat.S_ISDIR(st.st_mode):
            what = ("a folder labkit wrote (it has " + FOLDER_MARK + "; --force replaces it)" if _marked(key) else
                    f"a folder labkit did not write (no {FOLDER_MARK}: never replaced, even with --force)")
        todo = "remove or rename it" if stat.S_ISDIR(st.st_mode) else "labkit writes regular files only"
        raise OutputError(f"{p} is {what}, where labkit would write a file; {todo}, or give another "
                          f"{'--out folder' if p.suffix != '.json' else 'name'}", name=str(p), path=str(p))
    return st


def _lock(lock: Path, shown) -> Optional[int]:
    """An exclusive flock on ``lock`` (created), proved to be the file now at that name."""
    if fcntl is None:
        return None
    for _ in range(20):
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        except OSError as e:
            raise os_error(lock.parent if e.errno != errno.ELOOP else lock, e, "write in") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            who = ""
            with contextlib.suppress(OSError):
                who = os.pread(fd, 300, 0).decode("utf-8", "replace").strip()
            os.close(fd)
            if e.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise ClaimedError(f"{shown} is being written by another labkit run ({who or 'unknown'}); wait for "
                                   f"it to finish, or give another name or folder", name=str(shown),
                                   path=str(shown)) from None
            raise os_error(shown, e, "lock") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock, follow_symlinks=False).st_ino
        except OSError:
            same = False
        if same:
            try:
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"pid {os.getpid()}: labkit {' '.join(sys.argv[1:])}"[:300].encode("utf-8",
                                                                                                  "replace"), 0)
            except OSError as e:
                os.close(fd)
                _unlink(lock)
                raise os_error(shown, e) from None
            return fd
        os.close(fd)  # the holder removed it between our open and our lock: try the new one
    raise ClaimedError(f"{shown} is being claimed by other labkit runs again and again; try later",
                       name=str(shown), path=str(shown))


def _release(c: _Claim) -> None:
    if c.fd is None or c.lock is None:
        return
    try:
        if os.fstat(c.fd).st_ino == os.stat(c.lock, follow_symlinks=False).st_ino:
            os.unlink(c.lock)
    except OSError:
        pass
    with contextlib.suppress(OSError):
        os.close(c.fd)
    c.fd = None


def _clean_stale(key: Path) -> None:
    """Temporary and backup files of ``key`` left by a run that was killed (we hold its claim,
    so no live run owns them)."""
    prefix = f".{key.name}."
    try:
        names = os.listdir(key.parent)
    except OSError:
        return
    for n in names:
        if n.startswith(prefix) and (n[len(prefix) - 1:].startswith((_PART, _OLD))):
            _unlink(key.parent / n)


def _take(p: Path, key: Path, keep: bool = False) -> _Claim:
    """The lock on ``key``'s name, once the folder has room and a stale temporary of a killed run
    is gone; the lock is let go again if either check fails."""
    lock = key.parent / f".{key.name}{_LOCK}"
    c = _Claim(path=p, key=key, lock=lock, fd=_lock(lock, p), keep=keep, force=_allow)
    try:
        _check_space(key.parent, p.parent)
        _clean_stale(key)
    except BaseException:
        _release(c)
        raise
    return c


def claim(path, keep: bool = False) -> Path:
    """Check and reserve ``path`` before the work that will write it; returns it.

    Refused (an :class:`OutputError` naming the path): an existing file without
    :func:`allow_overwrite`, a folder, device or FIFO at that name, a symbolic link out of the
    folder, a folder that cannot be made or written, a full disk, and a name another labkit run
    holds. Inside a :func:`session` the claim lasts until the run ends; ``keep`` keeps the file
    even when the run fails (results.json). Claiming a name twice in one run is harmless."""
    p = Path(path)
    if str(path).strip() == "" or p.name in ("", ".", ".."):
        raise OutputError(f"{str(path)!r} is not a file name; give one", name=str(path), path=str(path))
    key = Path(os.path.abspath(p))
    s = current()
    if s is not None and key in s.claims:
        s.claims[key].force |= _allow
        if keep:
            s.claims[key].keep = True
            s.kept.add(key)
        return p
    _make_folder(key.parent, p.parent)
    st = _check_name(p, key)
    mine = s is not None and (key in s.new or key in s.replaced)
    if st is not None and not _allow and not mine:
        raise OverwriteError(f"{p} exists: rerun with --force to overwrite it, or give another "
                             f"{'name' if p.suffix == '.json' else '--out folder'}", name=str(p), path=str(p))
    if st is not None and stat.S_ISREG(st.st_mode) and os.geteuid() != 0 and not os.access(key, os.W_OK):
        raise OutputError(f"{p} is read-only: make it writable (chmod u+w) or give another name",
                          name=str(p), path=str(p))
    c = _take(p, key, keep)
    if s is None:
        _release(c)  # no run to hold it for: the name was checked
    else:
        s.claims[key] = c
        if keep:
            s.kept.add(key)
    return p


def _precious(key: Path) -> Optional[str]:
    """Why the folder ``key`` may never be replaced whole ("the current folder"), or None."""
    try:
        real = os.path.realpath(key)
        if real == os.path.realpath(os.sep):
            return "the root folder"
        if _inside(os.path.realpath(os.getcwd()), real):
            return "the current folder or one that holds it"
        home = os.path.expanduser("~")
        if home not in ("~", "") and _inside(os.path.realpath(home), real):
            return "your home folder or one that holds it"
    except OSError:
        return None
    return None


def claim_folder(path) -> Path:
    """Check and reserve ``path``, a folder a command writes whole (the student handout), before
    the work; returns it. Like :func:`claim`: a new name, or under :func:`allow_overwrite` a
    folder labkit wrote before (it holds :data:`FOLDER_MARK`); a folder of the user's, a file, a
    device or a symbolic link at the name is refused whatever the flag, and so are the root, the
    home and the current folder or any folder holding them."""
    p = Path(path)
    if str(path).strip() == "" or p.name in ("", ".", ".."):
        raise OutputError(f"{str(path)!r} is not a folder name; give one", name=str(path), path=str(path))
    key = Path(os.path.abspath(p))
    why = _precious(key)
    if why is not None:
        raise OutputError(f"{p} is {why}: labkit writes a new folder there, it never replaces that one; give a "
                          f"new folder name", name=str(p), path=str(p))
    s = current()
    if s is not None and key in s.claims:
        s.claims[key].force |= _allow
        return p
    _make_folder(key.parent, p.parent)
    try:
        st = os.lstat(key)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise os_error(p, e, "use") from None
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            raise OutputError(f"{p} is a symbolic link to {os.readlink(key)}: labkit does not write through links; "
                              f"remove the link or give another name", name=str(p), path=str(p))
        if not stat.S_ISDIR(st.st_mode):
            what = "a file" if stat.S_ISREG(st.st_mode) else _kind(st.st_mode)
            raise OutputError(f"{p} is {what}, where labkit would write a folder; give another name",
                              name=str(p), path=str(p))
        if not _marked(key):
            raise OutputError(f"{p} is a folder labkit did not write (it has no {FOLDER_MARK}): it is not replaced, "
                              f"even with --force; give a new folder name", name=str(p), path=str(p))
        mine = s is not None and (key in s.new or key in s.replaced)
        if not _allow and not mine:
            raise OverwriteError(f"{p} exists: rerun with --force to replace it, or give another folder",
                                 name=str(p), path=str(p))
    c = _take(p, key)
    _FOLDERS.add(key)
    if s is None:
        _release(c)
    else:
        s.claims[key] = c
    return p


def staging_folder(path) -> Path:
    """A new temporary folder beside ``path`` (claimed with :func:`claim_folder` here if it was
    not), holding :data:`FOLDER_MARK`, for the caller to fill; :func:`commit_folder` puts it in
    place. A failed or interrupted run removes it."""
    p = claim_folder(path)
    key = Path(os.path.abspath(p))
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{key.name}{_PART}", dir=key.parent))
    except OSError as e:
        raise os_error(p, e, "create a folder beside") from None
    s = current()
    if s is not None:
        s.temps.add(tmp)
    try:
        os.chmod(tmp, 0o777 & ~_UMASK)  # mkdtemp makes it private; an output folder is as any other
        with open(tmp / FOLDER_MARK, "w", encoding="utf-8", errors="backslashreplace") as f:
            f.write(f"written by labkit {' '.join(sys.argv[1:])}\n"[:300])
    except OSError as e:
        _unlink(tmp)
        raise os_error(p, e) from None
    return tmp


def commit_folder(tmp, path) -> Path:
    """The filled ``tmp`` (from :func:`staging_folder`) renamed to ``path``; a folder labkit wrote
    before at that name is moved aside until the run ends (put back if it fails)."""
    p = Path(path)
    key = Path(os.path.abspath(p))
    s = current()
    claim_folder(p)  # checked again: the name may have changed during the work
    try:
        exists = os.path.lexists(key)
        backup = None
        if exists:
            backup = key.parent / f".{key.name}{_OLD}{os.getpid()}"
            _unlink(backup)
            os.rename(key, backup)
        with shielded():
            try:
                os.rename(tmp, key)
            except OSError:
                if backup is not None:
                    os.rename(backup, key)  # the old folder back at its name
                raise
            if s is not None:
                s.temps.discard(Path(tmp))
                if exists and key not in s.new and key not in s.replaced:
                    s.replaced[key] = backup
                elif not exists and key not in s.new:
                    s.new.append(key)
                elif backup is not None:
                    _unlink(backup)
            elif backup is not None:
                _unlink(backup)
    except OSError as e:
        raise os_error(p, e) from None
    _fsync_dir(key.parent)
    return p


# -- writing -------------------------------------------------------------------------------------------------
def _fsync(path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(d: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(d, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _commit(p: Path, key: Path, tmp: Path, s: Optional[Session], keep: bool) -> None:
    try:
        st = os.lstat(key)
    except FileNotFoundError:
        st = None
    if st is None:
        try:
            os.link(tmp, key)  # fails if the name appeared meanwhile: never clobbered
            _unlink(tmp)
        except FileExistsError:
            raise OverwriteError(f"{p} appeared while this run was writing it (another program made it); not "
                                 f"overwritten: rerun with --force to replace it", name=str(p), path=str(p)) from None
        except OSError as e:
            if e.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EMLINK, errno.EXDEV):
                raise
            os.rename(tmp, key)  # a file system without hard links
        if s is not None and key not in s.new:
            s.new.append(key)
        return
    mine = s is not None and (key in s.new or key in s.replaced)
    forced = s is not None and key in s.claims and s.claims[key].force
    if not (_allow or mine or forced):
        raise OverwriteError(f"{p} appeared while this run was writing it; not overwritten: rerun with --force "
                             f"to replace it", name=str(p), path=str(p))
    folder = stat.S_ISDIR(st.st_mode)
    if folder and not _marked(key):  # made while the run worked (the claim refused one): never removed
        raise OutputError(f"{p} is a folder labkit did not write (no {FOLDER_MARK}), made while this run was "
                          f"working; it is not replaced: remove or rename it, or give another name",
                          name=str(p), path=str(p))
    backup = None
    if s is not None and not mine and not keep:  # kept until the run ends, so a failure can put it back
        backup = key.parent / f".{key.name}{_OLD}{os.getpid()}"
        _unlink(backup)
        try:
            os.rename(key, backup) if folder else os.link(key, backup, follow_symlinks=False)
        except OSError:
            backup = None
    if folder and os.path.isdir(key):
        _unlink(key)  # a folder labkit wrote (or its backup holds it): a file cannot be renamed over it
    os.replace(tmp, key)
    if s is not None and not mine:
        s.replaced[key] = backup


@contextlib.contextmanager
def _staged(path, keep: bool = False):
    """Claim ``path`` and yield ``(path, tmp)``: a temporary file in the same folder (same suffix,
    so writers that read the format from the name work) for the caller to fill; when the block
    ends normally it is flushed to disk and renamed over ``path``, otherwise removed."""
    p = claim(path, keep=keep)
    key = Path(os.path.abspath(p))
    s = current()
    c = None
    if s is None and fcntl is not None:  # no run holds the claim: take it for the write
        lock = key.parent / f".{key.name}{_LOCK}"
        c = _Claim(path=p, key=key, lock=lock, fd=None)
        c.fd = _lock(lock, p)
    tmp = None
    try:
        try:
            fd, name = tempfile.mkstemp(dir=key.parent, prefix=f".{key.name}{_PART}", suffix=key.suffix)
        except OSError as e:
            raise os_error(p, e) from None
        tmp = Path(name)
        if s is not None:
            s.temps.add(tmp)
        try:
            os.fchmod(fd, 0o666 & ~_UMASK)
        finally:
            os.close(fd)
        try:
            yield p, tmp
            _fsync(tmp)
            _commit(p, key, tmp, s, keep)
        except OSError as e:
            raise os_error(p, e) from None
        _fsync_dir(key.parent)
    finally:
        if tmp is not None:
            with shielded():
                if os.path.lexists(tmp):
                    _unlink(tmp)
                if s is not None:
                    s.temps.discard(tmp)
        if c is not None:
            _release(c)


def _write(path, writer: Callable[[Path], None], keep: bool = False) -> Path:
    """``writer(tmp)`` fills the temporary file of :func:`_staged`; returns ``path``."""
    with _staged(path, keep) as (p, tmp):
        writer(tmp)
    return p


def write_bytes(path, data: bytes, keep: bool = False) -> Path:
    """``data`` into ``path``, atomically (see the module docstring)."""
    def w(tmp):
        with open(tmp, "wb") as f:
            f.write(data)
    return _write(path, w, keep=keep)


def write_text(path, text: str, keep: bool = False) -> Path:
    """``text`` as UTF-8 into ``path``, atomically; a byte of a non-UTF-8 file name in it (a
    surrogate, as Python reads such names) is written as its escape ``\\udcff``, which is also
    how a JSON string spells it."""
    return write_bytes(path, text.encode("utf-8", "backslashreplace"), keep=keep)


def write_json(path, obj, keep: bool = False) -> Path:
    """``obj`` as indented JSON (no NaN: it is not JSON) into ``path``, atomically."""
    return write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n", keep=keep)


def save_figure(fig, path, **savefig_kw) -> Path:
    """A matplotlib figure written to ``path`` (format from its suffix), atomically."""
    fmt = savefig_kw.pop("format", None) or Path(path).suffix.lstrip(".") or "png"
    return _write(path, lambda tmp: fig.savefig(tmp, format=fmt, **savefig_kw))


def save_image(img, path, **pil_kw) -> Path:
    """A PIL image written to ``path`` (``format=`` or the suffix; ``save_all``/``append_images``
    for an animated GIF), atomically."""
    fmt = pil_kw.pop("format", None) or Path(path).suffix.lstrip(".").upper() or "PNG"
    return _write(path, lambda tmp: img.save(tmp, format=fmt, **pil_kw))


class Reserved:
    """A file claimed before long work, its disk space taken then (see :func:`reserve`):
    :meth:`commit` writes the content and renames it over the name, :meth:`abort` gives it up."""

    def __init__(self, p: Path, key: Path, tmp: Path, fd: int, keep: bool):
        self.path, self._key, self.tmp, self._keep = p, key, tmp, keep
        self._fd: Optional[int] = fd

    def commit(self, data: bytes) -> Path:
        """``data`` (at most the reserved size, which cannot then fail for want of space) over
        the placeholder, flushed, renamed over the name as :func:`write_bytes` does."""
        if self._fd is None:
            raise RuntimeError(f"{self.path}: committed or aborted already")
        s = current()
        try:
            os.pwrite(self._fd, data, 0)
            os.ftruncate(self._fd, len(data))
            os.fsync(self._fd)
        except OSError as e:
            raise os_error(self.path, e) from None
        finally:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = None
        try:
            _commit(self.path, self._key, self.tmp, s, self._keep)
        except OSError as e:
            raise os_error(self.path, e) from None
        finally:
            with shielded():
                if os.path.lexists(self.tmp):
                    _unlink(self.tmp)
                if s is not None:
                    s.temps.discard(self.tmp)
        _fsync_dir(self._key.parent)
        return self.path

    def abort(self) -> None:
        """The reservation given up: the temporary file removed, the name untouched."""
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = None
        _unlink(self.tmp)
        s = current()
        if s is not None:
            s.temps.discard(self.tmp)


def reserve(path, placeholder: bytes, size: int, keep: bool = False) -> Reserved:
    """Claim ``path`` (as :func:`claim`) and take ``size`` bytes of disk for it now: a temporary
    file in the same folder holding ``placeholder`` padded to ``size``, so the write at the end of
    a long run (the grader's report) cannot fail for a disk that filled up meanwhile. A failed or
    interrupted run removes the temporary file (and, unless ``keep``, what was committed)."""
    p = claim(path, keep=keep)
    key = Path(os.path.abspath(p))
    try:
        fd, name = tempfile.mkstemp(dir=key.parent, prefix=f".{key.name}{_PART}", suffix=key.suffix)
    except OSError as e:
        raise os_error(p, e, "write in the folder of") from None
    tmp = Path(name)
    s = current()
    if s is not None:
        s.temps.add(tmp)
    r = Reserved(p, key, tmp, fd, keep)
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)
        os.write(fd, placeholder + b" " * max(0, size - len(placeholder)))
        os.fsync(fd)
    except OSError as e:
        r.abort()
        raise OutputError(f"{p}: cannot reserve {size >> 10} kB for it ({e.strerror or e}); free some disk space "
                          f"or write elsewhere", name=str(p), path=str(p)) from None
    return r


@contextlib.contextmanager
def writing(path, keep: bool = False):
    """For a writer that needs a file name (an encoder in another process): yields a temporary
    path in the same folder with the same suffix; when the block ends normally it is renamed
    over ``path`` (atomically), otherwise removed.

    Example:
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> with writing(d / "v.bin") as tmp:
        ...     _ = tmp.write_bytes(b"frames")  # in labkit: ffmpeg given str(tmp)
        >>> (d / "v.bin").read_bytes()
        b'frames'
    """
    with _staged(path, keep) as (_, tmp):
        yield tmp


class _Appender:
    def __init__(self, f, p):
        self._f, self._p = f, p

    def write(self, text: str) -> None:
        try:
            self._f.write(text)
            self._f.flush()
        except OSError as e:
            raise os_error(self._p, e) from None


@contextlib.contextmanager
def appending(path, resume: bool = False):
    """A file that grows as a long run goes (rows of a sweep), kept when the run fails or is
    interrupted: what was computed is not lost. Each ``write`` is flushed. Without ``resume``
    the name is claimed as any output (an existing file needs ``--force`` and is started anew);
    with it an existing file is appended to."""
    p = Path(path)
    if resume:
        with allow_overwrite(True):
            claim(p, keep=True)
    else:
        claim(p, keep=True)
    key = Path(os.path.abspath(p))
    try:
        f = open(key, "a" if resume else "w", encoding="utf-8", newline="")
    except OSError as e:
        raise os_error(p, e) from None
    s = current()
    if s is not None and key not in s.new:
        s.new.append(key)
    try:
        yield _Appender(f, p)
    finally:
        with contextlib.suppress(OSError):
            f.close()


@contextlib.contextmanager
def scratch_image(img, suffix: str = ".png"):
    """A PIL image in a temporary file of labkit's own (not an output: no claim), removed when
    the block ends; for a library that reads images from files only (PyBullet's textures)."""
    fd, name = tempfile.mkstemp(suffix=suffix, prefix="labkit-scratch-")
    os.close(fd)
    try:
        img.save(name, format=suffix.lstrip(".").upper())
        yield Path(name)
    finally:
        _unlink(name)


def write_crash_report(text: str) -> Optional[Path]:
    """The full trace of an unexpected error, in a new file (labkit's state folder, or the
    temporary folder); None when no folder takes it."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    bases = []
    state = os.environ.get("XDG_STATE_HOME") or (os.path.join(os.path.expanduser("~"), ".local", "state")
                                                 if os.environ.get("HOME") else None)
    if state:
        bases.append(Path(state) / "labkit")
    bases.append(Path(tempfile.gettempdir()))
    for base in bases:
        try:
            base.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(dir=base, prefix=f"labkit-crash-{stamp}-", suffix=".txt")
            with os.fdopen(fd, "w", encoding="utf-8", errors="backslashreplace") as f:
                f.write(text)
            return Path(name)
        except OSError:
            continue
    return None
