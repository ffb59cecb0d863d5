"""Groot2's log files (BT.CPP's FileLogger2 ``.btlog``), from tick snapshots.

``consistnav-bt export-log SNAPSHOT -o episode.btlog`` writes an episode's snapshot
(``docs/snapshots.md``) in the format Groot2's replay opens. The layout, as BT.CPP 4.8.2's
``FileLogger2`` writes it (all integers little-endian):

=====================  =======================================================================
bytes                  content
=====================  =======================================================================
18                     ``BTCPP4-FileLogger2``
1                      the protocol version, 1
4                      ``N``, the length of the XML (int32)
N                      the tree as ``WriteTreeToXML(tree, true, true)`` writes it: every
                       subtree instance with ``_fullpath``, every node with ``_uid``, and the
                       ``<TreeNodesModel>`` of every model (BT.CPP's built-ins and ours)
8                      the start time, microseconds since the epoch (int64)
9 each                 one transition: microseconds since the start (6 bytes), the node's
                       uid (uint16), its new status (uint8: 0 IDLE, 1 RUNNING, 2 SUCCESS,
                       3 FAILURE, 4 SKIPPED)
=====================  =======================================================================

The snapshot's tree is compiled again from the tree files its header carries, exported
(:mod:`~consistnav_bt.interop.btcpp_export`) and instantiated as BT.CPP would
(:mod:`~consistnav_bt.interop.runtime`); each tick's py_trees statuses become BT.CPP's
transitions. Tick ``k`` is stamped ``k * tick_us`` after the start (plus one microsecond per
transition within the tick), so Groot2's timeline shows one step per ``tick_us``.

``tests/test_interop_btlog.py`` checks that the file equals in layout, and in its transitions,
what behaviortreepy's ``FileLogger`` writes for the same tree driven through the same statuses.
"""

from __future__ import annotations

import os
import struct
import tempfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Iterable

from consistnav_bt.debug import format as fmt
from consistnav_bt.debug.reader import Snapshot, SnapshotError, read_snapshot
from consistnav_bt.engine.tree.diagnostics import TreeError
from consistnav_bt.engine.tree.registry import Registry, load_registry
from consistnav_bt.interop.btcpp_export import export_tree, tree_nodes
from consistnav_bt.interop.runtime import Instance, Transitions, View
from consistnav_bt.tree import compile_file

MAGIC = b"BTCPP4-FileLogger2"
VERSION = 1
#: Default time between two ticks in the log (100 ms).
TICK_US = 100_000


@dataclass
class BtLog:
    """A read ``.btlog``: the tree's XML, the start time and the transitions."""

    xml: str
    start_us: int
    transitions: list[tuple[int, int, int]]      # (microseconds since start, uid, status)


def encode(xml: str, start_us: int, transitions: Iterable[tuple[int, int, int]]) -> bytes:
    """A ``.btlog`` file's bytes (see the module docstring)."""
    raw = xml.encode("utf-8")
    out = [MAGIC, bytes([VERSION]), struct.pack("<i", len(raw)), raw, struct.pack("<q", start_us)]
    for t, uid, status in transitions:
        out.append(int(t).to_bytes(6, "little") + struct.pack("<HB", uid, status))
    return b"".join(out)


def decode(data: bytes) -> BtLog:
    """Read a ``.btlog``; raises ValueError for bytes that are not one."""
    if not data.startswith(MAGIC) or len(data) < len(MAGIC) + 13:
        raise ValueError("not a BTCPP4-FileLogger2 file")
    pos = len(MAGIC)
    if data[pos] != VERSION:
        raise ValueError(f"FileLogger2 version {data[pos]} (this reads {VERSION})")
    (n,) = struct.unpack_from("<i", data, pos + 1)
    pos += 5
    xml = data[pos:pos + n].decode("utf-8")
    pos += n
    (start,) = struct.unpack_from("<q", data, pos)
    pos += 8
    body = data[pos:]
    if len(body) % 9:
        raise ValueError(f"{len(body) % 9} bytes after the last whole transition")
    trans = [(int.from_bytes(body[i:i + 6], "little"), *struct.unpack_from("<HB", body, i + 6))
             for i in range(0, len(body), 9)]
    return BtLog(xml, start, trans)


def from_snapshot(snapshot: Snapshot, registry: Registry | None = None, *, tick_us: int = TICK_US,
                  start_us: int | None = None) -> bytes:
    """The ``.btlog`` of a read snapshot (its tree compiled again with ``registry``)."""
    registry = registry if registry is not None else load_registry()
    ct = recompile(snapshot, registry)
    instance = Instance(export_tree(ct, registry))
    transitions = Transitions(instance)
    nodes = tree_nodes(ct.root)
    if start_us is None:
        start_us = _start_time(snapshot, tick_us)
    out: list[tuple[int, int, int]] = []
    before: dict = {}
    for tick in snapshot.ticks:
        now = {nodes[i]: c for i, c in enumerate(tick.status) if c != fmt.NOT_TICKED}
        for j, (uid, status) in enumerate(transitions.tick(instance.statuses(View(now, before)))):
            out.append((tick.index * tick_us + j, uid, status))
        before = now
    return encode(instance.xml(), start_us, out)


def _start_time(snapshot: Snapshot, tick_us: int) -> int:
    """When the episode started: the file's last write (its end) less the ticks it holds."""
    try:
        end = int(os.stat(snapshot.path).st_mtime * 1_000_000)
    except OSError:
        return 0
    return max(0, end - len(snapshot.ticks) * tick_us)


def recompile(snapshot: Snapshot, registry: Registry):
    """The snapshot's tree, compiled from the tree files stored in its header.

    The files are written to a scratch folder at their recorded paths (so subtree paths
    still resolve) and the first one, the root file, is compiled. Raises
    :class:`~consistnav_bt.debug.reader.SnapshotError` when that fails or gives another
    tree than the header's (another version of a leaf, a --set that changed it).
    """
    sources = snapshot.sources
    if not sources:
        raise SnapshotError(snapshot.path, "the snapshot holds no tree files, so its tree cannot "
                                           "be exported; record it with a compiled tree", code="snapshot-tree")
    with tempfile.TemporaryDirectory(prefix="consistnav-btlog-") as tmp:
        depth = max(sum(1 for part in PurePosixPath(p).parts if part == "..") for p in sources)
        base = Path(tmp).joinpath(*(["d"] * (depth + 1)))
        first = None
        for shown, text in sources.items():
            rel = PurePosixPath(shown)
            rel = PurePosixPath(*rel.parts[1:]) if rel.is_absolute() else rel
            target = (base / rel).resolve()
            if not str(target).startswith(str(Path(tmp).resolve())):
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(text, encoding="utf-8")
            first = first or target
        try:
            ct = compile_file(first, registry=registry, check_state_graph=False)
        except TreeError as exc:
            why = exc.diagnostics[0].message if exc.diagnostics else "it has errors"
            raise SnapshotError(snapshot.path, f"the tree stored in the snapshot does not compile "
                                               f"here ({why}); export-log needs the leaves it was "
                                               f"recorded with (the same --home)",
                                code="snapshot-tree") from None
    ours = [(n["name"], n["type"], n["children"]) for n in fmt.tree_structure(ct.root)]
    theirs = [(n.name, n.type, list(n.children)) for n in snapshot.nodes]
    if ours != theirs:
        at = next((i for i, (a, b) in enumerate(zip(ours, theirs)) if a != b), min(len(ours), len(theirs)))
        raise SnapshotError(snapshot.path, f"the tree files in the snapshot compile to another tree than "
                                           f"the one recorded (node {at} differs); was it recorded "
                                           f"with other leaves or --set values?", code="snapshot-tree")
    return ct


def export_log(path: str | os.PathLike, registry: Registry | None = None, *,
               tick_us: int = TICK_US, on_warning=None) -> bytes:
    """Read the snapshot at ``path`` and return its ``.btlog`` bytes."""
    return from_snapshot(read_snapshot(path, on_warning=on_warning), registry, tick_us=tick_us)
