"""How a snapshot's lines are encoded: one JSON encoder for the recorder's file and the tick feed.

A snapshot line (the header, a tick, the end) is a dict of summaries
(:mod:`~consistnav_bt.debug.summary`): plain JSON by construction (str keys, no NaN:
non-finite floats are strings). :func:`line` encodes one, :func:`lines` many, with one
msgspec encoder (compact, UTF-8, keys in insertion order), so the lines decode to exactly
what ``json.dumps`` would have written; only the spelling of some floats differs (``1e16``
for ``1e+16``, ``1.5e-7`` for ``1.5e-07``, ``0.00001`` for ``1e-05``), the same numbers to
any JSON reader. :func:`gzip_member` compresses a block of lines as one gzip member (a gzip
file may hold many; the recorder appends one per flush).

The recorder (:mod:`~consistnav_bt.debug.recorder`) writes its file with these, and the
tick feed (:mod:`consistnav_bt.trials.feed`) sends the same lines to the trial's parent.
"""

from __future__ import annotations

import zlib
from typing import Any

import msgspec


def _enc_hook(obj: Any) -> Any:
    """What msgspec cannot encode by itself: subclasses of str, int and float (a user's
    ``class Label(str)``, an ``int`` subclass), written as the standard library's ``json``
    writes them (their plain value); anything else is a TypeError, as with ``json``."""
    if isinstance(obj, str):
        return str.__str__(obj)
    if isinstance(obj, int):
        return int.__int__(obj)
    if isinstance(obj, float):
        x = float.__float__(obj)
        if x - x != 0.0:  # as json's allow_nan=False (summaries spell these as strings)
            raise ValueError("Out of range float values are not JSON compliant")
        return x
    raise TypeError(f"Object of type {type(obj).__name__} is not JSON serializable")


#: The one encoder for every line (see the module docstring).
ENCODER = msgspec.json.Encoder(enc_hook=_enc_hook)


def encode(obj: Any) -> bytes:
    """``obj`` as compact JSON, without a newline."""
    return ENCODER.encode(obj)


def line(obj: dict[str, Any]) -> bytes:
    """One line: ``obj`` as JSON and a newline."""
    return ENCODER.encode(obj) + b"\n"


def lines(objs: list[dict[str, Any]]) -> bytes:
    """Many lines at once, each ending in a newline."""
    if not objs:
        return b""
    return ENCODER.encode_lines(objs)


def gzip_member(data: bytes, level: int) -> bytes:
    """``data`` as one complete gzip member at compression ``level``."""
    comp = zlib.compressobj(level, zlib.DEFLATED, 31)
    return comp.compress(data) + comp.flush()
