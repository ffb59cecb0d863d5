"""Summaries: any blackboard value as a small, JSON-safe description.

A snapshot cannot store a 240x320 RGB frame every tick, nor a planner object; it stores a
*summary* of each value, small enough to read in a terminal and to write in a few
microseconds. :func:`summarise` maps a value to plain JSON (``None``, ``bool``, ``int``,
``float``, ``str``, lists and string-keyed dicts) by these rules:

============================== ===============================================================
value                          summary
============================== ===============================================================
None, bool, int, str           itself (a str longer than :data:`MAX_STR` is cut, ``...`` added)
float                          itself; NaN and infinities as the strings ``"NaN"``,
                               ``"Infinity"``, ``"-Infinity"`` (JSON has no such numbers)
numpy scalar                   the Python scalar, by the rules above
ndarray, at most               its values as (nested) lists, e.g. a pose ``[1.0, 2.5, 0.3]``
:data:`SMALL_ARRAY` elements
larger ndarray                 ``{"$type": "ndarray", "shape", "dtype", "min", "max", "mean"}``
                               over the finite values, plus ``"nonfinite": count`` when some are
                               NaN/inf; arrays over :data:`SAMPLE_ABOVE` elements (and every
                               value of a :data:`SUMMARY_ONLY` key) are measured on an evenly
                               strided sample of about :data:`SAMPLE_SIZE` elements and say
                               ``"sampled": true``
object with ``snapshot()``     ``{"$type": class name, "snapshot": snapshot()}``, made JSON-safe
                               by :func:`json_safe` but not shortened: the object chose what is
                               worth keeping (the candidate memory returns a small table)
list, tuple                    up to :data:`MAX_ITEMS` items: the list of item summaries; longer:
                               ``{"$type": "list", "len", "head": first 3, "tail": last 2}``
dict                           ``{key: summary}`` (keys as strings), the first :data:`MAX_KEYS`
                               keys; longer dicts add ``"$more": count``
dataclass instance             ``{"$type": class name, field: summary, ...}``
anything else                  ``{"$type": class name}``
============================== ===============================================================

Nesting deeper than :data:`MAX_DEPTH` ends in ``{"$type": class name}``. A value whose
``snapshot()`` raises is summarised as ``{"$type": ..., "error": "..."}``: recording never
stops an episode.

:func:`fingerprint` is the cheap change test the recorder uses for a value that is the same
object as on the previous tick (it may have been mutated in place).
"""

from __future__ import annotations

import dataclasses
import math
import operator
import warnings
import zlib
from typing import Any

import numpy as np

#: Arrays with at most this many elements are written as plain lists of values.
SMALL_ARRAY = 16
#: Arrays with more elements than this are measured on a strided sample.
SAMPLE_ABOVE = 16_384
#: About how many elements a sampled array's statistics are computed from.
SAMPLE_SIZE = 1_024
#: Same-object arrays up to this many bytes are compared by a CRC of all their bytes.
EXACT_FINGERPRINT_BYTES = 131_072
#: Keys whose values are big images: always sampled, never listed, compared by identity.
SUMMARY_ONLY: frozenset[str] = frozenset({"/obs/rgb", "/obs/depth", "/obs/seg"})
#: Lists and tuples longer than this are written as length, head and tail.
MAX_ITEMS = 8
#: Dicts keep their first this-many keys.
MAX_KEYS = 32
#: :func:`json_safe` keeps lists up to this long.
MAX_SAFE_ITEMS = 256
#: Strings are cut to this many characters.
MAX_STR = 200
#: Containers nested deeper than this are summarised by their type name only.
MAX_DEPTH = 5

_SCALARS = (bool, int, str, type(None))


def summarise(value: Any, key: str | None = None) -> Any:
    """The JSON-safe summary of ``value`` (see the module docstring for the rules).

    ``key`` is the blackboard key the value lives under; keys in :data:`SUMMARY_ONLY` are
    always summarised by statistics on a sample, whatever their size.
    """
    if key is not None and key in SUMMARY_ONLY and isinstance(value, np.ndarray):
        return array_summary(value, force_sample=True)
    return _summarise(value, 0)


def _summarise_generic(value: Any, depth: int) -> Any:
    """The rules of the module docstring, by ``isinstance`` tests, for any value.

    :func:`_summarise` dispatches on the exact type instead and comes here for every type
    its table does not handle; the two give the same summary for every value (tested).
    """
    if isinstance(value, _SCALARS):
        if isinstance(value, str) and len(value) > MAX_STR:
            return value[:MAX_STR] + "..."
        return value
    if isinstance(value, float):
        return json_float(float(value))
    if isinstance(value, np.ndarray):
        return array_summary(value)
    if isinstance(value, np.generic):
        return _summarise(value.item(), depth)
    if depth >= MAX_DEPTH:
        return {"$type": type(value).__name__}
    snap = getattr(value, "snapshot", None)
    if callable(snap) and not isinstance(value, type):
        try:
            return {"$type": type(value).__name__, "snapshot": json_safe(snap())}
        except Exception as exc:  # noqa: BLE001 - a broken snapshot() must not stop an episode
            return {"$type": type(value).__name__, "error": f"snapshot() raised {type(exc).__name__}: {exc}"[:MAX_STR]}
    if isinstance(value, (list, tuple)):
        return list_summary(value, depth)
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for i, (k, v) in enumerate(value.items()):
            if i == MAX_KEYS:
                out["$more"] = len(value) - MAX_KEYS
                break
            out[str(k)] = _summarise(v, depth + 1)
        return out
    if dataclasses.is_dataclass(value):
        out = {"$type": type(value).__name__}
        for f in dataclasses.fields(value):
            out[f.name] = _summarise(getattr(value, f.name, None), depth + 1)
        return out
    return {"$type": type(value).__name__}


def _summarise(value: Any, depth: int) -> Any:
    """:func:`_summarise_generic`'s summary, through a table of handlers by exact type.

    Most blackboard values are of a few types (str, int, float, None, small arrays, lists
    of dataclasses, the candidate memory), so resolving the rule once per type instead of a
    chain of ``isinstance`` tests per value is most of the cost of a summary.
    """
    handler = _HANDLERS.get(type(value))
    if handler is None:
        handler = _handler_for(type(value))
    return handler(value, depth)


def _h_same(value: Any, depth: int) -> Any:
    return value


def _h_str(value: str, depth: int) -> Any:
    return value if len(value) <= MAX_STR else value[:MAX_STR] + "..."


def _h_float(value: float, depth: int) -> Any:
    return value if value - value == 0.0 else json_float(value)


def _h_float_like(value: Any, depth: int) -> Any:
    return json_float(float(value))


def _h_ndarray(value: np.ndarray, depth: int) -> Any:
    return array_summary(value)


def _h_generic_scalar(value: np.generic, depth: int) -> Any:
    return _summarise(value.item(), depth)


def _h_sequence(value: list | tuple, depth: int) -> Any:
    if depth >= MAX_DEPTH:
        return {"$type": type(value).__name__}
    return list_summary(value, depth)


def _h_dict(value: dict, depth: int) -> Any:
    if depth >= MAX_DEPTH:
        return {"$type": "dict"}
    if len(value) > MAX_KEYS:
        return _summarise_generic(value, depth)
    return {(k if type(k) is str else str(k)): _summarise(v, depth + 1) for k, v in value.items()}


class _DataclassHandler:
    """Summarises instances of one dataclass by its (cached) field names.

    The executive keeps its state in small dataclasses (``SpinBudget``, ``StallTracker``,
    ``RecoveryState``, ``Pursuit``, ``Frontier``, ``Detection``...) summarised on most
    ticks, so each class gets a summariser function made once from its field names (as
    :mod:`dataclasses` makes ``__init__``): it reads every field as a plain attribute and
    keeps the commonest values inline (finite floats, ints, bools, None are themselves);
    others go through :func:`_field_summary`. The result equals :func:`_summarise_generic`'s
    (tested); a field that is not set (``init=False`` without a default) takes the slow path.
    """

    __slots__ = ("names", "type_name", "fast", "fields")

    def __init__(self, cls: type):
        self.names = tuple(f.name for f in dataclasses.fields(cls))
        self.type_name = cls.__name__
        self.fast = _dataclass_summariser(self.type_name, self.names)
        #: ``fields(value)``: the tuple of the instance's field values (see :func:`scalar_fields`).
        if len(self.names) > 1:
            self.fields = operator.attrgetter(*self.names)
        elif self.names:
            one = operator.attrgetter(self.names[0])
            self.fields = lambda value: (one(value),)
        else:
            self.fields = lambda value: ()

    def __call__(self, value: Any, depth: int) -> Any:
        if depth >= MAX_DEPTH or "snapshot" in getattr(value, "__dict__", ()):
            return _summarise_generic(value, depth)
        try:
            return self.fast(value, depth + 1)
        except AttributeError:
            pass
        out: dict[str, Any] = {"$type": self.type_name}
        for name in self.names:
            out[name] = _summarise(getattr(value, name, None), depth + 1)
        return out


def content_token(value: Any) -> Any:
    """An immutable copy of a plain value's content, or None: the recorder's change test for
    a dataclass or dict that is the same object as last tick (the executive mutates its
    ``Pursuit``, ``RecoveryState``, counters... in place).

    Covered: dicts and the dataclasses :func:`summarise` handles by field names (instances
    without a ``snapshot`` attribute of their own), whose values are plain scalars (str,
    int, float, bool, None) or lists, tuples and dicts of them, nested, at most
    :data:`TOKEN_ITEMS` values in all. Equal tokens (``==``) mean equal summaries: a
    summary is a function of this content, and compares as the content does (``==``: 1 and
    1.0 are equal both ways; a NaN equals itself only as the same object, which can only
    make the recorder compare the summaries). None for anything else (arrays, objects,
    bigger contents), meaning "compare the summaries".
    """
    cls = type(value)
    budget = [TOKEN_ITEMS]
    if cls is dict:
        frozen = _frozen(value, budget)
        return None if frozen is _NOT_PLAIN else (dict, frozen)
    handler = _HANDLERS.get(cls)
    if type(handler) is not _DataclassHandler or "snapshot" in getattr(value, "__dict__", ()):
        return None
    try:
        values = handler.fields(value)
    except AttributeError:
        return None
    out = [cls]
    for k, v in zip(handler.names, values):
        t = type(v)
        if not (t is int or t is float or t is str or t is bool or v is None):
            v = _frozen(v, budget)
            if v is _NOT_PLAIN:
                return None
        out.append(k)
        out.append(v)
    return tuple(out)


#: At most this many values in a :func:`content_token` (beyond it, the summary is compared).
TOKEN_ITEMS = 64
_NOT_PLAIN = object()
_DICT = object()  # marks a frozen dict, so it never equals a frozen list of the same items


def _frozen(v: Any, budget: list) -> Any:
    """An immutable copy of a list, tuple or dict of plain scalars (nested), or _NOT_PLAIN."""
    t = type(v)
    if t is list or t is tuple:
        budget[0] -= len(v)
        if budget[0] < 0:
            return _NOT_PLAIN
        out = []
        for x in v:
            tx = type(x)
            if not (tx is int or tx is float or tx is str or tx is bool or x is None):
                x = _frozen(x, budget)
                if x is _NOT_PLAIN:
                    return _NOT_PLAIN
            out.append(x)
        return tuple(out)
    if t is dict:
        budget[0] -= 2 * len(v)
        if budget[0] < 0:
            return _NOT_PLAIN
        out = [_DICT]
        for k, x in v.items():
            tx = type(x)
            if type(k) is not str or not (tx is int or tx is float or tx is str or tx is bool or x is None):
                if type(k) is not str:
                    return _NOT_PLAIN
                x = _frozen(x, budget)
                if x is _NOT_PLAIN:
                    return _NOT_PLAIN
            out.append(k)
            out.append(x)
        return tuple(out)
    return _NOT_PLAIN


def _field_summary(v: Any, depth: int) -> Any:
    """A dataclass field's summary when it is not an int, bool, None or finite float."""
    t = type(v)
    if t is str:
        return v if len(v) <= MAX_STR else v[:MAX_STR] + "..."
    if t is np.ndarray and v.size <= SMALL_ARRAY:
        return capture_array(v)  # finished for small arrays: the values (or the head)
    if (t is tuple or t is list) and len(v) <= MAX_ITEMS and depth < MAX_DEPTH:
        out = []
        for x in v:  # a short list of plain numbers (a box, a cell) as list_summary makes it
            tx = type(x)
            if tx is int or tx is bool or x is None or (tx is float and x - x == 0.0):
                out.append(x)
            else:
                return _summarise(v, depth)
        return out
    return _summarise(v, depth)


def _dataclass_summariser(type_name: str, names: tuple[str, ...]) -> Any:
    """``f(value, depth) -> {"$type": type_name, name: summary, ...}`` for these field names."""
    body = ["def summary(value, d):"]
    for i, name in enumerate(names):
        v = f"v{i}"
        body.append(f"    {v} = value.{name}")
        body.append(f"    t = type({v})")
        body.append(f"    if not (t is int or t is bool or {v} is None or (t is float and {v} - {v} == 0.0)):")
        body.append(f"        {v} = field(v{i}, d)")
    items = "".join(f", {name!r}: v{i}" for i, name in enumerate(names))
    body.append(f"    return {{'$type': type_name{items}}}")
    namespace = {"field": _field_summary, "type_name": type_name}
    exec("\n".join(body), namespace)  # noqa: S102 - names are dataclass field names (identifiers)
    return namespace["summary"]


def _handler_for(cls: type) -> Any:
    """The handler of exact type ``cls`` (cached in :data:`_HANDLERS`)."""
    if cls in (bool, int, type(None)):
        handler = _h_same
    elif cls is str:
        handler = _h_str
    elif cls is float:
        handler = _h_float
    elif cls is np.ndarray:
        handler = _h_ndarray
    elif issubclass(cls, float) and not issubclass(cls, _SCALARS):
        handler = _h_float_like
    elif issubclass(cls, np.generic) and not issubclass(cls, (float, *_SCALARS, np.ndarray)):
        handler = _h_generic_scalar
    elif cls is list or cls is tuple:
        handler = _h_sequence
    elif cls is dict:
        handler = _h_dict
    elif (dataclasses.is_dataclass(cls) and not issubclass(cls, (type, *_SCALARS, float, list, tuple, dict,
                                                                 np.ndarray, np.generic))
          and getattr(cls, "snapshot", None) is None
          and cls.__getattribute__ is object.__getattribute__ and not hasattr(cls, "__getattr__")):
        handler = _DataclassHandler(cls)
    elif (not dataclasses.is_dataclass(cls) and _plain_attrs(cls)
          and not issubclass(cls, (*_SCALARS, float, list, tuple, dict, np.ndarray, np.generic))):
        handler = _OpaqueHandler(cls)
    elif (callable(getattr(cls, "snapshot", None))
          and not issubclass(cls, (type, *_SCALARS, float, np.ndarray, np.generic))):
        handler = _SnapshotHandler(cls)
    else:
        handler = _summarise_generic
    if len(_HANDLERS) < 4096:  # classes made on the fly must not grow the table forever
        _HANDLERS[cls] = handler
    return handler


_HANDLERS: dict[type, Any] = {}


def json_safe(value: Any, depth: int = 0) -> Any:
    """``value`` as plain JSON, without shortening (lists up to :data:`MAX_SAFE_ITEMS` items).

    For what an object's own ``snapshot()`` returns: numpy scalars become Python scalars,
    arrays and tuples lists, dict keys strings, non-finite floats strings; anything else
    is summarised by :func:`summarise`'s rules. Plain lists, dicts and scalars (what a
    ``snapshot()`` table is made of) take a fast path; the result is the same as
    :func:`_json_safe_generic`'s.
    """
    cls = type(value)
    if cls is str or cls is int or cls is bool or value is None:
        return value
    if cls is float:
        return value if value - value == 0.0 else json_float(value)
    if depth < MAX_DEPTH + 2:
        if cls is list or cls is tuple:
            if len(value) > MAX_SAFE_ITEMS:
                return list_summary(value, depth)
            out = []
            append = out.append
            for v in value:
                t = type(v)
                if t is str or t is int or t is bool or v is None or (t is float and v - v == 0.0):
                    append(v)
                elif t is list and depth + 1 < MAX_DEPTH + 2 and len(v) <= MAX_SAFE_ITEMS:
                    append(_plain_row(v, depth + 1))  # a table's row, without a call per row
                else:
                    append(json_safe(v, depth + 1))
            return out
        if cls is dict:
            return {(k if type(k) is str else str(k)): json_safe(v, depth + 1) for k, v in value.items()}
    return _json_safe_generic(value, depth)


def _plain_row(row: list, depth: int) -> list:
    """:func:`json_safe` of a list at ``depth`` (the caller checked its type, depth and length):
    a copy when every item is a plain scalar, else item by item."""
    for v in row:
        t = type(v)
        if not (t is str or t is int or t is bool or v is None or (t is float and v - v == 0.0)):
            return [json_safe(x, depth + 1) for x in row]
    return row.copy()


def _json_safe_generic(value: Any, depth: int = 0) -> Any:
    """:func:`json_safe` by ``isinstance`` tests, for any value (its slow path)."""
    if isinstance(value, _SCALARS):
        return value
    if isinstance(value, float):
        return json_float(float(value))
    if isinstance(value, np.generic):
        return json_safe(value.item(), depth)
    if depth >= MAX_DEPTH + 2:
        return {"$type": type(value).__name__}
    if isinstance(value, (list, tuple)):
        if len(value) > MAX_SAFE_ITEMS:
            return list_summary(value, depth)
        return [json_safe(v, depth + 1) for v in value]
    if isinstance(value, dict):
        return {str(k): json_safe(v, depth + 1) for k, v in value.items()}
    if isinstance(value, np.ndarray) and value.size <= MAX_SAFE_ITEMS and value.dtype.kind in "biuf":
        return _json_list(value.tolist())
    return _summarise(value, depth + 1)


def json_float(x: float) -> float | str:
    """A float as JSON allows it: finite floats unchanged, else ``"NaN"``/``"Infinity"``/``"-Infinity"``."""
    if math.isfinite(x):
        return x
    if x != x:
        return "NaN"
    return "Infinity" if x > 0 else "-Infinity"


def list_summary(items: list | tuple, depth: int = 0) -> Any:
    """A list: short ones item by item, long ones as ``{"$type": "list", "len", "head", "tail"}``."""
    if len(items) <= MAX_ITEMS:
        d = depth + 1
        out = []
        append = out.append
        for v in items:
            t = type(v)
            if t is int or t is bool or v is None or (t is float and v - v == 0.0):
                append(v)  # the commonest items, inline: their summary is themselves
            else:
                append(_summarise(v, d))
        return out
    return {
        "$type": "list",
        "len": len(items),
        "head": [_summarise(v, depth + 1) for v in items[:3]],
        "tail": [_summarise(v, depth + 1) for v in items[-2:]],
    }


class ArrayCapture:
    """An array's summary, captured now and computed later, many at once.

    :func:`capture_array` copies what the statistics need (the array's values, or its strided
    sample) so the array may change afterwards; :func:`finish_captures` then computes the
    statistics of many captures with a few vectorised numpy calls, grouped by dtype and
    length. The recorder captures at each tick and finishes at each flush: one numpy call per
    statistic per group instead of per array per tick. ``summary`` holds the result.
    """

    __slots__ = ("head", "data", "summary")

    def __init__(self, head: dict[str, Any], data: np.ndarray):
        self.head = head
        self.data = data
        self.summary: dict[str, Any] | None = None


def capture_array(arr: np.ndarray, force_sample: bool = False) -> Any:
    """A finished summary (small, empty or non-numeric arrays) or an :class:`ArrayCapture`."""
    dtype = arr.dtype
    kind = dtype.kind
    size = arr.size
    if size <= SMALL_ARRAY and not force_sample and kind in "biuf":
        values = arr.tolist()
        if kind != "f":
            return values  # ints and bools are always finite
        if type(values) is list and arr.ndim == 1:
            for v in values:
                if v - v != 0.0:
                    return _json_list(values)
            return values
        return _json_list(values)
    name = _DTYPE_NAMES.get(dtype)
    if name is None:
        name = _DTYPE_NAMES.setdefault(dtype, str(dtype))
    head: dict[str, Any] = {"$type": "ndarray", "shape": list(arr.shape), "dtype": name}
    if size == 0 or kind not in "biuf":
        return head
    if force_sample or size > SAMPLE_ABOVE:
        head["sampled"] = True
        data = arr.reshape(-1)[:: max(1, size // SAMPLE_SIZE)].copy()
    else:
        data = arr.ravel().copy() if arr.flags.c_contiguous else arr.reshape(-1)
        if data.base is arr:
            data = data.copy()
    if kind == "b":
        data = data.view(np.uint8)
    return ArrayCapture(head, data)


def finish_captures(captures: list[ArrayCapture]) -> None:
    """Compute the statistics of every capture (see :func:`array_summary`) into ``.summary``."""
    groups: dict[tuple[Any, int], list[ArrayCapture]] = {}
    for c in captures:
        if c.summary is None:
            groups.setdefault((c.data.dtype, c.data.size), []).append(c)
    for (dtype, n), members in groups.items():
        block = np.stack([c.data for c in members]) if len(members) > 1 else members[0].data[None, :]
        if dtype.kind == "f":
            finite = np.isfinite(block)
            counts = finite.sum(axis=1)
            if counts.min() < n:
                block = np.where(finite, block, np.nan)
                with np.errstate(all="ignore"), warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    lo, hi = np.nanmin(block, axis=1), np.nanmax(block, axis=1)
                    total = np.nansum(block, axis=1, dtype=np.float64)
            else:
                lo, hi = block.min(axis=1), block.max(axis=1)
                total = block.sum(axis=1, dtype=np.float64)
            los, his, totals, cnts = lo.tolist(), hi.tolist(), total.tolist(), counts.tolist()
            for c, a, b, t, k in zip(members, los, his, totals, cnts):
                out = dict(c.head)
                if k < n:
                    out["nonfinite"] = n - k
                if k:
                    out["min"] = _sig(a)
                    out["max"] = _sig(b)
                    out["mean"] = _sig(t / k)
                c.summary = out
        else:
            los = block.min(axis=1).tolist()
            his = block.max(axis=1).tolist()
            totals = block.sum(axis=1, dtype=np.float64).tolist()
            for c, a, b, t in zip(members, los, his, totals):
                out = dict(c.head)
                out["min"], out["max"], out["mean"] = a, b, _sig(t / n)
                c.summary = out
        for c in members:
            c.data = None  # free the copy


def _sig(x: float) -> float | str:
    """A float to 6 significant digits (JSON-safe)."""
    return float(f"{x:.6g}") if math.isfinite(x) else json_float(x)


def array_summary(arr: np.ndarray, force_sample: bool = False) -> Any:
    """An ndarray: small ones as lists, others as shape, dtype and statistics.

    Statistics (min, max, mean) are over the finite values, to 6 significant digits;
    ``nonfinite`` counts the NaN and infinite ones when there are any. Arrays over
    :data:`SAMPLE_ABOVE` elements (or with ``force_sample``) are measured on an evenly
    strided sample of about :data:`SAMPLE_SIZE` elements and say ``"sampled": true``.
    """
    captured = capture_array(arr, force_sample)
    if isinstance(captured, ArrayCapture):
        finish_captures([captured])
        return captured.summary
    return captured


_DTYPE_NAMES: dict[np.dtype, str] = {}


def _json_list(values: Any) -> Any:
    """Replace non-finite floats inside (nested) lists from ``ndarray.tolist()``."""
    if isinstance(values, list):
        return [_json_list(v) for v in values]
    if isinstance(values, float):
        return json_float(values)
    return values


def fingerprint(value: Any, key: str | None = None) -> Any:
    """A cheap token that changes when a value that is the same object changes in place.

    For arrays: shape, dtype and a CRC-32 of the bytes (of a strided sample above
    :data:`EXACT_FINGERPRINT_BYTES`, so an in-place edit of a huge array between sample
    points goes unseen; write a new array to be sure it is recorded); arrays of at most
    :data:`SMALL_ARRAY` elements get None (their summary is their values, compared exactly).
    Keys in :data:`SUMMARY_ONLY` are images replaced every step: their token is constant, so
    only a new object counts as a change. For a list: its length and the identities of its
    first and last items (an append, a pop or a replaced end item is seen; an item edited in
    place is not). For an object with an integer ``snapshot_revision`` attribute (a counter
    its mutating methods increment), that counter: while it stays the same, ``snapshot()``
    is not called again. For an object with a hashable ``revision`` attribute, that attribute.
    For anything else, None, meaning "compare the summaries".
    """
    cls = type(value)
    if cls is list:
        return ("list", len(value), id(value[0]), id(value[-1])) if value else ("list", 0)
    if cls is np.ndarray:
        if key is not None and key in SUMMARY_ONLY:
            return ("image",)
        if value.size <= SMALL_ARRAY or value.dtype.hasobject:
            return None
        data = value
        if value.nbytes > EXACT_FINGERPRINT_BYTES:
            flat = value.reshape(-1)
            data = flat[:: max(1, flat.size // (4 * SAMPLE_SIZE))]
        if not data.flags.c_contiguous:
            data = np.ascontiguousarray(data)
        return (value.shape, value.dtype.str, zlib.crc32(data.view(np.uint8).reshape(-1)))
    if cls in _PLAIN:
        return None
    revision = instance_attr(value, "snapshot_revision")
    if type(revision) is int:
        return ("snapshot_revision", revision)
    revision = instance_attr(value, "revision")
    if revision is not None:
        try:
            hash(revision)
        except TypeError:
            return None
        return ("revision", revision)
    return None


_PLAIN = frozenset({dict, tuple, str, int, float, bool, type(None)})


#: The attribute names the recorder asks objects for (see :func:`instance_attr`).
PROTOCOL_ATTRS = ("snapshot", "snapshot_revision", "revision")
_PLAIN_ATTRS: dict[type, bool] = {}


def _plain_attrs(cls: type) -> bool:
    """True if ``cls`` defines none of :data:`PROTOCOL_ATTRS` and no attribute hooks, so
    its instances can only have them in their ``__dict__`` (cached per class)."""
    plain = _PLAIN_ATTRS.get(cls)
    if plain is None:
        plain = (not any(hasattr(cls, name) for name in PROTOCOL_ATTRS)
                 and not hasattr(cls, "__getattr__")
                 and cls.__getattribute__ is object.__getattribute__
                 and not issubclass(cls, type))
        if len(_PLAIN_ATTRS) < 4096:
            _PLAIN_ATTRS[cls] = plain
    return plain


def instance_attr(value: Any, name: str) -> Any:
    """``getattr(value, name, None)`` for a name of :data:`PROTOCOL_ATTRS`, without the cost
    of a failed lookup (an AttributeError raised and caught) for classes that do not define
    it: most blackboard objects have none of these attributes, and are asked every tick."""
    cls = type(value)
    if _plain_attrs(cls):
        d = getattr(value, "__dict__", None)
        return None if d is None else d.get(name)
    return getattr(value, name, None)


class _OpaqueHandler:
    """Summarises instances of a class the rules can only name (``{"$type": name}``)."""

    __slots__ = ("type_name",)

    def __init__(self, cls: type):
        self.type_name = cls.__name__

    def __call__(self, value: Any, depth: int) -> Any:
        d = getattr(value, "__dict__", None)
        if d is not None and "snapshot" in d:
            return _summarise_generic(value, depth)
        return {"$type": self.type_name}


class _SnapshotHandler:
    """Summarises instances of a class with a ``snapshot()`` method (the candidate memory):
    :func:`_summarise_generic`'s rule for them, without its chain of ``isinstance`` tests."""

    __slots__ = ("type_name",)

    def __init__(self, cls: type):
        self.type_name = cls.__name__

    def __call__(self, value: Any, depth: int) -> Any:
        if depth >= MAX_DEPTH:
            return {"$type": self.type_name}
        snap = getattr(value, "snapshot", None)
        if not callable(snap):  # an instance attribute hides the method
            return _summarise_generic(value, depth)
        try:
            return {"$type": self.type_name, "snapshot": json_safe(snap())}
        except Exception as exc:  # noqa: BLE001 - a broken snapshot() must not stop an episode
            return {"$type": self.type_name, "error": f"snapshot() raised {type(exc).__name__}: {exc}"[:MAX_STR]}
