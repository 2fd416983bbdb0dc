"""Practice data: the reference values of the practice inputs for a handout without the
reference, each a fuzzy commitment (docs/grading.md, "What the practice data protect"): an
answer passes only by being the value, within the check's tolerance.

Per value y: its scale 2^e (the power of two above its largest entry), where each entry's nested
grids of cells of 2^-L of the scale (L in :data:`LEVELS`) lie so that y is the middle of its cell
at every level, and per level a keyed hash of the cell numbers. :func:`build` computes the data
(a handout's ``labkit/grading/practice.json``), :class:`Sketched` is one stored value.

Example:
    >>> y = np.array([[1.0, 2.0], [3.0, -4.0]])
    >>> s = Sketched.of(y, "1.1", 0, key="k")
    >>> s.error(y, tol=1e-6) < 1e-6, s.error(y + 1e-9, tol=1e-6) < 1e-6, s.error(y + 1e-3 * np.eye(2), tol=1e-6)
    (True, True, inf)
"""
from __future__ import annotations

import hashlib
import json
import math
import secrets
from pathlib import Path

import numpy as np

from labkit.grading.inputs import seeded

FORMAT = 2
#: where the handout keeps the practice data (package data of labkit.grading)
DATA_FILE = Path(__file__).with_name("practice.json")
#: the grid levels: cells of 2^-L of a value's scale, from about 1e-3 to 1e-12 (the checks'
#: tolerances lie between); a tolerance outside is judged at the nearest level
LEVELS = range(10, 41)


def level(tol: float) -> int:
    """The finest level whose half cell (2^-(L+1) of the scale) is at least ``tol``."""
    return min(max(math.floor(-math.log2(max(tol, 1e-300))) - 1, LEVELS[0]), LEVELS[-1])


class Commitment:
    """n numbers y relative to their scales 2^e_i (one for an array, one a scalar of a group),
    committed at every level of :data:`LEVELS`."""

    def __init__(self, n: int, exps, offsets, hashes: dict, salt: str):
        self.n, self.salt = n, salt
        self.exps = np.broadcast_to(np.asarray(exps, float), (n,))
        self.offsets = np.asarray(offsets, float)
        self.hashes = {int(k): v for k, v in hashes.items()}
        self.shift = seeded(salt, "shift").uniform(0.0, 2.0 ** -LEVELS[0], n)  # where each grid starts

    @classmethod
    def of(cls, y, salt: str, per_entry: bool = False) -> "Commitment":
        y = np.asarray(y, float).ravel()
        m = np.abs(y) if per_entry else np.full(y.size, float(np.max(np.abs(y))) if y.size else 0.0)
        exps = np.ceil(np.log2(np.maximum(m, 1e-12)))  # 1e-12: absolute below it, as rel_err
        self = cls(y.size, exps, np.zeros(y.size), {}, salt)
        # the grids' origin within the coarsest cell: y is a multiple of every level's cell from it
        self.offsets = np.mod(y / 2.0 ** self.exps + self.shift, 2.0 ** -LEVELS[0])
        self.hashes = {L: self._hash(L, y) for L in LEVELS}
        return self

    def _hash(self, L: int, z) -> str:
        """The keyed hash of z's cell numbers at level L (y itself: exact integers, half a cell from each border)."""
        u = np.asarray(z, float).ravel() / 2.0 ** self.exps + self.shift - self.offsets
        cells = np.rint(u * 2.0 ** L).astype(np.int64)
        return hashlib.sha256(f"{self.salt}|{L}|".encode() + cells.tobytes()).hexdigest()[:16]

    def error(self, z, tol: float) -> float:
        """z's relative error as far as the hashes tell (2^-(L+1) at the finest level L that holds, at
        most ``tol``), inf when not within ``tol``."""
        z = np.asarray(z, float).ravel()
        if z.size != self.n or not np.all(np.isfinite(z)):
            return math.inf
        L = level(tol)
        if self._hash(L, z) != self.hashes[L]:
            return math.inf
        while L + 1 in self.hashes and self._hash(L + 1, z) == self.hashes[L + 1]:
            L += 1
        return min(2.0 ** -(L + 1), tol)

    def to_json(self) -> dict:
        exps = [int(e) for e in self.exps]
        return {"e": exps if len(set(exps)) > 1 else exps[:1], "offsets": [float(o) for o in self.offsets],
                "hashes": {str(L): h for L, h in self.hashes.items()}}

    @classmethod
    def from_json(cls, d: dict, n: int, salt: str) -> "Commitment":
        return cls(n, d["e"] if len(d["e"]) > 1 else d["e"][0], d["offsets"], d["hashes"], salt)


class Sketched:
    """One stored reference value: an array (its commitment), a tuple of them, or a scalar of the
    check's group (judged with the group, :func:`judge_pending`)."""

    def __init__(self, shape=(), commit=None, parts=None, group=None, index=None):
        self.shape, self.commit, self._parts, self.group, self.index = tuple(shape), commit, parts, group, index

    @classmethod
    def of(cls, y, number: str, i: int, part: int = 0, key: str = "") -> "Sketched":
        y = np.asarray(y, float)
        return cls(y.shape, Commitment.of(y, f"{key}|{number}|{i}|{part}"))

    def to_json(self) -> dict:
        if self._parts is not None:
            return {"kind": "tuple", "parts": [p.to_json() for p in self._parts]}
        return {"kind": "array", "shape": list(self.shape), **self.commit.to_json()}

    @classmethod
    def from_json(cls, d: dict, number: str, i: int, group, key: str, part: int = 0) -> "Sketched":
        if d["kind"] == "tuple":
            return cls(parts=[cls.from_json(p, number, i, group, key, j) for j, p in enumerate(d["parts"])])
        if d["kind"] == "scalar":
            return cls((), group=group, index=int(d["index"]))
        n = math.prod(d["shape"])
        return cls(d["shape"], Commitment.from_json(d, n, f"{key}|{number}|{i}|{part}"))

    def parts(self):
        return self._parts

    def error(self, got, pending=None, call=None, what="", hint="", tol=0.0):
        """``got``'s error as far as the commitment tells (inf: not within ``tol``); a scalar of a group
        is queued in ``pending`` (None)."""
        got = np.asarray(got, float)
        if self.group is not None:
            pending.append((self, float(got), call, what, hint, tol))
            return None
        if got.shape != self.shape:
            return math.inf
        return self.commit.error(got, tol) if got.size else 0.0


def judge_pending(pending: list):
    """Judge the queued scalars (all of the check's group: one Tally judges one check) once every one
    is there (Fail naming the inputs): their error, or None."""
    from labkit.grading.core import Fail

    got = {it[0].index: it[1] for it in pending}
    g = pending[0][0].group if pending else None
    if g is None or len(got) < g.n:
        return None
    tol = min(it[5] for it in pending)
    e = g.error([got[i] for i in range(g.n)], tol)
    if not e <= tol:
        calls = [it[2] for it in pending]
        labels = "; ".join(c.label for c in calls if c.label)
        raise Fail(f"{calls[0].path}: differs from the practice reference on at least one of the {g.n} inputs "
                   f"({labels}) by more than the tolerance {tol:.0e}{pending[0][4]}")
    pending.clear()
    return e


class Store:
    """A handout's practice data: ``entries(number)``, a check's references in the order it asks."""

    def __init__(self, data: dict):
        if data.get("format") != FORMAT:
            raise ValueError(f"practice data of format {data.get('format')!r}, this labkit reads {FORMAT}")
        self.data, self.key = data, data["key"]

    def entries(self, number: str) -> list:
        d = self.data["checks"].get(number)
        if d is None:
            from labkit.grading.core import PracticeDataError

            raise PracticeDataError(f"no practice data for check {number}")
        group = None
        if "scalars" in d:
            n = sum(e["kind"] == "scalar" for e in d["entries"])
            group = Commitment.from_json(d["scalars"], n, f"{self.key}|{number}|scalars")
        return [None if e["kind"] == "none" else Sketched.from_json(e, number, i, group, self.key)
                for i, e in enumerate(d["entries"])]

    def fingerprint(self, number: str):
        d = self.data["checks"].get(number)
        return None if d is None else float(d.get("fingerprint", 0.0))


def build(ref_impl, version: str) -> dict:
    """The practice data of every check, computed with ``ref_impl`` on the practice inputs: each
    reference it asks for sketched (:class:`Sketched`; its scalars as one group) and its fingerprint."""
    from labkit.grading import all_checks, challenge
    from labkit.grading.core import Context

    key, checks = secrets.token_hex(16), {}
    ctx = Context("practice", ref=ref_impl)
    for c in all_checks():
        ctx.begin(c.number)
        plan = c.build(ctx)
        number, entries, scalars = c.number, [], []
        for i, v in enumerate(ctx.refs):
            if v is None:
                entries.append({"kind": "none"})
            elif isinstance(v, tuple):
                parts = [Sketched.of(x, number, i, j, key) for j, x in enumerate(v)]
                entries.append(Sketched(parts=parts).to_json())
            elif np.ndim(v) == 0:
                entries.append({"kind": "scalar", "index": len(scalars)})
                scalars.append(float(v))
            else:
                entries.append(Sketched.of(v, number, i, key=key).to_json())
        checks[number] = {"entries": entries, "fingerprint": ctx.fingerprint(plan.calls)}
        if scalars:
            checks[number]["scalars"] = Commitment.of(scalars, f"{key}|{number}|scalars", per_entry=True).to_json()
    # the default challenge file's practice paths and baselines in the open: the handout's baseline file computes them
    return {"format": FORMAT, "labkit": version, "key": key, "checks": checks,
            "challenge": challenge.planned_data(challenge.load_config(), "practice", ref_impl, figures=True)}


def load(path=None):
    """The installed practice data, or None."""
    p = Path(path or DATA_FILE)
    return Store(json.loads(p.read_text())) if p.is_file() else None
