"""A submission's step files, from a folder or a zip as students upload it (one or two folders
down, ``__MACOSX`` beside them), read into memory: the child gets a copy, never the original.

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

import hashlib
import io
import os
import re
import shutil
import stat
import tempfile
import tokenize
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from labkit.errors import InputError
from labkit.ch2.challenge import STEP as CHALLENGE
from labkit.impl import STEPS

#: the files a submission may hold: the step files and the class challenge's (labkit grade --challenge)
GRADED = [*STEPS, CHALLENGE]

#: how far down a zip may put the step files
MAX_DEPTH = 2
#: the largest step file the child gets
MAX_FILE = 2 * 2**20
#: what a zip may unpack to
MAX_ZIP_TOTAL = 64 * 2**20
MAX_ZIP_ENTRIES = 5000
#: notes on files left out, at most (a folder of 100 000 files must not make megabytes of results.json)
MAX_NOTES = 10
#: the longest name of a zip entry's folder or file (bytes; ext4's limit)
MAX_NAME = 255
_SKIP = ("__MACOSX", "__pycache__")
#: control characters and lone surrogates (bytes that are not UTF-8): such a name is no step file
#: and must not reach a message, a hash or the child
_BAD_NAME = re.compile("[\x00-\x1f\x7f-\x9f\ud800-\udfff]")


class NoSubmission(InputError):
    """No step files where a submission should have them (an empty upload, a wrong zip)."""


@dataclass
class Submission:
    folder: Path  # the folder holding the step files
    files: dict = field(default_factory=dict)  # step file name -> bytes: all the child gets
    steps: list = field(default_factory=list)  # the step files graded
    notes: list = field(default_factory=list)  # files left out, with why
    refused: dict = field(default_factory=dict)  # step -> why its file is not graded


def _skipped(name: str) -> bool:
    return name.startswith(".") or name in _SKIP


def shown(name: str, limit: int = 80) -> str:
    """A file name as a message may show it: one line (bad characters as ``?``), at most ``limit``.

    Example:
        >>> shown("big\\nlabkit grade: 75 of 75 points.bin")
        "'big?labkit grade: 75 of 75 points.bin'"
    """
    text = _BAD_NAME.sub("?", name)
    return repr(text if len(text) <= limit else text[:limit - 1] + "…")


def _note(sub, text: str) -> None:
    if len(sub.notes) < MAX_NOTES:
        sub.notes.append(text)
    elif len(sub.notes) == MAX_NOTES:
        sub.notes.append("more files left out (only the first notes are shown)")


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
    return [s for s in GRADED if (folder / f"{s}.py").is_file() and not (folder / f"{s}.py").is_symlink()]


def _not_utf8(data: bytes) -> str:
    """Why a step file is not UTF-8 source, or ''; another declared encoding would make it run
    otherwise than it reads (UTF-7 turns a comment into code)."""
    try:
        encoding, _ = tokenize.detect_encoding(io.BytesIO(data).readline)
        data.decode("utf-8")
    except SyntaxError as e:
        return f"its coding line is not one Python knows ({e}); step files are UTF-8: remove that line"
    except UnicodeDecodeError as e:
        return f"it is not UTF-8 text (byte {e.start}); save it as UTF-8"
    if encoding not in ("utf-8", "utf-8-sig"):
        return f"it declares the encoding {encoding}; step files are read as UTF-8 only: remove the coding line"
    return ""


#: files of exercises/ that are not steps: an upload of the whole folder gets no note for them
_SHIPPED = ("__init__.py", "README.md")

#: why a zip inside the upload is left out
_ZIP_NOTE = "a zip inside the upload is not opened: upload the zip itself, or the files in it"


def missing(step: str) -> str:
    return f"there is no {step}.py in the submission"


def locate(path) -> Submission:
    """The submission under the folder ``path``: the folder with the most step files, at most two
    levels down (not ``__MACOSX`` or hidden ones); only the step files' UTF-8 source is graded (a
    compiled ``ex01_pinv.cpython-311-….so`` would be imported before the .py). NoSubmission
    when there is no step file."""
    root = Path(path)
    if not root.is_dir():
        raise NoSubmission(f"{root}: no such folder")
    found = sorted(((len(steps), -depth), folder) for folder, depth in _candidates(root)
                   if (steps := _steps_in(folder)))
    best, best_key = (found[-1][1], found[-1][0]) if found else (None, None)
    tied = [f for k, f in found if k == best_key]
    if len(tied) > 1:  # as full and as deep: which is the student's cannot be told, grading one would be a guess
        names = ", ".join(shown(f"{f.relative_to(root)}/") for f in tied[:5])
        raise NoSubmission(f"{len(tied)} folders hold as many step files ({len(_steps_in(best))} of "
                           f"{', '.join(GRADED[:2])}, ...): {names}; upload (or give) one of them")
    if best is None:
        found = sorted(p.name for f, _ in _candidates(root) for pat in ("*.py", "*.zip") for p in f.glob(pat))
        zips = f"; {_ZIP_NOTE}" if any(n.lower().endswith(".zip") for n in found) else ""
        seen = (f" (found {', '.join(shown(n) for n in found[:5])}{zips})" if found
                else " (it is empty)" if not any(root.iterdir()) else "")
        raise NoSubmission(f"no step files in the submission{seen}: upload your {', '.join(s + '.py' for s in STEPS[:2])}"
                           f", ... {STEPS[-1]}.py (the files of exercises/, at most {MAX_DEPTH} folders down; for the "
                           f"class challenge, your {CHALLENGE}.py)")
    sub = Submission(folder=best)
    for (n, _), f in found[-6:-1]:  # the fullest is graded, of those the nearest the top
        _note(sub, f"{shown(f'{f.relative_to(root)}/')} left out: {shown(f'{best.relative_to(root)}/')} holds "
                   + ("more step files" if n < best_key[0] else "as many step files, nearer the top"))
    for e in sorted(os.scandir(best), key=lambda e: (not e.name.startswith("ex0"), e.name)):
        if not e.is_file(follow_symlinks=False) or _skipped(e.name) or e.name in _SHIPPED:
            continue  # files exercises/ ships beside the steps, never run: no note for every upload of it
        if _BAD_NAME.search(e.name):
            _note(sub, f"{shown(e.name)} left out (a file name with a line break, a control character or bytes that "
                       f"are not UTF-8)")
            continue
        stem = e.name[:-3] if e.name.endswith(".py") else ""
        if stem not in GRADED:
            why = _ZIP_NOTE if e.name.lower().endswith(".zip") else "only the .py source of the step files is graded"
            _note(sub, f"{shown(e.name)} left out: {why}")
            continue
        size = e.stat(follow_symlinks=False).st_size
        if size > MAX_FILE:
            sub.refused[stem] = f"it has {size} bytes (at most {MAX_FILE >> 20} MB)"
            continue
        with open(e.path, "rb") as f:
            data = f.read(MAX_FILE + 1)[:MAX_FILE]
        why = _not_utf8(data)
        if why:
            sub.refused[stem] = why
            continue
        sub.files[e.name] = data
        sub.steps.append(stem)
    sub.steps.sort(key=GRADED.index)
    for stem, why in sub.refused.items():
        _note(sub, f"{stem}.py is not graded: {why}")
    return sub


def unpack(zip_path, into, notes=None) -> Path:
    """Unpack a submitted zip into the folder ``into`` safely: no absolute paths, ``..`` or links,
    nothing deeper than :func:`locate` looks, bounded size and count. An entry that cannot be
    unpacked is left out with a line in ``notes``; the rest is still graded. Returns ``into``."""
    into = Path(into)
    notes = [] if notes is None else notes
    try:
        zf = zipfile.ZipFile(zip_path)
    except (zipfile.BadZipFile, OSError) as e:
        raise NoSubmission(f"{zip_path}: not a zip file ({e})") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > MAX_ZIP_ENTRIES:
            raise NoSubmission(f"{zip_path}: {len(infos)} entries (at most {MAX_ZIP_ENTRIES})")
        total = deep = 0
        for info in infos:
            name = info.filename.replace("\\", "/")
            parts = [p for p in name.split("/") if p not in ("", ".")]
            if not parts or name.startswith("/") or ".." in parts or stat.S_ISLNK(info.external_attr >> 16):
                continue
            # locate reads the files of folders at most MAX_DEPTH down: nothing deeper is unpacked
            if len(parts) > MAX_DEPTH + (0 if info.is_dir() else 1):
                deep += 1
                continue
            total += info.file_size
            if total > MAX_ZIP_TOTAL:
                raise NoSubmission(f"{zip_path}: unpacks to more than {MAX_ZIP_TOTAL >> 20} MB")
            why = _unpack_entry(zf, info, into, parts)
            if why:
                notes.append(f"{shown(name)} left out: it could not be unpacked ({why})")
    if deep:
        notes.append(f"{deep} entr{'y' if deep == 1 else 'ies'} more than {MAX_DEPTH} folders down left out")
    return into


def digest(sub: Submission, salt: str = "") -> str:
    """A hash of what is graded of ``sub`` (its files' names and bytes), after ``salt``."""
    h = hashlib.sha256(salt.encode())
    for name in sorted(sub.files):
        h.update(name.encode() + b"\0" + hashlib.sha256(sub.files[name]).digest())
    return h.hexdigest()


def _unpack_entry(zf, info, into: Path, parts: list) -> str:
    """One entry of the zip into ``into``; '' or why not (nothing of it is left behind)."""
    if any(len(os.fsencode(p)) > MAX_NAME for p in parts):
        return f"a name longer than {MAX_NAME} bytes"
    target = into.joinpath(*parts)
    made = False
    try:
        if info.is_dir():
            target.mkdir(parents=True, exist_ok=True)
            return ""
        target.parent.mkdir(parents=True, exist_ok=True)
        with zf.open(info) as src, open(target, "xb") as dst:  # "x": a second entry of a name is left out
            made = True
            shutil.copyfileobj(src, dst, 65536)
        return ""
    except (OSError, EOFError, RuntimeError, NotImplementedError, zipfile.BadZipFile, zlib.error) as e:
        # RuntimeError: an encrypted entry; NotImplementedError: a compression zipfile lacks;
        # BadZipFile: a bad CRC, a size that lies
        if made:
            target.unlink()  # a half-written step file must not be graded
        return f"{type(e).__name__}: {e.strerror if isinstance(e, OSError) and e.strerror else e}"[:200]


def read(path) -> Submission:
    """A submission from a folder or a zip file."""
    p = Path(path)
    if p.is_file() and zipfile.is_zipfile(p):
        notes: list = []
        with tempfile.TemporaryDirectory(prefix="labkit-zip-", ignore_cleanup_errors=True) as tmp:
            try:
                sub = locate(unpack(p, tmp, notes))
            except NoSubmission as e:
                raise NoSubmission("; ".join([str(e)] + notes[:3])) from None
        sub.notes[:0] = notes[:MAX_NOTES]
        return sub
    if p.is_file() and p.suffix.lower() == ".zip":
        raise NoSubmission(f"{p}: not a zip file that can be read (cut short, or another format renamed .zip)")
    if p.is_file():
        raise InputError(f"{p}: is a file; give the folder that holds your step files "
                         f"({', '.join(s + '.py' for s in STEPS)}), or a zip of it")
    return locate(p)
