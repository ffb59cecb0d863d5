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

The change tests the recorder runs before summarising (is this value, the same object as
last tick, changed in place?) are :mod:`consistnav_bt.debug.changes`; making an object's own
``snapshot()`` table JSON-safe is :mod:`consistnav_bt.debug.jsonsafe`.
"""

from __future__ import annotations

import dataclasses
import math
import operator
import warnings
from typing import Any

import numpy as np

from consistnav_bt.debug.jsonsafe import _json_list, json_float, json_safe

#: Arrays with at most this many elements are written as plain lists of values.
SMALL_ARRAY = 16
#: Arrays with more elements than this are measured on a strided sample.
SAMPLE_ABOVE = 16_384
#: About how many elements a sampled array's statistics are computed from.
SAMPLE_SIZE = 1_024
#: Keys whose values are big images: always sampled, never listed, compared by identity.
SUMMARY_ONLY: frozenset[str] = frozenset({"/obs/rgb", "/obs/depth", "/obs/seg"})
#: Lists and tuples longer than this are written as length, head and tail.
MAX_ITEMS = 8
#: Dicts keep their first this-many keys.
MAX_KEYS = 32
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


def _structured(value: Any, depth: int) -> Any:
    """The rules of the module docstring for a value that is no scalar, no float, no array
    and no numpy scalar: what the table's per-class handlers fall back to for what they do
    not cover (values deeper than :data:`MAX_DEPTH`, a ``snapshot`` set on the instance, a
    subclass of list or dict, a dataclass *class*, anything else)."""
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
        return _dict_summary(value, depth)
    if dataclasses.is_dataclass(value):
        out = {"$type": type(value).__name__}
        for f in dataclasses.fields(value):
            out[f.name] = _summarise(getattr(value, f.name, None), depth + 1)
        return out
    return {"$type": type(value).__name__}


def _summarise(value: Any, depth: int) -> Any:
    """The summary of ``value`` at ``depth``, through a table of handlers by exact type.

    Most blackboard values are of a few types (str, int, float, None, small arrays, lists
    of dataclasses, the candidate memory), so the rule is resolved once per type
    (:func:`_handler_for`) instead of by a chain of ``isinstance`` tests per value; that is
    most of the cost of a summary. ``tests/test_snapshots.py`` keeps the rules written as
    that chain, and checks the table against it on special and random values.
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
        return _dict_summary(value, depth)
    return {(k if type(k) is str else str(k)): _summarise(v, depth + 1) for k, v in value.items()}


def _dict_summary(value: dict, depth: int) -> dict[str, Any]:
    """A dict's rule in full: the first :data:`MAX_KEYS` keys (as strings), then ``$more``."""
    out: dict[str, Any] = {}
    for i, (k, v) in enumerate(value.items()):
        if i == MAX_KEYS:
            out["$more"] = len(value) - MAX_KEYS
            break
        out[str(k)] = _summarise(v, depth + 1)
    return out


class _DataclassHandler:
    """Summarises instances of one dataclass by its (cached) field names.

    The executive keeps its state in small dataclasses (``SpinBudget``, ``StallTracker``,
    ``RecoveryState``, ``Pursuit``, ``Frontier``, ``Detection``...) summarised on most
    ticks, so each class gets a summariser function made once from its field names (as
    :mod:`dataclasses` makes ``__init__``): it reads every field as a plain attribute and
    keeps the commonest values inline (finite floats, ints, bools, None are themselves);
    others go through :func:`_field_summary`. The result equals the rules' (tested); a field that is not set (``init=False`` without a default) takes the slow path.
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
            return _structured(value, depth)
        try:
            return self.fast(value, depth + 1)
        except AttributeError:
            pass
        out: dict[str, Any] = {"$type": self.type_name}
        for name in self.names:
            out[name] = _summarise(getattr(value, name, None), depth + 1)
        return out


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
    elif issubclass(cls, str):
        handler = _h_str          # a str subclass: cut like a str
    elif issubclass(cls, (int, type(None))):
        handler = _h_same         # an int subclass (IntEnum): itself
    elif issubclass(cls, np.ndarray):
        handler = _h_ndarray
    else:
        handler = _structured
    if len(_HANDLERS) < 4096:  # classes made on the fly must not grow the table forever
        _HANDLERS[cls] = handler
    return handler


_HANDLERS: dict[type, Any] = {}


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
            return _structured(value, depth)
        return {"$type": self.type_name}


class _SnapshotHandler:
    """Summarises instances of a class with a ``snapshot()`` method (the candidate memory):
    the snapshot rule, resolved once for the class."""

    __slots__ = ("type_name",)

    def __init__(self, cls: type):
        self.type_name = cls.__name__

    def __call__(self, value: Any, depth: int) -> Any:
        if depth >= MAX_DEPTH:
            return {"$type": self.type_name}
        snap = getattr(value, "snapshot", None)
        if not callable(snap):  # an instance attribute hides the method
            return _structured(value, depth)
        try:
            return {"$type": self.type_name, "snapshot": json_safe(snap())}
        except Exception as exc:  # noqa: BLE001 - a broken snapshot() must not stop an episode
            return {"$type": self.type_name, "error": f"snapshot() raised {type(exc).__name__}: {exc}"[:MAX_STR]}
