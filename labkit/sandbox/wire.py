"""What the sandboxed child may send its parent: plain data in JSON frames, never a pickle.

Every byte the child writes is the student's to choose: a pickle read in the parent would let a
returned object's ``__reduce__`` run in the process that keeps the score. A frame is an 8-byte
little-endian length and UTF-8 JSON of None / bool / int / float / str / list and tagged objects
(``{"$": tag, ...}``: tuple, dict, complex, bytes, numeric numpy arrays / scalars as dtype, shape
and raw bytes). Nothing in it can name a class or a function; the parent builds every array
from bytes of a whitelisted dtype and refuses anything else (:class:`WireError`). Parent ->
child stays pickle: the child trusts its parent.

Example:
    >>> import numpy as np
    >>> v = (np.arange(3.0), 2.5, [1 + 2j, None], {"k": np.float64(1.5)})
    >>> back = decode_value(encode_value(v))
    >>> type(back).__name__, back[0].dtype, back[2][0], type(back[3]["k"]).__name__
    ('tuple', dtype('float64'), (1+2j), 'float64')
    >>> try:
    ...     encode_value({"Q": object()})
    ... except Unsupported as e:
    ...     print(e)
    your function returned an object of type object (the value at 'Q' of a dict); return numpy arrays / floats (or tuples / lists of them)
"""
from __future__ import annotations

import base64
import binascii
import json
import math
import re
import struct

import numpy as np

#: the error name the parent reports for a value that is not plain data
UNSUPPORTED = "UnsupportedResult"
#: one returned value, encoded: the checks use arrays of at most a few hundred numbers
MAX_VALUE = 256 * 2**10
#: a frame may hold this much besides its values (kind, nonce, exception names and messages)
FRAME_OVERHEAD = 16 * 2**10
#: the largest frame the parent reads before it knows what was asked (hello, load answers)
SMALL_FRAME = 64 * 2**10
#: JSON values in one returned value: a list of a few hundred numbers passes, an array counts one
MAX_ITEMS = 2048


def frame_limit(n_calls: int) -> int:
    """The largest answer to ``n_calls`` calls the parent reads: what they can need, so a forged
    length or a flood cannot make it allocate more than a few MB."""
    return FRAME_OVERHEAD + n_calls * (MAX_VALUE * 4 // 3 + 4 * 2**10)


def item_limit(n_calls: int) -> int:
    """The most JSON values such an answer may hold (a frame of empty lists costs tens of bytes
    of memory per byte: the bytes alone do not bound what parsing builds)."""
    return 256 + n_calls * (MAX_ITEMS + 64)


def count_items(data: bytes) -> int:
    """An upper bound on the JSON values in ``data``, without parsing: every value but the first
    follows a comma or opens a container."""
    return 1 + data.count(b",") + data.count(b"[") + data.count(b"{")


#: nesting of lists / tuples / dicts (a self-containing list would never end)
MAX_DEPTH = 16

_HINT = "return numpy arrays / floats (or tuples / lists of them)"
_DTYPE = re.compile(r"[<>|][biufc]\d{1,2}")  # numeric dtypes only: no object, string, record
_NUMERIC = "biufc"


class WireError(Exception):
    """The parent refuses a frame or a value: not the plain data this module writes."""


class Unsupported(Exception):
    """The child cannot send a returned value: it is not plain data (message says what to return)."""


def _type_name(v) -> str:
    """"ex07_mtnd.Evil", "set", "numpy.matrix": the type as the student knows it."""
    t = type(v)
    module, name = str(getattr(t, "__module__", "?")), str(getattr(t, "__qualname__", t.__name__))
    if module.startswith(("labkit_submission", "labkit_student_")):
        module = module.partition(".")[2]
    return name if module in ("builtins", "") else f"{module}.{name}"


# -- child side: value -> JSON tree ------------------------------------------------------------
def encode_value(v, depth: int = 0, inside: str = ""):
    """A returned value as a JSON-ready tree, or :class:`Unsupported` naming the offending type."""
    if depth > MAX_DEPTH:
        raise Unsupported(f"your function returned data nested more than {MAX_DEPTH} levels deep{inside}; {_HINT}")
    if v is None or type(v) is bool:
        return v
    if isinstance(v, (np.ndarray, np.generic)):
        return _encode_numpy(v, inside)
    if isinstance(v, int):
        # beyond 64 bits JSON readers disagree; such an "int" is a float answer anyway
        return int(v) if -2**63 <= v < 2**63 else float(v)
    if isinstance(v, float):
        return float(v)
    if isinstance(v, complex):
        return {"$": "complex", "re": float(v.real), "im": float(v.imag)}
    if isinstance(v, str):
        return str.__str__(v)
    if isinstance(v, (bytes, bytearray)):
        return {"$": "bytes", "data": base64.b64encode(bytes(v)).decode("ascii")}
    if isinstance(v, (tuple, list)):
        kind = "tuple" if isinstance(v, tuple) else "list"
        items = [encode_value(x, depth + 1, f" (item {i} of a {kind}{inside})") for i, x in enumerate(v)]
        return {"$": "tuple", "items": items} if kind == "tuple" else items
    if isinstance(v, dict):
        return {"$": "dict", "items": [[encode_value(k, depth + 1, f" (a key of a dict{inside})"),
                                        encode_value(x, depth + 1, f" (the value at {k!r:.40} of a dict{inside})")]
                                       for k, x in v.items()]}
    raise Unsupported(f"your function returned an object of type {_type_name(v)}{inside}; {_HINT}")


def _encode_numpy(v, inside: str):
    dt = v.dtype
    if dt.kind not in _NUMERIC or dt.fields is not None or dt.subdtype is not None:
        raise Unsupported(f"your function returned a numpy {'array' if isinstance(v, np.ndarray) else 'scalar'} "
                          f"of dtype {dt}{inside}; {_HINT} of real numbers")
    if isinstance(v, np.generic):
        return {"$": "npscalar", "dtype": dt.str, "data": base64.b64encode(v.tobytes()).decode("ascii")}
    # a subclass (np.matrix, a masked array) goes as the plain array of its numbers
    a = np.asarray(v).view(np.ndarray)  # tobytes() is C order whatever the strides
    return {"$": "ndarray", "dtype": dt.str, "shape": list(a.shape),
            "data": base64.b64encode(a.tobytes()).decode("ascii")}


def encode_checked(v):
    """:func:`encode_value`, and refuse a value too big to send (:data:`MAX_VALUE`)."""
    tree = encode_value(v)
    data = json.dumps(tree).encode("utf-8")
    if len(data) > MAX_VALUE:
        raise Unsupported(f"your function returned {len(data) / 2**10:.0f} kB of data; the checks expect small "
                          f"arrays (at most {MAX_VALUE // 2**10} kB)")
    if count_items(data) > MAX_ITEMS:
        raise Unsupported(f"your function returned about {count_items(data)} separate values (lists of numbers?); "
                          f"the checks expect numpy arrays or at most {MAX_ITEMS} numbers")
    return tree


# -- parent side: JSON tree -> value, trusting nothing ------------------------------------------
def decode_value(t, depth: int = 0):
    """The value of a tree :func:`encode_value` wrote (builtins and plain numeric numpy only, no
    class looked up by name); :class:`WireError` on anything else."""
    if depth > MAX_DEPTH:
        raise WireError(f"data nested more than {MAX_DEPTH} levels deep")
    if t is None or type(t) in (bool, int, float, str):
        return t
    if type(t) is list:
        return [decode_value(x, depth + 1) for x in t]
    if type(t) is not dict:
        raise WireError(f"unexpected JSON value of type {type(t).__name__}")
    tag = t.get("$")
    if tag == "tuple":
        return tuple(decode_value(x, depth + 1) for x in _field(t, "items", list))
    if tag == "dict":
        out = {}
        for pair in _field(t, "items", list):
            if type(pair) is not list or len(pair) != 2:
                raise WireError("a dict entry is not a [key, value] pair")
            k = decode_value(pair[0], depth + 1)
            try:
                hash(k)
            except TypeError:
                raise WireError(f"a dict key of type {type(k).__name__} is not hashable") from None
            out[k] = decode_value(pair[1], depth + 1)
        return out
    if tag == "complex":
        return complex(_field(t, "re", (int, float)), _field(t, "im", (int, float)))
    if tag == "bytes":
        return _b64(t)
    if tag in ("ndarray", "npscalar"):
        return _decode_numpy(t, tag)
    raise WireError(f"unknown tag {str(tag)[:40]!r}")


def _field(t: dict, key: str, types):
    v = t.get(key)
    types = types if isinstance(types, tuple) else (types,)
    if type(v) not in types:
        raise WireError(f"field {key!r} missing or of type {type(v).__name__}")
    return v


def _b64(t: dict) -> bytes:
    try:
        return base64.b64decode(_field(t, "data", str), validate=True)
    except (binascii.Error, ValueError):
        raise WireError("field 'data' is not base64") from None


def _decode_numpy(t: dict, tag: str):
    code = _field(t, "dtype", str)
    if not _DTYPE.fullmatch(code):
        raise WireError(f"dtype {code[:20]!r} is not a numeric dtype")
    try:  # the pattern admits plain numeric dtypes only (no fields, no sub-arrays)
        dt = np.dtype(code)
    except TypeError:
        raise WireError(f"dtype {code!r} is not known to numpy") from None
    raw = _b64(t)
    if tag == "npscalar":
        if len(raw) != dt.itemsize:
            raise WireError(f"a {dt} scalar needs {dt.itemsize} bytes, got {len(raw)}")
        return np.frombuffer(raw, dtype=dt)[0]
    shape = _field(t, "shape", list)
    if len(shape) > 32 or any(type(s) is not int or s < 0 for s in shape):
        raise WireError("shape is not a list of at most 32 non-negative ints")
    if math.prod(shape) * dt.itemsize != len(raw):
        raise WireError(f"shape {shape} of {dt} needs {math.prod(shape) * dt.itemsize} bytes, got {len(raw)}")
    # a copy: writable, and no longer tied to the frame's buffer
    return np.frombuffer(raw, dtype=dt).reshape(tuple(shape)).copy()


# -- frames --------------------------------------------------------------------------------------
def write_frame(stream, obj: dict) -> None:
    """Child: one JSON frame."""
    data = json.dumps(obj, separators=(",", ":")).encode("utf-8")
    stream.write(struct.pack("<Q", len(data)) + data)
    stream.flush()


def parse_frame(data: bytes, max_items: int | None = None) -> dict:
    """Parent: the body of one frame as a JSON object, or WireError; more than ``max_items``
    values (:func:`count_items`) are refused before parsing."""
    if max_items is not None and count_items(data) > max_items:
        raise WireError(f"a frame of about {count_items(data)} values (at most {max_items})")
    try:
        msg = json.loads(data.decode("utf-8"), parse_constant=float)
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        raise WireError(f"not a JSON frame ({type(e).__name__})") from None
    if type(msg) is not dict:
        raise WireError("a frame is not a JSON object")
    return msg


#: what a terminal would act on rather than show: C0 controls but tab and newline (ESC starts the
#: sequences that clear the screen, move the cursor, set the title or the clipboard; CR overwrites a
#: line), DEL, the C1 controls (U+009B is a CSI on its own) and the bidirectional overrides that
#: make a line read otherwise than its characters go
_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")


def text(v, limit: int = 500) -> str:
    """Parent: a string field of a frame, checked and made printable (no terminal escapes, no lone
    surrogates)."""
    if type(v) is not str:
        raise WireError(f"a text field of type {type(v).__name__}")
    return printable(v[:limit].encode("utf-8", "replace").decode("utf-8"))


def printable(v: str) -> str:
    """Parent: text the child printed, every control character (:data:`_CONTROL`) shown as ``?``,
    so a student's print cannot clear the screen, move the cursor over the grader's lines or set
    the terminal's title or clipboard.

    Example:
        >>> printable("ok\\n\\x1b[2J\\x1b]0;title\\x07done\\r")
        'ok\\n?[2J?]0;title?done?'
    """
    return _CONTROL.sub("?", v)
