"""JSON safety: what an object's own ``snapshot()`` returns, as plain JSON.

A snapshot line is JSON; numpy scalars, tuples, non-string keys and non-finite floats are
not. :func:`json_safe` turns such a value into plain JSON without shortening it (an
object's ``snapshot()`` chose what is worth keeping), lists up to :data:`MAX_SAFE_ITEMS`
items; anything that is no plain container or scalar is summarised by
:func:`consistnav_bt.debug.summary.summarise`'s rules. :func:`json_float` is the one
spelling of NaN and the infinities (``"NaN"``, ``"Infinity"``, ``"-Infinity"``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: At most this many items of a list in a snapshot() table (json_safe).
MAX_SAFE_ITEMS = 256


def json_safe(value: Any, depth: int = 0) -> Any:
    """``value`` as plain JSON, without shortening (lists up to :data:`MAX_SAFE_ITEMS` items).

    For what an object's own ``snapshot()`` returns: numpy scalars become Python scalars,
    arrays and tuples lists, dict keys strings, non-finite floats strings; anything else
    is summarised by :func:`~consistnav_bt.debug.summary.summarise`'s rules. Plain lists,
    dicts and scalars (what a ``snapshot()`` table is made of) take a fast path
    (``tests/test_snapshots.py`` checks it against the rules written by ``isinstance`` tests).
    """
    cls = type(value)
    if cls is str or cls is int or cls is bool or value is None:
        return value
    if cls is float:
        return value if value - value == 0.0 else json_float(value)
    if depth < summary.MAX_DEPTH + 2:
        if cls is list or cls is tuple:
            if len(value) > MAX_SAFE_ITEMS:
                return summary.list_summary(value, depth)
            out = []
            append = out.append
            for v in value:
                t = type(v)
                if t is str or t is int or t is bool or v is None or (t is float and v - v == 0.0):
                    append(v)
                elif t is list and depth + 1 < summary.MAX_DEPTH + 2 and len(v) <= MAX_SAFE_ITEMS:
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
    """:func:`json_safe`'s slow path: subclasses, numpy scalars, small arrays, deep values."""
    if isinstance(value, (bool, int, str, type(None))):
        return value
    if isinstance(value, float):
        return json_float(float(value))
    if isinstance(value, np.generic):
        return json_safe(value.item(), depth)
    if depth >= summary.MAX_DEPTH + 2:
        return {"$type": type(value).__name__}
    if isinstance(value, (list, tuple)):
        if len(value) > MAX_SAFE_ITEMS:
            return summary.list_summary(value, depth)
        return [json_safe(v, depth + 1) for v in value]
    if isinstance(value, dict):
        return {str(k): json_safe(v, depth + 1) for k, v in value.items()}
    if isinstance(value, np.ndarray) and value.size <= MAX_SAFE_ITEMS and value.dtype.kind in "biuf":
        return _json_list(value.tolist())
    return summary._summarise(value, depth + 1)


def json_float(x: float) -> float | str:
    """A float as JSON allows it: finite floats unchanged, else ``"NaN"``/``"Infinity"``/``"-Infinity"``."""
    if math.isfinite(x):
        return x
    if x != x:
        return "NaN"
    return "Infinity" if x > 0 else "-Infinity"


def _json_list(values: Any) -> Any:
    """Replace non-finite floats inside (nested) lists from ``ndarray.tolist()``."""
    if isinstance(values, list):
        return [_json_list(v) for v in values]
    if isinstance(values, float):
        return json_float(values)
    return values


# summary builds on json_safe and json_safe falls back on summary's rules: imported last, so
# importing either module first works
from consistnav_bt.debug import summary  # noqa: E402
