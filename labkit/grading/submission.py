"""Where a submission's step files are: a folder, or a zip as students upload it (the files one
or two folders down, a ``__MACOSX`` folder beside them), read into memory so that the child gets
a copy in its own working folder and never the original.

Example:
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> (d / "my_exercises").mkdir()
    >>> _ = (d / "my_exercises" / "ex01_pinv.py").write_text("x = 1")
    >>> s = locate(d)
    >>> s.folder.name, sorted(s.files), s.steps
    ('my_exercises', ['ex01_pinv.py'], ['ex01_pinv'])
"""
from __future__ import annotations

import os
import shutil
import stat
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from labkit.errors import InputError
from labkit.impl import STEPS

#: how far down a zip may put the step files
MAX_DEPTH = 2
#: what the child gets of a submission: its top-level files (step files, data they read), bounded
MAX_FILE = 2 * 2**20
MAX_TOTAL = 8 * 2**20
MAX_FILES = 200
#: what a zip may unpack to
MAX_ZIP_TOTAL = 64 * 2**20
MAX_ZIP_ENTRIES = 5000
_SKIP = ("__MACOSX", "__pycache__")


class NoSubmission(InputError):
    """No step files where a submission should have them (an empty upload, a wrong zip)."""


@dataclass
class Submission:
    folder: Path  # the folder holding the step files
    files: dict = field(default_factory=dict)  # name -> bytes: what the child gets
    steps: list = field(default_factory=list)  # the step files present
    notes: list = field(default_factory=list)  # files left out, with why


def _skipped(name: str) -> bool:
    return name.startswith(".") or name in _SKIP


def _candidates(root: Path, depth: int = 0):
    yield root, depth
    if depth >= MAX_DEPTH:
        return
    try:
        entries = sorted(os.scandir(root), key=lambda e: e.name)
    except OSError:
        return
    for e in entries:
        if e.is_dir(follow_symlinks=False) and not _skipped(e.name):
            yield from _candidates(Path(e.path), depth + 1)


def _steps_in(folder: Path) -> list:
    return [s for s in STEPS if (folder / f"{s}.py").is_file() and not (folder / f"{s}.py").is_symlink()]


def locate(path) -> Submission:
    """The submission under ``path`` (a folder): the folder with the most step files, at most two
    levels down, ignoring ``__MACOSX`` and hidden folders. NoSubmission when there is none."""
    root = Path(path)
    if not root.is_dir():
        raise NoSubmission(f"{root}: no such folder")
    best, best_key = None, None
    for folder, depth in _candidates(root):
        n = len(_steps_in(folder))
        if n and (best_key is None or (n, -depth) > best_key):
            best, best_key = folder, (n, -depth)
    if best is None:
        pys = sorted(p.name for f, _ in _candidates(root) for p in f.glob("*.py"))[:5]
        seen = f" (found {', '.join(pys)})" if pys else " (it is empty)" if not any(root.iterdir()) else ""
        raise NoSubmission(f"no step files in the submission{seen}: upload your {', '.join(s + '.py' for s in STEPS[:2])}"
                           f", ... {STEPS[-1]}.py (the files of exercises/, at most {MAX_DEPTH} folders down)")
    sub = Submission(folder=best, steps=_steps_in(best))
    total = 0
    for e in sorted(os.scandir(best), key=lambda e: (not e.name.startswith("ex0"), e.name)):
        if not e.is_file(follow_symlinks=False) or _skipped(e.name):
            continue
        size = e.stat(follow_symlinks=False).st_size
        if len(sub.files) >= MAX_FILES or size > MAX_FILE or total + size > MAX_TOTAL:
            sub.notes.append(f"{e.name} left out ({size} bytes; a submission may hold {MAX_FILES} files of at most "
                             f"{MAX_FILE >> 20} MB, {MAX_TOTAL >> 20} MB in all)")
            if Path(e.name).stem in sub.steps:
                sub.steps.remove(Path(e.name).stem)
            continue
        with open(e.path, "rb") as f:
            sub.files[e.name] = f.read(MAX_FILE + 1)[:MAX_FILE]
        total += size
    return sub


def unpack(zip_path, into) -> Path:
    """Unpack a submitted zip into the folder ``into`` safely: no absolute paths, no ``..``, no
    links, bounded size and count. Returns ``into``."""
    into = Path(into)
    try:
        zf = zipfile.ZipFile(zip_path)
    except (zipfile.BadZipFile, OSError) as e:
        raise NoSubmission(f"{zip_path}: not a zip file ({e})") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > MAX_ZIP_ENTRIES:
            raise NoSubmission(f"{zip_path}: {len(infos)} entries (at most {MAX_ZIP_ENTRIES})")
        total = 0
        for info in infos:
            name = info.filename.replace("\\", "/")
            parts = [p for p in name.split("/") if p not in ("", ".")]
            if not parts or name.startswith("/") or ".." in parts:
                continue
            if stat.S_ISLNK(info.external_attr >> 16):
                continue
            total += info.file_size
            if total > MAX_ZIP_TOTAL:
                raise NoSubmission(f"{zip_path}: unpacks to more than {MAX_ZIP_TOTAL >> 20} MB")
            target = into.joinpath(*parts)
            if info.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            with zf.open(info) as src, open(target, "wb") as dst:
                shutil.copyfileobj(src, dst, 65536)
    return into


def read(path) -> Submission:
    """A submission from a folder or a zip file."""
    p = Path(path)
    if p.is_file() and zipfile.is_zipfile(p):
        tmp = tempfile.mkdtemp(prefix="labkit-zip-")
        try:
            return locate(unpack(p, tmp))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    if p.is_file():
        raise InputError(f"{p}: is a file; give the folder that holds your step files "
                         f"({', '.join(s + '.py' for s in STEPS)}), or a zip of it")
    return locate(p)
