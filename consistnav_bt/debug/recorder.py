"""The snapshot recorder: one JSON line per tick of a tree, in a gzip file per episode.

Attach a :class:`SnapshotRecorder` to a :class:`py_trees.trees.BehaviourTree` and every tick
writes: the tick index and the step, the status of every node that *ran* this tick, the
executive state ``/exec/state``, the action ``/act/action`` and the blackboard keys that
changed since the previous tick, each as a :mod:`summary <consistnav_bt.debug.summary>`.
The file's first line, the header, holds the tree's structure, the text of its tree files
and the caller's meta (episode id, seed, ...), so a snapshot explains itself without the
checkout. ``docs/snapshots.md`` describes the format; :mod:`consistnav_bt.debug.reader`
reads it back.

Which nodes ran
    The recorder adds a py_trees visitor to the tree (``tree.visitors``). py_trees calls a
    non-full visitor only for the nodes its tick reached, so the visitor's record *is* the
    set of nodes that ran, each with the status it returned; every other node is written as
    not ticked.

Two ways to hook it in (pick one; both record exactly one line per tick)
    * ``post_tick=True`` (the default): :meth:`attach` also adds a py_trees post-tick handler,
      so any code that calls ``tree.tick()`` is recorded; the step is read from
      ``/obs/step``. Use this when you tick the tree yourself.
    * ``post_tick=False``: call :meth:`on_tick` after each tick, e.g. pass
      ``on_tick=recorder.on_tick`` to :func:`consistnav_bt.engine.loop.run_episode`. The loop's
      ``LoopResult.tick_seconds`` then excludes the recording cost. This is what the trial
      runner uses.

    :meth:`record` is idempotent per tick: a second call before the next tick does nothing.

Change detection is cheap by design (``docs/snapshots.md``, "What counts as a change")
    Per key the recorder keeps the previous object, a fingerprint and the summary. The same
    immutable object, or an equal new scalar (or tuple of them), is unchanged without a look;
    a same-object array is compared by a CRC of its bytes (of a strided sample above
    :data:`~consistnav_bt.debug.changes.EXACT_FINGERPRINT_BYTES`); an object with an integer
    ``snapshot_revision`` (the candidate memory) or a hashable ``revision`` by that; a dict
    or dataclass of plain content by an immutable copy of it
    (:func:`~consistnav_bt.debug.changes.content_token`); lists, other dicts and dataclasses
    and objects with ``snapshot()`` by their summary; other objects by identity. A new
    ``/obs/rgb``, ``/obs/depth`` or ``/obs/seg`` frame is a change. Tick 0 holds every key.

Flush policy
    Lines are buffered and written as one gzip member (compression level ``level``, 1 by
    default) every ``flush_every`` ticks or ``flush_seconds`` seconds, whichever comes first,
    and on :meth:`close`. The header is written at once. A gzip file may hold many members,
    so a process killed mid-episode leaves a readable file up to its last flush: at most
    ``flush_every`` ticks are lost. :meth:`close` adds an end line; a file without it is read
    with a warning (see :func:`consistnav_bt.debug.reader.read_snapshot`).

Temporary name
    While recording, the file is ``<path>.part<pid>`` (:attr:`SnapshotRecorder.partial_path`);
    :meth:`close` renames it to ``path`` (``os.replace``: atomic). So a file under the final
    name is always complete, two processes recording one episode (a run and a resume racing)
    never share a file, and a killed recorder leaves a ``.part<pid>`` readable to its last flush.

A sink: the lines as they are made
    ``sink=`` takes an object with ``header(dict)``, ``ticks(list[dict])`` and ``end(dict)``:
    the header at :meth:`attach`; the tick lines, complete, every :attr:`SINK_SECONDS`
    (0.1 s) or :attr:`SINK_EVERY` ticks (32), whichever comes first (so their array
    summaries are computed together), and the rest before the end at :meth:`close`. The
    trial's tick feed (:mod:`consistnav_bt.trials.feed`) sends them to the live viewer and
    Groot2. With ``path=None`` nothing is written: the sink alone gets the lines. A sink that
    raises is dropped (:attr:`SnapshotRecorder.sink_error` says why); recording goes on.
    Without a sink a tick costs one ``is None`` test more.

The frames level
    ``frames=True`` adds to every tick line a ``view`` object with what the viewer page
    draws: the camera frame (a 160-pixel-wide JPEG), the detection boxes, the map's changed
    cells, every frontier and every candidate (:mod:`consistnav_bt.debug.frames`). Without
    it the tick lines are exactly version 1's and cost what they cost there; the header (format
    version 2) adds each leaf's params and blackboard keys and a ``recording`` object either way.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

from consistnav_bt.debug import format as fmt
from consistnav_bt.debug import lines
from consistnav_bt.debug.changes import content_token, fingerprint
from consistnav_bt.debug.frames import ViewCapture, recording_info
from consistnav_bt.debug.jsonsafe import json_float
from consistnav_bt.debug.summary import (MAX_STR, SUMMARY_ONLY, ArrayCapture, _plain_attrs,
                                         capture_array, finish_captures, instance_attr, summarise)
from consistnav_bt.engine import blackboard


class _TickVisitor(py_trees.visitors.VisitorBase):
    """Records ``{node: status}`` for the nodes a tick reached; ``fresh`` after each tick.

    Keyed by the node object itself (identity hash, in C) rather than ``node.id`` (a UUID,
    hashed in Python): py_trees calls :meth:`run` for every node of every tick.
    """

    def __init__(self) -> None:
        super().__init__(full=False)
        self.visited: dict[Any, py_trees.common.Status] = {}
        self.fresh = False

    def initialise(self) -> None:
        self.visited = {}
        self.fresh = False

    def run(self, behaviour: py_trees.behaviour.Behaviour) -> None:
        self.visited[behaviour] = behaviour.status

    def finalise(self) -> None:
        self.fresh = True


class ChangeTracker:
    """Which blackboard keys changed since the last call, and their summaries.

    :meth:`diff` returns ``(changed, removed)``: ``{key: summary}`` for keys that are new or
    changed, and the sorted keys that disappeared. See the recorder's module docstring for
    how a change is detected without comparing big values.

    ``summaries`` counts the summaries computed (and ``snapshots`` the ``snapshot()`` calls
    among them) since the tracker was made: the work change detection could not avoid.
    """

    def __init__(self) -> None:
        # key -> (object, fingerprint, summary)
        self._prev: dict[str, tuple[Any, Any, Any]] = {}
        #: Array captures handed out since the last :meth:`finish` (their summaries are
        #: computed together, vectorised).
        self.pending: list[ArrayCapture] = []
        #: Summaries computed so far (top-level values; see the class docstring).
        self.summaries = 0
        #: ``snapshot()`` summaries among them.
        self.snapshots = 0

    def summary_of(self, value: Any, key: str) -> Any:
        """The summary of a top-level value; arrays are captured, to be finished later."""
        self.summaries += 1
        if type(value) is np.ndarray or isinstance(value, np.ndarray):
            captured = capture_array(value, force_sample=key in SUMMARY_ONLY)
            if type(captured) is ArrayCapture:
                self.pending.append(captured)
            return captured
        if _has_snapshot(value):
            self.snapshots += 1
        return summarise(value, key)

    def finish(self) -> None:
        """Compute the summaries of all pending array captures."""
        if self.pending:
            finish_captures(self.pending)
            self.pending = []

    def diff(self, store: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
        prev = self._prev
        now: dict[str, tuple[Any, Any, Any]] = {}
        changed: dict[str, Any] = {}
        kept = 0
        immutable = _IMMUTABLE_TYPES
        scalars = _SCALAR_TYPES
        opaque = _OPAQUE_BY_TYPE
        for key, value in store.items():
            old = prev.get(key)
            if old is None:
                summary = self.summary_of(value, key)
                entry = (value, _token(value, key), summary)
                changed[key] = summary
                now[key] = entry
                continue
            kept += 1
            cls = type(value)
            old_value = old[0]
            if old_value is value:
                if cls in immutable:  # the commonest case: the same str, int, None...
                    now[key] = old
                    continue
                plain = opaque.get(cls)
                if plain is None:
                    plain = _opaque_by_type(cls)
                if plain:  # an object only named by type, as _is_opaque finds, without the calls
                    d = getattr(value, "__dict__", None)
                    if d is None or not ("snapshot" in d or "snapshot_revision" in d or "revision" in d):
                        now[key] = old
                        continue
                entry, is_change = self._same_object(key, value, old)
            elif cls in scalars:
                if type(old_value) is cls and (value == old_value or (value != value and old_value != old_value)):
                    now[key] = (value, None, old[2])  # an equal scalar (NaN equals NaN here)
                    continue
                # another scalar: its summary inline (as summarise's handlers make it), compared
                self.summaries += 1
                if cls is float:
                    summary = value if value - value == 0.0 else json_float(value)
                elif cls is str:
                    summary = value if len(value) <= MAX_STR else value[:MAX_STR] + "..."
                else:
                    summary = value
                entry, is_change = (value, None, summary), summary != old[2]
            else:
                entry, is_change = self._new_object(key, value, old)
            now[key] = entry
            if is_change:
                changed[key] = entry[2]
        removed = sorted(k for k in prev if k not in store) if kept < len(prev) else []
        self._prev = now
        return changed, removed

    def _same_object(self, key: str, value: Any, old: tuple) -> tuple[tuple, bool]:
        """The entry for a value that is the object seen last tick (maybe mutated in place)."""
        if _is_immutable(value) or _is_opaque(value):
            return old, False
        if type(value) is tuple and _all_scalars(value):
            return old, False
        token = content_token(value)
        if token is not None:  # a plain dict or dataclass: equal content, equal summary
            if token == old[1]:
                return old, False
            summary = self.summary_of(value, key)
            return (value, token, summary), summary != old[2]
        token = fingerprint(value, key)
        if token is not None:
            if token == old[1]:
                return old, False
            summary = self.summary_of(value, key)
            if token[0] == "snapshot_revision" and summary == old[2]:
                return (value, token, summary), False  # mutated, but to the same table
            return (value, token, summary), True
        summary = self.summary_of(value, key)
        return (value, token, summary), summary != old[2]

    def _new_object(self, key: str, value: Any, old: tuple) -> tuple[tuple, bool]:
        """The entry for a key that now holds a different object than last tick."""
        cls = type(value)
        if cls is tuple:
            old_value = old[0]
            if (type(old_value) is tuple and len(value) == len(old_value) and _all_scalars(value)
                    and _all_scalars(old_value) and value == old_value):
                return (value, None, old[2]), False  # an equal tuple of scalars
        token = fingerprint(value, key)
        if type(token) is tuple and token[0] == "list":
            token = None  # a new list: compare its summary (item identities say nothing)
        if cls is np.ndarray or isinstance(value, np.ndarray):
            if key in SUMMARY_ONLY:
                return (value, token, self.summary_of(value, key)), True  # a new frame is a change
            if token is not None and token == old[1]:
                return (value, token, old[2]), False
            summary = self.summary_of(value, key)
            if token is None and type(summary) is list and summary == old[2]:
                return (value, token, summary), False  # a small array with the same values
            return (value, token, summary), True
        summary = self.summary_of(value, key)
        if token is None:
            token = content_token(value)  # for the next tick's same-object test
        if summary == old[2] and (_is_immutable(value) or not _is_opaque(value)):
            return (value, token, summary), False
        return (value, token, summary), True


def _token(value: Any, key: str) -> Any:
    """A new key's change token, taken after its summary (which made its type's handler)."""
    token = content_token(value)
    return token if token is not None else fingerprint(value, key)


_IMMUTABLE = (str, int, float, bool, type(None), bytes, complex)
_IMMUTABLE_TYPES = frozenset(_IMMUTABLE)
_SCALAR_TYPES = frozenset({str, int, float, bool, type(None)})
_IMMUTABLE_BY_TYPE: dict[type, bool] = {}
_STRUCTURED_BY_TYPE: dict[type, bool] = {}


def _all_scalars(items: tuple) -> bool:
    scalars = _SCALAR_TYPES
    for v in items:
        if type(v) not in scalars:
            return False
    return True


def _is_immutable(value: Any) -> bool:
    return _is_immutable_type(type(value))


def _is_immutable_type(cls: type) -> bool:
    known = _IMMUTABLE_BY_TYPE.get(cls)
    if known is None:
        if cls in _IMMUTABLE_TYPES or issubclass(cls, _IMMUTABLE):
            known = True
        else:
            params = getattr(cls, "__dataclass_params__", None)
            known = params is not None and bool(params.frozen)
        if len(_IMMUTABLE_BY_TYPE) < 4096:
            _IMMUTABLE_BY_TYPE[cls] = known
    return known


def _is_opaque(value: Any) -> bool:
    """An object the summary can only name by type: compare it by identity alone."""
    if _is_structured_type(type(value)):
        return False
    if instance_attr(value, "snapshot_revision") is not None or instance_attr(value, "revision") is not None:
        return False
    return not callable(instance_attr(value, "snapshot"))


def _opaque_by_type(cls: type) -> bool:
    """Whether instances of ``cls`` are opaque (see :func:`_is_opaque`) unless their own
    ``__dict__`` holds one of the protocol attributes: mutable, not a list, tuple, dict,
    array or dataclass, and its class defines none of the attributes (cached per class)."""
    known = (not _is_immutable_type(cls) and not _is_structured_type(cls) and _plain_attrs(cls))
    if len(_OPAQUE_BY_TYPE) < 4096:
        _OPAQUE_BY_TYPE[cls] = known
    return known


_OPAQUE_BY_TYPE: dict[type, bool] = {}


def _is_structured_type(cls: type) -> bool:
    """A list, tuple, dict, array or dataclass: summarised by content, never opaque."""
    structured = _STRUCTURED_BY_TYPE.get(cls)
    if structured is None:
        structured = issubclass(cls, (list, tuple, dict, np.ndarray)) or hasattr(cls, "__dataclass_fields__")
        if len(_STRUCTURED_BY_TYPE) < 4096:
            _STRUCTURED_BY_TYPE[cls] = structured
    return structured


def _has_snapshot(value: Any) -> bool:
    """Whether the summary of ``value`` calls its ``snapshot()`` (by its class; for counting)."""
    cls = type(value)
    known = _SNAPSHOT_BY_TYPE.get(cls)
    if known is None:
        known = callable(getattr(cls, "snapshot", None)) and not issubclass(cls, type)
        if len(_SNAPSHOT_BY_TYPE) < 4096:
            _SNAPSHOT_BY_TYPE[cls] = known
    return known


_SNAPSHOT_BY_TYPE: dict[type, bool] = {}


class SnapshotRecorder:
    """Record every tick of ``tree`` to the snapshot file ``path`` (gzip JSON Lines).

    Args:
        path: the file to write (parent folders are created); ``.snap.jsonl.gz`` by
            convention. None: write no file (for a ``sink`` alone).
        tree: a :class:`py_trees.trees.BehaviourTree`, or a compiled tree (anything with a
            ``.tree`` BehaviourTree, such as :func:`consistnav_bt.tree.compile_file`'s
            result, whose ``.sources`` and ``.name`` are then used as defaults).
        sources: ``{path: text}`` of the tree files, stored in the header.
        meta: JSON-able facts about the run (episode id, seed, tree name, ...), stored in
            the header; ``tree`` defaults to the tree's name.
        post_tick: also record from a post-tick handler (see the module docstring).
        flush_every, flush_seconds: the flush policy (see the module docstring).
        level: gzip compression level, 1 (fast) to 9 (small).
        frames: record the viewer's ``view`` on every tick (camera frames, map deltas, every
            frontier and candidate; see :mod:`consistnav_bt.debug.frames`).
        sink: gets every line as it is made (see the module docstring).

    Use :meth:`attach` / :meth:`close`, or the recorder as a context manager.
    """

    #: A sink gets the tick lines at most this many seconds, or ticks, after they were made.
    SINK_SECONDS, SINK_EVERY = 0.1, 32

    def __init__(self, path: str | os.PathLike | None, tree: Any, sources: dict[str, str] | None = None,
                 meta: dict[str, Any] | None = None, *, post_tick: bool = True,
                 flush_every: int = 50, flush_seconds: float = 2.0, level: int = 1,
                 frames: bool = False, sink: Any = None):
        compiled_name = None
        if not isinstance(tree, py_trees.trees.BehaviourTree) and isinstance(
                getattr(tree, "tree", None), py_trees.trees.BehaviourTree):
            if sources is None:
                sources = dict(getattr(tree, "sources", None) or {})
            compiled_name = getattr(tree, "name", None)
            tree = tree.tree
        if not isinstance(tree, py_trees.trees.BehaviourTree):
            raise TypeError(f"SnapshotRecorder needs a py_trees BehaviourTree or a compiled tree, "
                            f"got {type(tree).__name__}")
        if flush_every < 1:
            raise ValueError("flush_every must be at least 1")
        self.path = None if path is None else Path(path)
        #: Where the file is written until :meth:`close` renames it to :attr:`path`.
        self.partial_path = None if path is None else self.path.with_name(f"{self.path.name}.part{os.getpid()}")
        self._sink, self._sink_lines, self._sink_at = sink, [], 0.0
        #: Why the sink was dropped (it raised), or None.
        self.sink_error: str | None = None
        self.tree = tree
        self.sources = {str(k): str(v) for k, v in (sources or {}).items()}
        self.meta = dict(meta or {})
        self.meta.setdefault("tree", compiled_name or tree.root.name)
        self.post_tick = post_tick
        self.flush_every = flush_every
        self.flush_seconds = flush_seconds
        self.level = level
        self.frames = bool(frames)
        self._view = ViewCapture() if self.frames else None
        #: Ticks recorded so far (the next tick's index).
        self.ticks = 0
        self._nodes = fmt.tree_nodes(tree.root)
        self._index = {n: i for i, n in enumerate(self._nodes)}
        # Status -> code by the enum member's identity (Enum.__hash__ runs in Python)
        self._codes = {id(status): code for status, code in fmt.STATUS_CODES.items()}
        self._blank = [fmt.NOT_TICKED] * len(self._nodes)
        self._visitor = _TickVisitor()
        self._tracker = ChangeTracker()
        self._buffer: list[dict[str, Any]] = []
        self._file = None
        self._last_flush = 0.0
        self._attached = False
        self._closed = False

    # -- lifecycle ------------------------------------------------------------------------
    def header(self) -> dict[str, Any]:
        """The header line: format, version, tree structure, sources, meta and recording."""
        nodes = fmt.tree_structure(self.tree.root)
        for entry, node in zip(nodes, self._nodes):
            entry.update(fmt.node_details(node))
        return {
            "format": fmt.FORMAT,
            "version": fmt.VERSION,
            "tree": {"name": str(self.meta.get("tree")), "nodes": nodes},
            "sources": self.sources,
            "meta": summarise(self.meta),
            "recording": recording_info(self.frames),
        }

    def attach(self) -> SnapshotRecorder:
        """Open the file, write the header and start recording the tree's ticks."""
        if self._closed:
            raise RuntimeError(f"snapshot recorder for {self.path} is closed")
        if self._attached:
            return self
        header = self.header()
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.partial_path, "wb")
            self._file.write(_gzip_member(_line(header), self.level))
            self._file.flush()
        self._emit("header", header)
        self._last_flush = self._sink_at = time.monotonic()
        self.tree.visitors.append(self._visitor)
        if self.post_tick:
            self.tree.add_post_tick_handler(self._post_tick)
        self._attached = True
        return self

    def close(self, error: BaseException | None = None, keep: bool = True) -> None:
        """Write the buffered ticks and the end line, close the file, rename it to
        :attr:`path` (``keep``; else delete it) and detach. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if not self._attached:
            return
        self._detach()
        end: dict[str, Any] = {"end": True, "ticks": self.ticks}
        if error is not None:
            end["error"] = f"{type(error).__name__}: {error}"[:200]
        self._feed_sink()
        self._emit("end", end)
        if self._file is None:
            return
        self._buffer.append(end)
        try:
            self.flush()
        finally:
            self._file.close()
        if keep:
            os.replace(self.partial_path, self.path)
        else:
            self.partial_path.unlink(missing_ok=True)

    def discard(self) -> None:
        """Close and delete the file (e.g. ``--snapshots failures`` after a success)."""
        if self._closed or not self._attached:
            self.close()
            if self.path is not None:
                self.path.unlink(missing_ok=True)
            return
        self.close(keep=False)

    def __enter__(self) -> SnapshotRecorder:
        return self.attach()

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(error=exc)

    def _detach(self) -> None:
        if self._visitor in self.tree.visitors:
            self.tree.visitors.remove(self._visitor)
        if self._post_tick in self.tree.post_tick_handlers:
            self.tree.post_tick_handlers.remove(self._post_tick)

    # -- recording ------------------------------------------------------------------------
    def _post_tick(self, tree: py_trees.trees.BehaviourTree) -> None:
        self.record()

    def on_tick(self, step: int, store: dict | None = None) -> None:
        """The :func:`consistnav_bt.engine.loop.run_episode` hook: record the tick just done."""
        self.record(step)

    def record(self, step: int | None = None) -> dict[str, Any] | None:
        """Record the tick that just finished and return its line as a dict.

        Returns None (and writes nothing) if no tick has finished since the last call.
        ``step`` defaults to ``/obs/step``. The array summaries in the returned dict are
        computed at the next flush (until then they are ``ArrayCapture`` placeholders); the
        dict is complete after :meth:`flush` or :meth:`close`.
        """
        if not self._visitor.fresh or not self._attached or self._closed:
            return None
        self._visitor.fresh = False
        store = blackboard.storage()
        codes = self._blank.copy()
        index = self._index
        by_id = self._codes
        for node, status in self._visitor.visited.items():
            i = index.get(node)
            if i is not None:
                codes[i] = by_id.get(id(status), "I")
        changed, removed = self._tracker.diff(store)
        if step is None:
            step = store.get("/obs/step", self.ticks)
        line: dict[str, Any] = {
            "tick": self.ticks,
            "step": summarise(step),
            "state": summarise(store.get("/exec/state")),
            "action": summarise(store.get("/act/action")),
            "status": "".join(codes),
            "changed": changed,
        }
        if removed:
            line["removed"] = removed
        if self._view is not None:
            view = self._view.capture(store)
            if view is not None:
                line["view"] = view
        self.ticks += 1
        now = time.monotonic()
        if self._sink is not None:
            self._sink_lines.append(line)
            if len(self._sink_lines) >= self.SINK_EVERY or now - self._sink_at >= self.SINK_SECONDS:
                self._feed_sink(now)
        if self._file is None:
            return line
        self._buffer.append(line)
        if len(self._buffer) >= self.flush_every or now - self._last_flush >= self.flush_seconds:
            self.flush()
        return line

    def _feed_sink(self, now: float | None = None) -> None:
        """Hand the sink the tick lines made since the last time, complete."""
        self._sink_at = time.monotonic() if now is None else now
        if self._sink_lines and self._sink is not None:
            self._tracker.finish()
            lines, self._sink_lines = [_finished(line) for line in self._sink_lines], []
            self._emit("ticks", lines)

    def _emit(self, kind: str, obj: dict[str, Any]) -> None:
        """Hand a line to the sink; a sink that raises is dropped (see the module docstring)."""
        if self._sink is None:
            return
        try:
            getattr(self._sink, kind)(obj)
        except Exception as exc:  # noqa: BLE001 - a sink must never stop the recording
            self.sink_error = f"{kind}: {type(exc).__name__}: {exc}"[:200]
            self._sink = None

    def flush(self) -> None:
        """Write the buffered ticks as one complete gzip member and flush the file.

        The buffered ticks' array summaries are computed here, together (see
        :class:`~consistnav_bt.debug.summary.ArrayCapture`), then every line is encoded.
        """
        self._last_flush = time.monotonic()
        if not self._buffer or self._file is None:
            return
        self._tracker.finish()
        data = _lines([_finished(line) for line in self._buffer])
        self._buffer.clear()
        self._file.write(_gzip_member(data, self.level))
        self._file.flush()


def _finished(line: dict[str, Any]) -> dict[str, Any]:
    """Replace the line's array captures by their (now computed) summaries, in place."""
    changed = line.get("changed")
    if changed:
        for key, value in changed.items():
            if type(value) is ArrayCapture:
                changed[key] = value.summary
    return line


#: The line encoders (shared with the tick feed: :mod:`consistnav_bt.debug.lines`).
_line, _lines, _gzip_member = lines.line, lines.lines, lines.gzip_member
