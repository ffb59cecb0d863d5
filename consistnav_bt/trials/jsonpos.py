"""Where things are in a JSON text: positions for one-line diagnostics on run files.

The run folder's files are JSON (``run.json``) and JSON Lines (``episodes.jsonl``). When a
value in them is wrong, the diagnostic names the line and the column of that value, as the
tree and suite diagnostics do::

    >>> text = '{"episode_id": "a", "success": "yes"}'
    >>> offsets = top_level_offsets(text)
    >>> offsets["success"]
    31
    >>> line_col(text, offsets["success"])
    (1, 32)

:func:`top_level_offsets` walks the top-level object with the standard library's own
scanner (so it agrees with :func:`json.loads` about where each value starts) and never
raises: on text that is not a JSON object it returns what it found so far.
:func:`decode_error_place` turns a :class:`json.JSONDecodeError` into ``(line, col)``.
"""

from __future__ import annotations

import json
from json.decoder import scanstring

_WS = " \t\n\r"
_DECODER = json.JSONDecoder()


def _skip(text: str, i: int) -> int:
    while i < len(text) and text[i] in _WS:
        i += 1
    return i


def top_level_offsets(text: str) -> dict[str, int]:
    """``{key: offset of its value}`` for the top-level object of ``text`` (0-based)."""
    out: dict[str, int] = {}
    i = _skip(text, 0)
    if i >= len(text) or text[i] != "{":
        return out
    i = _skip(text, i + 1)
    try:
        while i < len(text) and text[i] == '"':
            key, i = scanstring(text, i + 1)
            i = _skip(text, i)
            if i >= len(text) or text[i] != ":":
                return out
            i = _skip(text, i + 1)
            out.setdefault(key, i)
            _, i = _DECODER.raw_decode(text, i)
            i = _skip(text, i)
            if i < len(text) and text[i] == ",":
                i = _skip(text, i + 1)
                continue
            break
    except (ValueError, IndexError):
        pass
    return out


def line_col(text: str, offset: int) -> tuple[int, int]:
    """1-based ``(line, column)`` of the character at ``offset`` in ``text``."""
    offset = max(0, min(offset, len(text)))
    line = text.count("\n", 0, offset) + 1
    col = offset - (text.rfind("\n", 0, offset) + 1) + 1
    return line, col


def decode_error_place(exc: json.JSONDecodeError) -> tuple[int, int]:
    """``(line, col)`` of a JSON syntax error, 1-based, as the decoder reports it."""
    return exc.lineno, exc.colno
