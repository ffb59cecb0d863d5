"""MessagePack exactly as BT.CPP's JSON library (nlohmann::json ``to_msgpack``) writes it.

Groot2's blackboard reply (``B``) is the MessagePack of a JSON object. nlohmann writes the
smallest encoding of each value: non-negative integers as positive fixint / uint8..64,
negative ones as negative fixint / int8..64, a float as float32 when that holds it exactly
(``0.5``) and float64 otherwise (``0.1``), and object keys sorted (its objects are
``std::map``). :func:`packb` does the same, so our replies are byte-comparable with BT.CPP's.

>>> packb({"b": 0.5, "a": [1, -1, "x"]}).hex()
'82a1619301ffa178a162ca3f000000'
"""

from __future__ import annotations

import math
import struct
from typing import Any


def packb(value: Any) -> bytes:
    """The MessagePack bytes of a JSON-like value (dict keys are turned into strings)."""
    out = bytearray()
    _pack(value, out)
    return bytes(out)


def _pack(v: Any, out: bytearray) -> None:
    if v is None:
        out.append(0xC0)
    elif v is True:
        out.append(0xC3)
    elif v is False:
        out.append(0xC2)
    elif isinstance(v, int):
        _int(v, out)
    elif isinstance(v, float):
        if math.isfinite(v) and abs(v) <= 3.4028234663852886e38 and \
                struct.unpack("<f", struct.pack("<f", v))[0] == v:
            out += b"\xca" + struct.pack(">f", v)
        else:
            out += b"\xcb" + struct.pack(">d", v)
    elif isinstance(v, str):
        raw = v.encode("utf-8")
        n = len(raw)
        if n < 32:
            out.append(0xA0 | n)
        elif n < 0x100:
            out += b"\xd9" + bytes([n])
        elif n < 0x10000:
            out += b"\xda" + struct.pack(">H", n)
        else:
            out += b"\xdb" + struct.pack(">I", n)
        out += raw
    elif isinstance(v, (list, tuple)):
        _header(len(v), 0x90, b"\xdc", b"\xdd", out)
        for item in v:
            _pack(item, out)
    elif isinstance(v, dict):
        items = sorted((str(k), x) for k, x in v.items())
        _header(len(items), 0x80, b"\xde", b"\xdf", out)
        for k, x in items:
            _pack(k, out)
            _pack(x, out)
    else:
        _pack(str(v), out)


def _header(n: int, fix: int, b16: bytes, b32: bytes, out: bytearray) -> None:
    if n < 16:
        out.append(fix | n)
    elif n < 0x10000:
        out += b16 + struct.pack(">H", n)
    else:
        out += b32 + struct.pack(">I", n)


def _int(v: int, out: bytearray) -> None:
    if v >= 0:
        if v < 0x80:
            out.append(v)
        elif v < 0x100:
            out += b"\xcc" + bytes([v])
        elif v < 0x10000:
            out += b"\xcd" + struct.pack(">H", v)
        elif v < 0x100000000:
            out += b"\xce" + struct.pack(">I", v)
        else:
            out += b"\xcf" + struct.pack(">Q", v & 0xFFFFFFFFFFFFFFFF)
    elif v >= -32:
        out += struct.pack(">b", v)
    elif v >= -0x80:
        out += b"\xd0" + struct.pack(">b", v)
    elif v >= -0x8000:
        out += b"\xd1" + struct.pack(">h", v)
    elif v >= -0x80000000:
        out += b"\xd2" + struct.pack(">i", v)
    else:
        out += b"\xd3" + struct.pack(">q", v)
