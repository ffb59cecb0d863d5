"""The snapshot reader: a snapshot file back as a header, the tree's nodes and its ticks.

:func:`read_snapshot` never raises anything but :class:`SnapshotError` (an
:class:`~consistnav_bt.errors.InputError`, so the command line prints it as one line):

* a file that is not a snapshot at all (missing, empty, not gzip, no snapshot header, an
  unknown format version, cut inside its header) raises with a one-line message naming the
  file and what is wrong;
* a file that is damaged after its header (cut at any byte, garbage appended, corrupt gzip
  data, a line that is not a tick, no end line because the recorder was killed) is read up
  to its last whole tick, and :attr:`Snapshot.warning` holds exactly one line saying what
  was wrong and how many ticks were read. Reading stops at the first problem.

Gzip members are decompressed one by one with :mod:`zlib`, so everything before the damage
is kept (the standard :mod:`gzip` module raises and drops the partial member). A snapshot
that was gunzipped (plain JSON Lines) reads too.
"""

from __future__ import annotations

import json
import os
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from consistnav_bt.debug import format as fmt
from consistnav_bt.errors import InputError

_GZIP_MAGIC = b"\x1f\x8b"
_CHUNK = 4096
#: A key's value at a tick before the key was ever written.
MISSING = object()


class SnapshotError(InputError):
    """A file that cannot be read as a snapshot: ``FILE[:LINE]: error[CODE]: message``.

    ``line`` is the line of the (decompressed) JSON Lines text the problem is on: 1 for the
    header; none for a file that cannot be opened at all.
    """

    def __init__(self, file: str | os.PathLike, message: str, code: str = "not-a-snapshot",
                 line: int | None = 1):
        super().__init__(message, file=str(file), line=line, code=code)


@dataclass(frozen=True)
class Node:
    """One node of the recorded tree (an entry of the header's ``tree.nodes``)."""

    id: int
    name: str
    type: str
    cls: str
    kind: str
    source: tuple[str, int, int] | None
    children: tuple[int, ...]
    #: Version 2: the leaf's params (summaries) and the blackboard keys its class declares.
    params: dict[str, Any] | None = None
    reads: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Tick:
    """One recorded tick.

    ``status`` has one character per node id (see :data:`consistnav_bt.debug.format.STATUS_CODES`,
    ``.`` for a node that did not run); ``changed`` maps each key that changed at this tick
    to its summary; ``removed`` lists keys that disappeared.
    """

    index: int
    step: Any
    state: Any
    action: Any
    status: str
    changed: dict[str, Any]
    removed: tuple[str, ...] = ()
    #: Version 2 at the frames level: what the viewer draws (:mod:`consistnav_bt.debug.frames`).
    view: dict[str, Any] | None = None

    def status_of(self, node_id: int) -> str:
        """``SUCCESS``, ``FAILURE``, ``RUNNING``, ``INVALID`` or ``NOT_TICKED``."""
        return fmt.STATUS_NAMES[self.status[node_id]]

    def ran(self, node_id: int) -> bool:
        return self.status[node_id] != fmt.NOT_TICKED

    def to_line(self) -> dict[str, Any]:
        """The tick as the recorder wrote it (``SnapshotRecorder.record``'s return value)."""
        line = {"tick": self.index, "step": self.step, "state": self.state, "action": self.action,
                "status": self.status, "changed": self.changed}
        if self.removed:
            line["removed"] = list(self.removed)
        if self.view is not None:
            line["view"] = self.view
        return line


@dataclass
class Snapshot:
    """A read snapshot: ``header``, ``nodes`` (by id), ``ticks`` and at most one ``warning``."""

    path: str
    header: dict[str, Any]
    nodes: list[Node]
    ticks: list[Tick]
    end: dict[str, Any] | None = None
    warning: str | None = None
    _names: dict[str, list[int]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        for node in self.nodes:
            self._names.setdefault(node.name, []).append(node.id)

    def __iter__(self) -> Iterator[Tick]:
        return iter(self.ticks)

    def __len__(self) -> int:
        return len(self.ticks)

    @property
    def meta(self) -> dict[str, Any]:
        return self.header.get("meta") or {}

    @property
    def version(self) -> int:
        return int(self.header.get("version", 1))

    @property
    def recording(self) -> dict[str, Any]:
        """Version 2's ``recording`` object (``{"frames": false}`` for version 1)."""
        rec = self.header.get("recording")
        return rec if isinstance(rec, dict) else {"frames": False}

    @property
    def sources(self) -> dict[str, str]:
        return self.header.get("sources") or {}

    @property
    def tree_name(self) -> str:
        return str(self.header["tree"].get("name") or self.nodes[0].name)

    @property
    def complete(self) -> bool:
        """True when the file ended with the recorder's end line (it was closed properly)."""
        return self.end is not None

    def node_ids(self, name: str) -> list[int]:
        """Ids of the nodes called ``name`` (names need not be unique)."""
        return list(self._names.get(name, ()))

    def node_names(self) -> list[str]:
        return list(self._names)

    def keys(self) -> list[str]:
        """Every blackboard key recorded in any tick, sorted."""
        seen: set[str] = set()
        for tick in self.ticks:
            seen.update(tick.changed)
        return sorted(seen)

    def blackboard_at(self, index: int) -> dict[str, Any]:
        """The summary of every key as it stood after tick ``index`` (the diffs folded)."""
        values: dict[str, Any] = {}
        for tick in self.ticks[: index + 1]:
            values.update(tick.changed)
            for key in tick.removed:
                values.pop(key, None)
        return values

    def previous_value(self, key: str, index: int) -> Any:
        """The summary ``key`` held before tick ``index`` (or :data:`MISSING`)."""
        for tick in reversed(self.ticks[:index]):
            if key in tick.removed:
                return MISSING
            if key in tick.changed:
                return tick.changed[key]
        return MISSING


def read_snapshot(path: str | os.PathLike, on_warning: Callable[[str], None] | None = None) -> Snapshot:
    """Read the snapshot at ``path``; see the module docstring for what a damaged file gives.

    ``on_warning``, if given, is called once with the warning line (also kept in
    :attr:`Snapshot.warning`).
    """
    name = str(path)
    raw = _read_bytes(path)
    if raw.startswith(_GZIP_MAGIC):
        text, problem = decompress_members(raw)
    elif raw.lstrip()[:1] == b"{":
        text, problem = raw, None
    else:
        raise SnapshotError(name, f"not a snapshot: not gzip data (starts with {raw[:8]!r}); "
                                  "pass a .snap.jsonl.gz file written by the snapshot recorder")
    lines = text.split(b"\n")
    # the piece after the last newline is empty when the text ended with a whole line
    tail = lines.pop()
    if not lines:
        if problem:
            raise SnapshotError(name, f"the file ends before its header is complete ({problem}); "
                                      "there is nothing to replay", code="snapshot-truncated")
        raise SnapshotError(name, "not a snapshot: no header line; pass a file written by the snapshot recorder")
    header, nodes = _parse_header(name, lines[0])
    ticks: list[Tick] = []
    end = None
    for lineno, line in enumerate(lines[1:], start=2):
        if end is not None:
            problem = problem or f"line {lineno} follows the end line"
            break
        try:
            obj = json.loads(line)
        except (ValueError, RecursionError):
            problem = problem or f"line {lineno} is not JSON"
            break
        if isinstance(obj, dict) and obj.get("end") is True:
            end = obj
            continue
        tick = _parse_tick(obj, expected=len(ticks), n_nodes=len(nodes))
        if isinstance(tick, str):
            problem = problem or f"line {lineno} is not a tick record ({tick})"
            break
        ticks.append(tick)
    if problem is None and tail:
        problem = "the last line is cut short"
    if problem is None and end is None:
        problem = "no end line: the recording was interrupted before the recorder was closed"
    warning = None
    if problem is not None:
        got = f"ticks 0..{len(ticks) - 1} ({len(ticks)} ticks)" if ticks else "no ticks"
        warning = f"{name}: warning[snapshot-damaged]: {problem}; read {got}"
        if on_warning is not None:
            on_warning(warning)
    return Snapshot(path=name, header=header, nodes=nodes, ticks=ticks, end=end, warning=warning)


def _read_bytes(path: str | os.PathLike) -> bytes:
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise SnapshotError(path, "no such file; check the path (snapshots are written where "
                                  "the recorder or `trial --snapshots` was told)", code="snapshot-missing", line=None) from None
    except IsADirectoryError:
        raise SnapshotError(path, "is a folder, not a snapshot file; pass one .snap.jsonl.gz file",
                            code="snapshot-missing", line=None) from None
    except OSError as exc:
        raise SnapshotError(path, f"cannot read the file: {exc.strerror or exc}", code="snapshot-missing",
                            line=None) from None
    if not raw:
        raise SnapshotError(path, "not a snapshot: the file is empty")
    return raw


def decompress_members(raw: bytes) -> tuple[bytes, str | None]:
    """Decompress concatenated gzip members as far as they go: ``(data, problem or None)``.

    Stops at the first member that is cut short or corrupt (keeping what it yielded up to the
    damage) or at bytes that do not start a gzip member.
    """
    out: list[bytes] = []
    pos, size = 0, len(raw)
    view = memoryview(raw)
    while pos < size:
        if raw[pos:pos + 2] != _GZIP_MAGIC:
            return b"".join(out), f"{size - pos} bytes after the gzip data at byte {pos} are not gzip data"
        dec = zlib.decompressobj(31)
        fed = pos
        while not dec.eof and fed < size:
            chunk = view[fed:fed + _CHUNK]
            saved = dec.copy()
            try:
                out.append(dec.decompress(chunk))
            except zlib.error as exc:
                out.append(_salvage(saved, chunk))
                return b"".join(out), f"corrupt gzip data near byte {fed} ({exc})"
            fed += len(chunk)
        if not dec.eof:
            return b"".join(out), "the file ends inside a gzip member (cut short, or the recorder was killed before it flushed)"
        pos = fed - len(dec.unused_data)
    return b"".join(out), None


def _salvage(dec: Any, chunk: memoryview) -> bytes:
    """What ``dec`` yields from ``chunk`` before the byte that makes zlib fail."""
    out = []
    for i in range(0, len(chunk), 16):
        try:
            out.append(dec.decompress(chunk[i:i + 16]))
        except zlib.error:
            break
    return b"".join(out)


def _parse_header(name: str, line: bytes) -> tuple[dict[str, Any], list[Node]]:
    not_snapshot = ("not a snapshot: the first line is not a consistnav-bt snapshot header "
                    "({}); pass a file written by the snapshot recorder")
    try:
        header = json.loads(line)
    except (ValueError, RecursionError):
        raise SnapshotError(name, not_snapshot.format("not JSON")) from None
    if not isinstance(header, dict) or header.get("format") != fmt.FORMAT:
        raise SnapshotError(name, not_snapshot.format(f"no \"format\": \"{fmt.FORMAT}\""))
    version = header.get("version")
    if type(version) is not int or version not in fmt.VERSIONS:
        readable = " and ".join(str(v) for v in fmt.VERSIONS)
        raise SnapshotError(name, f"snapshot format version {version!r} is not supported (this "
                                  f"consistnav-bt reads versions {readable}); use the consistnav-bt "
                                  "that wrote it", code="snapshot-version")
    try:
        nodes = [_parse_node(i, n) for i, n in enumerate(header["tree"]["nodes"])]
        if not nodes:
            raise ValueError("no nodes")
        check_tree_shape(nodes)
        if not isinstance(header.get("sources", {}), dict) or not isinstance(header.get("meta", {}), dict):
            raise ValueError("sources and meta must be objects")
        if not isinstance(header.get("recording", {}), dict):
            raise ValueError("recording must be an object")
    except (KeyError, TypeError, ValueError) as exc:
        raise SnapshotError(name, f"the snapshot header is malformed ({exc}); the file was not "
                                  "written by this recorder or was edited", code="snapshot-header") from None
    return header, nodes


def check_tree_shape(nodes: list[Node]) -> None:
    """Raise ValueError unless ``nodes`` (ids in pre-order, as the recorder writes them) form
    one tree rooted at node 0: every child id lies after its parent's and below the node
    count, and every node but the root has exactly one parent. That rules out cycles and
    shared children, which would send any walk of the tree round for ever."""
    parent: dict[int, int] = {}
    for node in nodes:
        for c in node.children:
            if not node.id < c < len(nodes):
                raise ValueError(f"node {node.id} lists child {c}, which is not a later node id "
                                 f"(a cycle, or an id out of range)")
            if c in parent:
                raise ValueError(f"node {c} is a child of both node {parent[c]} and node {node.id}")
            parent[c] = node.id
    orphans = [n.id for n in nodes[1:] if n.id not in parent]
    if orphans:
        raise ValueError(f"node {orphans[0]} has no parent")


def _parse_node(i: int, n: dict[str, Any]) -> Node:
    if n["id"] != i:
        raise ValueError(f"node {i} has id {n['id']}")
    source = n.get("source")
    if source is not None and not (isinstance(source, list) and len(source) == 3):
        raise ValueError(f"node {i} has source {source!r}, not [file, line, col]")
    params = n.get("params")
    if params is not None and not isinstance(params, dict):
        raise ValueError(f"node {i} has params {params!r}, not an object")
    reads, writes = n.get("reads", ()), n.get("writes", ())
    if not isinstance(reads, list | tuple) or not isinstance(writes, list | tuple):
        raise ValueError(f"node {i} has reads or writes that are not lists")
    return Node(id=i, name=str(n["name"]), type=str(n.get("type", "")), cls=str(n.get("class", "")),
                kind=str(n.get("kind", "behaviour")),
                source=(str(source[0]), int(source[1]), int(source[2])) if source else None,
                children=tuple(int(c) for c in n.get("children", ())),
                params=params, reads=tuple(str(k) for k in reads), writes=tuple(str(k) for k in writes))


def _parse_tick(obj: Any, expected: int, n_nodes: int) -> Tick | str:
    """A :class:`Tick`, or a string saying why ``obj`` is not the tick expected next."""
    if not isinstance(obj, dict):
        return "not an object"
    if obj.get("tick") != expected:
        return f"expected tick {expected}, found {obj.get('tick')!r}"
    status = obj.get("status")
    if not isinstance(status, str) or len(status) != n_nodes or any(c not in fmt.STATUS_NAMES for c in status):
        return f"its status string does not describe the header's {n_nodes} nodes"
    changed = obj.get("changed", {})
    removed = obj.get("removed", [])
    if not isinstance(changed, dict) or not isinstance(removed, list):
        return "changed must be an object and removed a list"
    view = obj.get("view")
    if view is not None and not isinstance(view, dict):
        return "view must be an object"
    return Tick(index=expected, step=obj.get("step"), state=obj.get("state"), action=obj.get("action"),
                status=status, changed=changed, removed=tuple(str(k) for k in removed), view=view)
