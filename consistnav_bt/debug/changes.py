"""Change detection: has a blackboard value that is the same object as last tick changed?

The executive mutates its state in place (the ``Pursuit``, the counters, the candidate
memory), so "the same object" says nothing; summarising every value every tick to compare
summaries is what a recording must not do. Two cheap tests come first:

- :func:`content_token`: an immutable copy of a plain value's content (a dict, or a
  dataclass of plain fields), compared with ``==``; equal tokens mean equal summaries;
- :func:`fingerprint`: for arrays a CRC of the bytes (or of a sample), for lists the length
  and the ends, for objects their ``snapshot_revision`` or ``revision`` counter.

None from either means "compare the summaries" (:mod:`consistnav_bt.debug.summary`).
"""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

from consistnav_bt.debug.summary import (_HANDLERS, SAMPLE_SIZE, SMALL_ARRAY, SUMMARY_ONLY,
                                         _DataclassHandler, instance_attr)

#: Same-object arrays up to this many bytes are compared by a CRC of all their bytes.
EXACT_FINGERPRINT_BYTES = 131_072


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


