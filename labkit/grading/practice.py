"""Practice data: the reference values of the practice inputs, for a student handout that ships
no reference solutions, kept as numbers but never in readable form.

Each reference value y (n numbers) is stored as ⌈n/2⌉ random weighted sums of its entries, each
sum over about four entries and each entry in two sums, plus its order of magnitude (a power of
two). That tells a right answer from a wrong one (a wrong entry changes two sums) but does not
give the value back (fewer sums than unknowns), the trick of hiding answers in public tests by
random projections. A check's scalar references are sketched together. The weights come from a
seed derived from the check and the value's position, so only the sums are stored.

:func:`build` computes the data with the reference solutions on the practice inputs (what
``labkit release --student`` ships as ``labkit/grading/practice.json``); :func:`load` reads
them; :class:`Sketched` stands for one stored value in a check.

Example:
    >>> y = np.array([[1.0, 2.0], [3.0, -4.0]])
    >>> s = Sketched.of(y, "1.1", 0)
    >>> s.proj.size < y.size, s.error(y) < 1e-15, s.error(y + 1e-3 * np.eye(2)) > 1e-5
    (True, True, True)
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

FORMAT = 1
#: where the handout keeps the practice data (package data of labkit.grading)
DATA_FILE = Path(__file__).with_name("practice.json")


def _seed(*key) -> int:
    return int.from_bytes(hashlib.sha256("|".join(map(str, key)).encode()).digest()[:8], "little")


def design(n: int, seed: int) -> np.ndarray:
    """The (⌈n/2⌉ x n) weight matrix of a sketch: each entry in two rows, about four entries a row."""
    rng = np.random.default_rng(seed)
    k = max(1, math.ceil(n / 2))
    R = np.zeros((k, n))
    slots = np.concatenate([rng.permutation(n), rng.permutation(n)])
    for i, chunk in enumerate(np.array_split(slots, k)):
        for j in chunk:
            R[i, j] += rng.uniform(0.5, 1.5) * rng.choice([-1.0, 1.0])
    return R


def _scale_exp(y) -> int:
    m = float(np.max(np.abs(y))) if np.size(y) else 0.0
    return int(math.ceil(math.log2(m))) if m > 1e-300 else -1000


class Sketched:
    """One stored reference value (array, tuple of arrays, or a scalar of the check's group)."""

    def __init__(self, shape=(), proj=None, scale_exp=0, seed=0, parts=None, group=None, index=None, names=None):
        self.shape = tuple(shape)
        self.proj = None if proj is None else np.asarray(proj, float)
        self.scale_exp, self.seed = scale_exp, seed
        self._parts, self.group, self.index = parts, group, index
        if parts is not None and names is None:
            names = tuple(f"item {j + 1}" for j in range(len(parts)))
        self.names = names

    # -- building ----------------------------------------------------------------------------------
    @classmethod
    def of(cls, y, number: str, i: int, part: int = 0) -> "Sketched":
        y = np.asarray(y, float)
        seed = _seed("labkit-practice", number, i, part)
        proj = design(y.size, seed) @ y.ravel() if y.size else np.zeros(0)
        return cls(y.shape, proj, _scale_exp(y), seed)

    def to_json(self) -> dict:
        if self._parts is not None:
            return {"kind": "tuple", "parts": [p.to_json() for p in self._parts]}
        if self.group is not None:
            return {"kind": "scalar", "index": self.index}
        return {"kind": "array", "shape": list(self.shape), "scale_exp": self.scale_exp,
                "proj": [float(x) for x in self.proj]}

    @classmethod
    def from_json(cls, d: dict, number: str, i: int, group) -> "Sketched":
        if d["kind"] == "tuple":
            parts = [cls.from_json(p, number, i, group) for p in d["parts"]]
            for j, p in enumerate(parts):
                p.seed = _seed("labkit-practice", number, i, j)
            return cls(parts=parts)
        if d["kind"] == "scalar":
            return cls((), group=group, index=int(d["index"]))
        return cls(d["shape"], d["proj"], int(d["scale_exp"]), _seed("labkit-practice", number, i, 0))

    # -- judging -------------------------------------------------------------------------------------
    @property
    def shapes(self):
        return [p.shape for p in self._parts]

    def parts(self):
        return self._parts

    def named(self, names) -> "Sketched":
        self.names = tuple(names)
        return self

    def error(self, got, pending=None, call=None, what="", hint="", tol=0.0):
        """Relative error of ``got`` as far as the sketch can tell (at most the error relative to
        the largest entry, up to a factor of two); for a scalar of a group, None after queueing
        it in ``pending`` (:func:`judge_pending` judges the group)."""
        got = np.asarray(got, float)
        if self.group is not None:
            if pending is None:
                raise ValueError("a scalar of a group is judged with the group")
            pending.append((self, float(got), call, what, hint, tol))
            return None
        if got.shape != self.shape:
            return math.inf
        if not got.size:
            return 0.0
        R = design(got.size, self.seed)
        scale = 2.0 ** self.scale_exp if self.scale_exp > -1000 else 1e-12
        return float(np.max(np.abs(R @ got.ravel() - self.proj) / (np.sum(np.abs(R), axis=1) * scale)))


class ScalarGroup:
    """The scalar references of one check, sketched together."""

    def __init__(self, n: int, proj, scale_exp: int, seed: int):
        self.n, self.proj, self.scale_exp, self.seed = n, np.asarray(proj, float), scale_exp, seed


def judge_pending(pending: list):
    """Judge the queued scalars of complete groups; raises Fail naming the inputs, returns the
    worst error (or None when nothing was judged)."""
    from labkit.grading.core import Fail

    worst = None
    groups: dict = {}
    for item in pending:
        groups.setdefault(id(item[0].group), []).append(item)
    done = []
    for items in groups.values():
        g = items[0][0].group
        got = {it[0].index: it[1] for it in items}
        if len(got) < g.n:
            continue
        y = np.array([got[i] for i in range(g.n)])
        R = design(g.n, g.seed)
        scale = 2.0 ** g.scale_exp if g.scale_exp > -1000 else 1e-12
        e = float(np.max(np.abs(R @ y - g.proj) / (np.sum(np.abs(R), axis=1) * scale)))
        worst = e if worst is None else max(worst, e)
        tol = items[0][5]
        if not e <= tol:
            calls = [it[2] for it in items]
            labels = "; ".join(c.label for c in calls if c.label)
            c0 = calls[0]
            raise Fail(f"{c0.path}: differs from the stored practice reference on at least one of the {g.n} inputs "
                       f"({labels}) by about {e:.1e} (tolerance {tol:.0e}){items[0][4]}",
                       f"{c0.path}: differs from the reference on at least one of the {g.n} inputs (tolerance "
                       f"{tol:.0e}){items[0][4]}")
        done.extend(items)
    for it in done:
        pending.remove(it)
    return worst


class Recorder:
    """Collects the reference values of every check while the practice data are built."""

    def __init__(self):
        self.values: dict = {}
        self.prints: dict = {}

    def value(self, number: str, i: int, v) -> None:
        self.values.setdefault(number, []).append(v)

    def fingerprint(self, number: str, fp: float) -> None:
        self.prints[number] = fp

    def to_json(self, version: str) -> dict:
        checks = {}
        for number, vals in self.values.items():
            entries, scalars = [], []
            for i, v in enumerate(vals):
                if v is None:
                    entries.append({"kind": "none"})
                elif isinstance(v, tuple):
                    entries.append(Sketched(parts=[Sketched.of(x, number, i, j) for j, x in enumerate(v)]).to_json())
                elif np.ndim(v) == 0:
                    entries.append({"kind": "scalar", "index": len(scalars)})
                    scalars.append(float(v))
                else:
                    entries.append(Sketched.of(v, number, i).to_json())
            d = {"entries": entries, "fingerprint": self.prints.get(number, 0.0)}
            if scalars:
                y = np.array(scalars)
                seed = _seed("labkit-practice", number, "scalars")
                d["scalars"] = {"n": len(scalars), "scale_exp": _scale_exp(y),
                                "proj": [float(x) for x in design(y.size, seed) @ y]}
            checks[number] = d
        for number, fp in self.prints.items():
            checks.setdefault(number, {"entries": [], "fingerprint": fp})
        return {"format": FORMAT, "labkit": version, "checks": checks}


class Store:
    """The practice data of a handout: ``entries(number)`` gives a check's stored references in
    the order the check asks for them."""

    def __init__(self, data: dict):
        if data.get("format") != FORMAT:
            raise ValueError(f"practice data of format {data.get('format')!r}, this labkit reads {FORMAT}")
        self.data = data

    def entries(self, number: str) -> list:
        d = self.data["checks"].get(number)
        if d is None:
            from labkit.grading.core import PracticeDataError

            raise PracticeDataError(f"no practice data for check {number}")
        group = None
        if "scalars" in d:
            s = d["scalars"]
            group = ScalarGroup(int(s["n"]), s["proj"], int(s["scale_exp"]), _seed("labkit-practice", number, "scalars"))
        return [None if e["kind"] == "none" else Sketched.from_json(e, number, i, group)
                for i, e in enumerate(d["entries"])]

    def fingerprint(self, number: str):
        d = self.data["checks"].get(number)
        return None if d is None else float(d.get("fingerprint", 0.0))


def build(ref_impl, version: str) -> dict:
    """The practice data of every check, computed with ``ref_impl`` on the practice inputs."""
    from labkit.grading import all_checks
    from labkit.grading.core import Context

    rec = Recorder()
    ctx = Context("practice", ref=ref_impl, recorder=rec)
    for c in all_checks():
        ctx.begin(c.number)
        plan = c.build(ctx)
        rec.fingerprint(c.number, ctx.fingerprint(plan.calls))
    return rec.to_json(version)


def load(path=None):
    """The installed practice data, or None."""
    p = Path(path) if path is not None else DATA_FILE
    if not p.is_file():
        return None
    return Store(json.loads(p.read_text()))
