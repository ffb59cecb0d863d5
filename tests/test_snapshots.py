"""Tick snapshots: the recorder, the summaries, the reader and damaged files.

Trees are built by hand in py_trees (no compiler): composites, standard leaves and small
Leaf subclasses defined here that write the executive's keys.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import py_trees
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from py_trees.common import Status

from consistnav_bt.debug import format as fmt
from consistnav_bt.debug.changes import fingerprint
from consistnav_bt.debug.reader import SnapshotError, decompress_members, read_snapshot
from consistnav_bt.debug.recorder import ChangeTracker, SnapshotRecorder
from consistnav_bt.debug.summary import SAMPLE_ABOVE, summarise
from consistnav_bt.engine import blackboard
from consistnav_bt.engine.behaviour import Leaf
from consistnav_bt.engine.loop import run_episode
from consistnav_bt.interfaces import CameraSpec, Observation

ROOT = Path(__file__).resolve().parents[1]


# -- a small tree ---------------------------------------------------------------------------
class Table:
    """An object with snapshot(), mutated in place, like the candidate memory."""

    def __init__(self):
        self.rows = []

    def snapshot(self):
        return {"size": len(self.rows), "columns": ["id", "score"], "rows": [list(r) for r in self.rows]}


class Observe(Leaf):
    READS = ("/obs/step",)
    WRITES = ("/obs/rgb", "/obs/depth", "/obs/pose", "/memory/pcm", "/memory/scores")

    def __init__(self, name=None):
        super().__init__(name)
        self.table = Table()
        self.scores = np.zeros(40)

    def update(self):
        step = self.read("/obs/step")
        self.write("/obs/rgb", np.full((24, 32, 3), step % 256, dtype=np.uint8))
        depth = np.full((24, 32), 1.0 + step, dtype=np.float32)
        depth[0, 0] = np.nan
        self.write("/obs/depth", depth)
        self.write("/obs/pose", np.array([0.25 * step, 0.0, 0.0]))
        if step % 2 == 0:
            self.table.rows.append((step, 0.5))  # in place, every other tick
        self.write("/memory/pcm", self.table)
        if step == 3:
            self.scores[7] = 1.0  # in place, once
        self.write("/memory/scores", self.scores)
        return Status.SUCCESS


class Decide(Leaf):
    """FAILURE at step 2; VERIFY from step 3; STOP at step 5."""

    READS = ("/obs/step", "/exec/state")
    WRITES = ("/exec/state", "/exec/entered_step", "/exec/transitions", "/act/action", "/exec/active")
    FORCES = (("*", "VERIFY"),)

    def update(self):
        step = self.read("/obs/step")
        if step == 3:
            self.transition("VERIFY", "test")
            self.write("/exec/active", 4)
        self.write("/act/action", "STOP" if step == 5 else "FORWARD")
        return Status.FAILURE if step == 2 else Status.SUCCESS


def build_tree():
    root = py_trees.composites.Selector("root", memory=False, children=[
        py_trees.composites.Sequence("work", memory=False, children=[Observe(), Decide()]),
        py_trees.behaviours.Success("fallback"),
    ])
    return py_trees.trees.BehaviourTree(root)


def record(path, ticks=6, **kwargs):
    """Tick a fresh tree ``ticks`` times with a recorder; returns (lines, visited per tick)."""
    blackboard.reset()
    store = blackboard.storage()
    tree = build_tree()
    watcher = py_trees.visitors.SnapshotVisitor()  # py_trees' own account of what ran
    tree.visitors.append(watcher)
    nodes = fmt.tree_nodes(tree.root)
    lines, visited = [], []
    with SnapshotRecorder(path, tree, meta={"episode": "e1", "seed": 3}, post_tick=False, **kwargs) as rec:
        for step in range(ticks):
            store["/obs/step"] = step
            tree.tick()
            lines.append(rec.record())
            assert rec.record() is None  # once per tick
            visited.append({i: watcher.visited[n.id] for i, n in enumerate(nodes) if n.id in watcher.visited})
    return lines, visited


# -- round trip -----------------------------------------------------------------------------
def test_write_then_read_gives_the_same_ticks(tmp_path):
    path = tmp_path / "ep.snap.jsonl.gz"
    lines, visited = record(path)
    snap = read_snapshot(path)
    assert snap.warning is None and snap.complete
    assert [t.to_line() for t in snap.ticks] == lines
    # statuses agree with py_trees' SnapshotVisitor, tick by tick
    for tick, seen in zip(snap.ticks, visited):
        for node in snap.nodes:
            expected = fmt.STATUS_CODES[seen[node.id]] if node.id in seen else fmt.NOT_TICKED
            assert tick.status[node.id] == expected
    names = [n.name for n in snap.nodes]
    assert names == ["root", "work", "Observe", "Decide", "fallback"]
    assert snap.nodes[0].children == (1, 4) and snap.nodes[0].kind == "selector_without_memory"
    assert snap.meta["episode"] == "e1" and snap.meta["seed"] == 3 and snap.tree_name == "root"
    # fallback runs only when work fails (step 2)
    assert [t.status_of(4) for t in snap.ticks] == ["NOT_TICKED"] * 2 + ["SUCCESS"] + ["NOT_TICKED"] * 3
    assert snap.ticks[2].status_of(3) == "FAILURE"
    assert [t.state for t in snap.ticks] == ["SEARCH"] * 3 + ["VERIFY"] * 3
    assert [t.action for t in snap.ticks][-1] == "STOP"


def test_the_file_is_standard_gzip_json_lines(tmp_path):
    path = tmp_path / "ep.snap.jsonl.gz"
    record(path)
    with gzip.open(path, "rt", encoding="utf-8") as f:
        rows = [json.loads(line) for line in f]
    assert rows[0]["format"] == fmt.FORMAT and rows[0]["version"] == fmt.VERSION
    assert [r["tick"] for r in rows[1:-1]] == list(range(6))
    assert rows[-1] == {"end": True, "ticks": 6}


def test_changed_holds_only_what_changed(tmp_path):
    path = tmp_path / "ep.snap.jsonl.gz"
    record(path)
    ticks = read_snapshot(path).ticks
    first = ticks[0].changed
    assert {"/exec/state", "/obs/rgb", "/memory/pcm", "/episode/id"} - set(first) == {"/episode/id"}
    assert "/exec/state" in first  # tick 0 is the baseline: every key
    # the state changes at tick 3 only; /exec/active is written at tick 3 only
    assert [("/exec/state" in t.changed) for t in ticks[1:]] == [False, False, True, False, False]
    assert [("/exec/active" in t.changed) for t in ticks[1:]] == [False, False, True, False, False]
    # the candidate table is mutated in place on even steps: seen through snapshot()
    assert [("/memory/pcm" in t.changed) for t in ticks[1:]] == [False, True, False, True, False]
    assert ticks[4].changed["/memory/pcm"]["snapshot"]["rows"] == [[0, 0.5], [2, 0.5], [4, 0.5]]
    # an array mutated in place once (step 3) is seen by its fingerprint
    assert [("/memory/scores" in t.changed) for t in ticks[1:]] == [False, False, True, False, False]
    # a new pose array each tick with new values; images are new frames each tick
    assert all("/obs/pose" in t.changed and "/obs/rgb" in t.changed for t in ticks)
    assert ticks[3].changed["/obs/pose"] == [0.75, 0.0, 0.0]
    depth = ticks[1].changed["/obs/depth"]
    assert depth["shape"] == [24, 32] and depth["sampled"] is True and depth["min"] == 2.0
    assert depth["nonfinite"] >= 1


def test_change_tracker_on_values_written_directly():
    tracker = ChangeTracker()
    log = [1, 2]
    counters = {"k": 1}
    store = {"/a/list": log, "/a/dict": counters, "/a/num": 1.5, "/a/gone": "x", "/a/arr": np.arange(50.0)}
    changed, removed = tracker.diff(store)
    assert set(changed) == set(store) and removed == []
    tracker.finish()
    assert tracker.diff(store) == ({}, [])
    log.append(3)
    counters["k"] = 2
    store["/a/num"] = 1.5  # same value: no change
    store["/a/arr"] = np.arange(50.0)  # a new array with the same bytes: no change
    del store["/a/gone"]
    changed, removed = tracker.diff(store)
    assert set(changed) == {"/a/list", "/a/dict"} and removed == ["/a/gone"]
    assert changed["/a/list"] == [1, 2, 3] and changed["/a/dict"] == {"k": 2}


def test_both_hooks_record_one_line_per_tick_and_on_tick_works_with_the_loop(tmp_path):
    class World:
        camera = CameraSpec(width=8, height=6)

        def __init__(self):
            self.t = 0

        def obs(self):
            return Observation(rgb=np.zeros((6, 8, 3), np.uint8), depth=np.ones((6, 8), np.float32),
                               seg=np.zeros((6, 8), np.int32), pose=np.array([self.t, 0.0, 0.0]))

        def reset(self):
            return self.obs()

        def step(self, action):
            self.t += 1
            return self.obs()

    tree = build_tree()
    path = tmp_path / "loop.snap.jsonl.gz"
    with SnapshotRecorder(path, tree) as rec:  # post-tick handler and on_tick together
        result = run_episode(tree, World(), stack=None, target="chair", max_steps=20, on_tick=rec.on_tick)
    snap = read_snapshot(path)
    assert result.steps == 6 and len(snap) == 6 and snap.warning is None
    assert [t.step for t in snap.ticks] == list(range(6))
    assert snap.ticks[0].changed["/episode/target"] == "chair"
    assert tree.visitors == [] and tree.post_tick_handlers == []  # close detaches

    tree = build_tree()
    path2 = tmp_path / "loop2.snap.jsonl.gz"
    with SnapshotRecorder(path2, tree, post_tick=False) as rec:
        run_episode(tree, World(), stack=None, target="chair", max_steps=20, on_tick=rec.on_tick)
    assert [t.status for t in read_snapshot(path2)] == [t.status for t in snap.ticks]


def test_header_carries_sources_types_and_positions_of_a_compiled_tree(tmp_path):
    tree = build_tree()
    tree.root.children[0].source = ("trees/t.yaml", 7, 5)
    tree.root.children[0].node_type = "sequence"
    compiled = SimpleNamespace(tree=tree, sources={"trees/t.yaml": "version: 1\nname: t\n"}, name="t")
    path = tmp_path / "c.snap.jsonl.gz"
    blackboard.reset()
    with SnapshotRecorder(path, compiled, meta={"seed": 1}):
        tree.tick()
    snap = read_snapshot(path)
    assert snap.sources == {"trees/t.yaml": "version: 1\nname: t\n"}
    assert snap.tree_name == "t" and snap.meta["tree"] == "t"
    assert snap.nodes[1].source == ("trees/t.yaml", 7, 5) and snap.nodes[1].type == "sequence"
    assert snap.nodes[2].source is None and snap.nodes[2].type == "Observe"


def test_discard_removes_the_file(tmp_path):
    path = tmp_path / "d.snap.jsonl.gz"
    blackboard.reset()
    tree = build_tree()
    rec = SnapshotRecorder(path, tree).attach()
    tree.tick()
    rec.discard()
    assert not path.exists() and tree.visitors == []


def test_recorder_rejects_what_is_not_a_tree(tmp_path):
    with pytest.raises(TypeError, match="BehaviourTree"):
        SnapshotRecorder(tmp_path / "x.gz", py_trees.behaviours.Success("s"))


# -- summaries ------------------------------------------------------------------------------
@dataclasses.dataclass
class Spec:
    width: int
    fov: float


class Broken:
    def snapshot(self):
        raise RuntimeError("boom")


def test_summaries_follow_the_documented_rules():
    assert summarise(float("nan")) == "NaN" and summarise(float("-inf")) == "-Infinity"
    assert summarise(np.float32(0.5)) == 0.5 and summarise(np.int64(3)) == 3 and summarise(np.bool_(True)) is True
    assert summarise(np.array([1.0, np.nan, np.inf])) == [1.0, "NaN", "Infinity"]
    big = summarise(np.arange(100, dtype=np.float32))
    assert big == {"$type": "ndarray", "shape": [100], "dtype": "float32", "min": 0.0, "max": 99.0, "mean": 49.5}
    huge = summarise(np.ones(SAMPLE_ABOVE + 1))
    assert huge["sampled"] is True and huge["mean"] == 1.0
    assert summarise(np.full(40, np.nan))["nonfinite"] == 40
    assert summarise(list(range(20))) == {"$type": "list", "len": 20, "head": [0, 1, 2], "tail": [18, 19]}
    assert summarise((1, "a")) == [1, "a"]
    assert summarise({1: {"x": [np.float64(2.0)]}}) == {"1": {"x": [2.0]}}
    assert summarise(Spec(320, 79.0)) == {"$type": "Spec", "width": 320, "fov": 79.0}
    assert summarise(object()) == {"$type": "object"}
    assert summarise(Broken())["error"].startswith("snapshot() raised RuntimeError")
    assert summarise("x" * 500).endswith("...") and len(summarise("x" * 500)) == 203
    assert summarise({str(i): i for i in range(40)})["$more"] == 8


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=12) | st.dictionaries(st.text(max_size=5), inner, max_size=6)
    | st.tuples(inner, inner),
    max_leaves=30,
)


@settings(max_examples=200, deadline=None)
@given(json_values)
def test_every_summary_is_strict_json(value):
    json.dumps(summarise(value), allow_nan=False)


def _stdlib_line(obj):
    """How the recorder wrote a line before msgspec (the standard library's json)."""
    return (json.dumps(obj, separators=(",", ":"), allow_nan=False, ensure_ascii=False) + "\n").encode("utf-8")


@settings(max_examples=200, deadline=None)
@given(json_values)
def test_encoded_lines_decode_to_what_stdlib_json_wrote(value):
    from consistnav_bt.debug.recorder import _line, _lines
    line = {"tick": 3, "changed": {"/k": summarise(value)}}
    ours, theirs = _line(line), _stdlib_line(line)
    assert ours.endswith(b"\n") and ours.count(b"\n") == 1
    decoded = json.loads(ours)
    assert decoded == json.loads(theirs)
    assert json.dumps(decoded) == json.dumps(json.loads(theirs))  # same types too (1 vs 1.0 vs true)
    assert _lines([line, {"end": True}]) == ours + b'{"end":true}\n'


def test_encoding_writes_subclassed_scalars_as_stdlib_json_does_and_rejects_the_rest():
    from consistnav_bt.debug.recorder import _line

    class Count(int):
        pass

    class Ratio(float):
        pass

    obj = {"label": Label("x"), "mode": Mode.A, "count": Count(4), "ratio": Ratio(0.25),
           "text": "caf\u00e9 \u2603 \x00\x1f\t\"\\", "big": 2 ** 70, "neg": -0.0, "exp": [1e16, 1.5e-07, 1e-05]}
    assert json.loads(_line(obj)) == json.loads(_stdlib_line(obj))
    assert _line({k: obj[k] for k in ("label", "mode", "count", "ratio", "text", "big", "neg")}) == _stdlib_line(
        {k: obj[k] for k in ("label", "mode", "count", "ratio", "text", "big", "neg")})
    with pytest.raises(TypeError):
        _line({"x": object()})
    with pytest.raises(ValueError):
        _line({"x": Ratio("nan")})


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=17, max_size=200))
def test_array_statistics_are_over_the_finite_values(values):
    arr = np.array(values, dtype=np.float32)
    s = summarise(arr)
    json.dumps(s, allow_nan=False)
    finite = arr[np.isfinite(arr)]
    assert s.get("nonfinite", 0) == arr.size - finite.size
    if finite.size:
        assert s["min"] == pytest.approx(float(finite.min()), rel=1e-5, abs=1e-30)
        assert s["max"] == pytest.approx(float(finite.max()), rel=1e-5, abs=1e-30)


def test_fingerprint_sees_in_place_edits_of_arrays():
    a = np.zeros(1000)
    before = fingerprint(a)
    a[500] = 1.0
    assert fingerprint(a) != before
    assert fingerprint(np.zeros((240, 320)), "/obs/depth") == fingerprint(np.ones((240, 320)), "/obs/depth")


# -- damaged files --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A 30-tick snapshot flushed every 4 ticks (many gzip members), its bytes and ticks."""
    path = tmp_path_factory.mktemp("snap") / "ep.snap.jsonl.gz"
    record(path, ticks=30, flush_every=4)
    raw = path.read_bytes()
    ticks = [t.to_line() for t in read_snapshot(path).ticks]
    header_end = _first_member_end(raw)
    return raw, ticks, header_end


def _first_member_end(raw: bytes) -> int:
    import zlib
    d = zlib.decompressobj(31)
    d.decompress(raw)
    return len(raw) - len(d.unused_data)


def _read_cut(tmp_path, data: bytes):
    p = tmp_path / "cut.snap.jsonl.gz"
    p.write_bytes(data)
    warnings = []
    snap = read_snapshot(p, on_warning=warnings.append)
    return snap, warnings


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(frac=st.floats(0.0, 1.0, exclude_max=True))
def test_a_file_cut_at_any_byte_reads_to_its_last_whole_tick(recorded, tmp_path, frac):
    raw, ticks, header_end = recorded
    cut = header_end + int(frac * (len(raw) - header_end))
    snap, warnings = _read_cut(tmp_path, raw[:cut])
    assert len(warnings) == 1 and snap.warning == warnings[0] and "\n" not in warnings[0]
    assert str(tmp_path / "cut.snap.jsonl.gz") in warnings[0]
    got = [t.to_line() for t in snap.ticks]
    assert got == ticks[: len(got)]
    # everything in the complete members before the cut is kept
    text, _ = decompress_members(raw[:cut])
    whole_lines = text.count(b"\n") - 1  # minus the header
    assert len(got) == min(whole_lines, len(ticks))


def test_cuts_at_several_offsets_including_member_boundaries(recorded, tmp_path):
    raw, ticks, header_end = recorded
    for cut in (header_end, header_end + 1, len(raw) // 2, len(raw) - 30, len(raw) - 1):
        snap, warnings = _read_cut(tmp_path, raw[:cut])
        assert len(warnings) == 1, cut
        assert [t.to_line() for t in snap.ticks] == ticks[: len(snap.ticks)]
    snap, warnings = _read_cut(tmp_path, raw)
    assert warnings == [] and len(snap) == 30


def test_a_cut_inside_the_header_is_an_error(recorded, tmp_path):
    raw, _, header_end = recorded
    for cut in (1, 2, 10, header_end // 2):
        with pytest.raises(SnapshotError) as info:
            _read_cut(tmp_path, raw[:cut])
        assert "cut.snap.jsonl.gz" in str(info.value) and "\n" not in str(info.value)
    # only the gzip trailer missing: the header is whole, no tick follows
    snap, warnings = _read_cut(tmp_path, raw[:header_end - 1])
    assert len(snap) == 0 and len(warnings) == 1 and "no ticks" in warnings[0]


@pytest.mark.parametrize("tail", [b"garbage!", b"\x1f\x8b\x08\x00garbage", b"\n\n", b"{\"tick\": 99}\n"])
def test_garbage_at_the_end_keeps_every_tick_with_one_warning(recorded, tmp_path, tail):
    raw, ticks, _ = recorded
    snap, warnings = _read_cut(tmp_path, raw + tail)
    assert len(warnings) == 1
    assert [t.to_line() for t in snap.ticks] == ticks


def test_corrupt_bytes_in_the_middle_read_to_the_damage(recorded, tmp_path):
    raw, ticks, header_end = recorded
    damaged = bytearray(raw)
    mid = (header_end + len(raw)) // 2
    damaged[mid:mid + 40] = b"\x00" * 40
    snap, warnings = _read_cut(tmp_path, bytes(damaged))
    assert len(warnings) == 1
    got = [t.to_line() for t in snap.ticks]
    assert 0 < len(got) < len(ticks) and got == ticks[: len(got)]


def test_a_gunzipped_snapshot_reads_too(recorded, tmp_path):
    raw, ticks, _ = recorded
    plain, _ = decompress_members(raw)
    snap, warnings = _read_cut(tmp_path, plain)
    assert warnings == [] and [t.to_line() for t in snap.ticks] == ticks


@pytest.mark.parametrize("content, needle", [
    (b"", "empty"),
    (b"hello world\n", "not gzip"),
    (gzip.compress(b"just some text\n"), "not a consistnav-bt snapshot header"),
    (gzip.compress(b'{"format": "consistnav-bt-snapshot", "version": 3}\n'), "version 3"),
    (gzip.compress(b'{"format": "consistnav-bt-snapshot", "version": 1, "tree": {"nodes": 3}}\n'), "malformed"),
    (gzip.compress(b"no newline"), "no header line"),
    # a header whose children point back up: replaying it would walk the cycle for ever
    (gzip.compress(b'{"format": "consistnav-bt-snapshot", "version": 1, "tree": {"nodes": ['
                   b'{"id": 0, "name": "a", "children": [1]}, {"id": 1, "name": "b", "children": [0]}]}}\n'),
     "not a later node id (a cycle"),
    (gzip.compress(b'{"format": "consistnav-bt-snapshot", "version": 1, "tree": {"nodes": ['
                   b'{"id": 0, "name": "a", "children": [1, 2]}, {"id": 1, "name": "b", "children": [2]},'
                   b' {"id": 2, "name": "c"}]}}\n'), "node 2 is a child of both node 0 and node 1"),
    (gzip.compress(b'{"format": "consistnav-bt-snapshot", "version": 1, "tree": {"nodes": ['
                   b'{"id": 0, "name": "a"}, {"id": 1, "name": "b"}]}}\n'), "node 1 has no parent"),
])
def test_a_file_that_is_not_a_snapshot_is_a_one_line_error(tmp_path, content, needle):
    p = tmp_path / "bad.snap.jsonl.gz"
    p.write_bytes(content)
    with pytest.raises(SnapshotError) as info:
        read_snapshot(p)
    msg = str(info.value)
    # the place is the line of the JSON Lines text (1: the header)
    assert msg.startswith(str(p) + ":1: error[") and needle in msg and "\n" not in msg


def test_a_missing_file_is_a_one_line_error(tmp_path):
    with pytest.raises(SnapshotError, match=r"no such file") as info:
        read_snapshot(tmp_path / "nope.gz")
    assert str(tmp_path / "nope.gz") in str(info.value)


def test_a_killed_recorder_leaves_no_file_under_the_final_name_and_a_readable_partial(tmp_path):
    path = tmp_path / "killed.snap.jsonl.gz"
    script = textwrap.dedent(f"""
        import os, sys
        sys.path.insert(0, {str(ROOT)!r})
        import py_trees
        from consistnav_bt.engine import blackboard
        from consistnav_bt.debug.recorder import SnapshotRecorder
        tree = py_trees.trees.BehaviourTree(py_trees.composites.Sequence("s", memory=False,
            children=[py_trees.behaviours.Success("a"), py_trees.behaviours.Failure("b")]))
        blackboard.reset()
        rec = SnapshotRecorder({str(path)!r}, tree, flush_every=10, flush_seconds=1e9).attach()
        for step in range(37):
            blackboard.storage()["/obs/step"] = step
            tree.tick()
        os._exit(9)  # no close(), no atexit: as if killed
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 9, proc.stderr
    assert not path.exists()  # the final name is only ever a whole file
    (partial,) = tmp_path.glob("killed.snap.jsonl.gz.part*")
    warnings = []
    snap = read_snapshot(partial, on_warning=warnings.append)
    assert len(snap) == 30 and len(warnings) == 1 and "no end line" in warnings[0]
    assert snap.ticks[-1].status == "FSF"


def test_a_closed_recorder_renames_its_partial_file_and_discard_leaves_nothing(tmp_path):
    tree = py_trees.trees.BehaviourTree(py_trees.behaviours.Success("a"))
    blackboard.reset()
    rec = SnapshotRecorder(tmp_path / "ep.snap.jsonl.gz", tree).attach()
    tree.tick()
    assert rec.partial_path.exists() and not rec.path.exists()
    rec.close()
    assert rec.path.exists() and not rec.partial_path.exists()
    assert len(read_snapshot(rec.path)) == 1
    gone = SnapshotRecorder(tmp_path / "gone.snap.jsonl.gz", tree).attach()
    tree.tick()
    gone.discard()
    assert list(tmp_path.iterdir()) == [rec.path]


def test_bytes_per_tick_of_the_benchmark_tree_stay_small(tmp_path):
    """The size half of the benchmark, as a test (timing stays in the benchmark itself)."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from benchmarks.bench_snapshots import measure

    r = measure(ticks=200, block=50, path=tmp_path / "bench.snap.jsonl.gz")
    assert r["ticks_recorded"] == 200
    assert r["bytes_per_tick"] < 600, r
    snap = read_snapshot(tmp_path / "bench.snap.jsonl.gz")
    assert snap.warning is None and len(snap) == 200 and len(snap.nodes) == r["nodes"] >= 35
    assert not math.isnan(r["overhead"])


# -- speed: the fast paths give the same summaries, and unneeded summaries are skipped ---------
class Mode(__import__("enum").IntEnum):
    A = 1


class Label(str):
    pass


@dataclasses.dataclass(frozen=True)
class Frozen:
    xy: tuple
    name: str = "f"


@dataclasses.dataclass
class WithArrays:
    pos: np.ndarray
    rows: list
    score: float = float("nan")
    nested: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class SnapDataclass:
    a: int = 1

    def snapshot(self):
        return {"a": self.a, "np": np.int64(4)}


class Plain:
    def __init__(self):
        self.x = 1


class InstanceSnapshot:
    def __init__(self):
        self.snapshot = lambda: {"from": "instance"}


def _reference_summarise(value, depth=0):
    """The rules of consistnav_bt.debug.summary's docstring, written as one chain of
    ``isinstance`` tests for any value: the reference the package's per-type handler table
    is checked against (it was the package's own implementation before the table)."""
    from consistnav_bt.debug import summary as sm
    from consistnav_bt.debug.jsonsafe import json_float, json_safe

    if isinstance(value, (bool, int, str, type(None))):
        if isinstance(value, str) and len(value) > sm.MAX_STR:
            return value[:sm.MAX_STR] + "..."
        return value
    if isinstance(value, float):
        return json_float(float(value))
    if isinstance(value, np.ndarray):
        return sm.array_summary(value)
    if isinstance(value, np.generic):
        return _reference_summarise(value.item(), depth)
    if depth >= sm.MAX_DEPTH:
        return {"$type": type(value).__name__}
    snap = getattr(value, "snapshot", None)
    if callable(snap) and not isinstance(value, type):
        try:
            return {"$type": type(value).__name__, "snapshot": json_safe(snap())}
        except Exception as exc:  # noqa: BLE001
            return {"$type": type(value).__name__, "error": f"snapshot() raised {type(exc).__name__}: {exc}"[:sm.MAX_STR]}
    if isinstance(value, (list, tuple)):
        if len(value) <= sm.MAX_ITEMS:
            return [_reference_summarise(v, depth + 1) for v in value]
        return {"$type": "list", "len": len(value),
                "head": [_reference_summarise(v, depth + 1) for v in value[:3]],
                "tail": [_reference_summarise(v, depth + 1) for v in value[-2:]]}
    if isinstance(value, dict):
        out = {}
        for i, (k, v) in enumerate(value.items()):
            if i == sm.MAX_KEYS:
                out["$more"] = len(value) - sm.MAX_KEYS
                break
            out[str(k)] = _reference_summarise(v, depth + 1)
        return out
    if dataclasses.is_dataclass(value):
        out = {"$type": type(value).__name__}
        for f in dataclasses.fields(value):
            out[f.name] = _reference_summarise(getattr(value, f.name, None), depth + 1)
        return out
    return {"$type": type(value).__name__}


def _generic_summarise(value):
    return _reference_summarise(value)


def _reference_json_safe(value, depth=0):
    """jsonsafe.json_safe as it was before its fast path (the reference)."""
    from consistnav_bt.debug import jsonsafe
    from consistnav_bt.debug import summary as sm
    if isinstance(value, (bool, int, str, type(None))):
        return value
    if isinstance(value, float):
        return jsonsafe.json_float(float(value))
    if isinstance(value, np.generic):
        return _reference_json_safe(value.item(), depth)
    if depth >= sm.MAX_DEPTH + 2:
        return {"$type": type(value).__name__}
    if isinstance(value, (list, tuple)):
        if len(value) > jsonsafe.MAX_SAFE_ITEMS:
            return sm.list_summary(value, depth)
        return [_reference_json_safe(v, depth + 1) for v in value]
    if isinstance(value, dict):
        return {str(k): _reference_json_safe(v, depth + 1) for k, v in value.items()}
    if isinstance(value, np.ndarray) and value.size <= jsonsafe.MAX_SAFE_ITEMS and value.dtype.kind in "biuf":
        return jsonsafe._json_list(value.tolist())
    return _generic_summarise_at(value, depth + 1)


def _generic_summarise_at(value, depth):
    from consistnav_bt.debug import summary as sm
    return sm._summarise(value, depth)


SPECIAL_VALUES = [
    Mode.A, Label("x" * 300), np.str_("np"), np.float32(1.5), np.float64("nan"), np.int8(-3), np.bool_(False),
    np.array([1.0, np.inf, 2.0]), np.array([[1.0, np.nan], [3.0, 4.0]]), np.arange(6, dtype=np.int16),
    np.array(2.5), np.array([True, False]), np.zeros(0), np.array(["a", "b"]), np.ones(40, dtype=np.float32),
    Frozen((1, 2)), WithArrays(np.array([1.0, 2.0]), [Frozen((3,))], nested={"k": [1, (2, 3)]}),
    SnapDataclass(), Plain(), InstanceSnapshot(), Broken(), Spec, Plain, int, object(),
    {i: i for i in range(40)}, {1: {2: {3: {4: {5: {6: [7]}}}}}}, [[[[[[[1]]]]]]], (1, "a", None, 2.5),
    [float("inf"), -0.0, 1e300, True, None], list(range(30)), tuple(range(9)), "s", "", 0, -1, 1.25,
    [Mode.A, Label("y"), np.float64(3.0)], {"a": Plain(), "b": np.arange(3.0)},
]


@pytest.mark.parametrize("value", SPECIAL_VALUES, ids=lambda v: type(v).__name__)
def test_the_per_type_table_gives_the_generic_rules_summary(value):
    fast, generic = summarise(value), _generic_summarise(value)
    assert json.dumps(fast, sort_keys=True) == json.dumps(generic, sort_keys=True)


@settings(max_examples=200, deadline=None)
@given(json_values)
def test_fast_summaries_and_json_safe_equal_the_references(value):
    from consistnav_bt.debug.jsonsafe import json_safe
    assert json.dumps(summarise(value)) == json.dumps(_generic_summarise(value))
    assert json.dumps(json_safe(value)) == json.dumps(_reference_json_safe(value))


def test_json_safe_of_special_values_equals_the_reference():
    from consistnav_bt.debug.jsonsafe import json_safe
    for value in SPECIAL_VALUES + [[SPECIAL_VALUES], {"rows": [[np.int64(1), 0.5, "low"]] * 3}]:
        assert json.dumps(json_safe(value), sort_keys=True) == json.dumps(_reference_json_safe(value), sort_keys=True)


def test_candidate_memory_counts_its_mutations_and_nothing_else():
    from consistnav_bt.algo.memory import CandidateMemory

    mem = CandidateMemory()
    revs = [mem.snapshot_revision]

    def bumped():
        revs.append(mem.snapshot_revision)
        return revs[-1] > revs[-2]

    mem.update(np.array([[1.0, 2.0], [4.0, 4.0]]), np.array([True, True]), np.array([0.8, 0.7]),
               np.array([0.3, 0.2]), t=0)
    assert bumped()
    for read in (lambda: mem.snapshot(), lambda: mem.ranked(0), lambda: mem.viable(0), lambda: mem.row(0),
                 lambda: mem.window(0), lambda: mem.tiers(), lambda: mem.top_viable(0), lambda: mem.dock_of(0),
                 lambda: mem.is_viable(0, 0), lambda: mem.priority(0), lambda: len(mem)):
        read()
        assert not bumped()
    mem.observe_agent(np.array([50.0, 50.0]), 1)  # near no candidate: nothing written
    assert not bumped()
    for mutate in (lambda: mem.observe_agent(np.array([1.0, 2.0]), 1), lambda: mem.refresh(2),
                   lambda: mem.reset_window(0), lambda: mem.mark_verified(0, 2),
                   lambda: mem.set_dock(0, np.array([1.5, 2.0])), lambda: mem.set_dock(0, None),
                   lambda: mem.penalize(0, 0.5, 3), lambda: mem.mark_failed(1, 3),
                   lambda: mem.update(np.zeros((0, 2)), np.zeros(0, bool), np.zeros(0), np.zeros(0), t=4)):
        mutate()
        assert bumped()
    assert mem.snapshot()["size"] == 2 and mem.row(1)["f"] == 1  # behaviour as before


class Counted:
    """A snapshot() object that counts its calls; ``snapshot_revision`` like the candidate memory."""

    def __init__(self, with_revision=True):
        self.rows = [[0, 0.5]]
        self.calls = 0
        if with_revision:
            self.snapshot_revision = 0

    def touch(self, same_table=False):
        if not same_table:
            self.rows.append([len(self.rows), 0.5])
        if hasattr(self, "snapshot_revision"):
            self.snapshot_revision += 1

    def snapshot(self):
        self.calls += 1
        return {"rows": [list(r) for r in self.rows]}


def test_snapshot_is_called_only_when_the_revision_moves():
    tracker = ChangeTracker()
    obj, legacy = Counted(), Counted(with_revision=False)
    store = {"/memory/pcm": obj, "/memory/legacy": legacy}
    changes = []
    for t in range(20):
        if t % 4 == 1:
            obj.touch()
            legacy.touch()
        if t % 4 == 3:
            obj.touch(same_table=True)  # mutated back to the same table: not a change
        changed, _ = tracker.diff(store)
        changes.append("/memory/pcm" in changed)
        assert ("/memory/legacy" in changed) == changes[-1]  # same changes without the counter
    assert changes == [True] + [t % 4 == 1 for t in range(1, 20)]
    assert obj.calls == 1 + 5 + 5  # the baseline, then once per revision: not on the 9 still ticks
    assert legacy.calls == 20      # without the counter, every tick
    assert tracker.snapshots == obj.calls + legacy.calls


def test_equal_new_scalars_and_tuples_are_not_resummarised():
    tracker = ChangeTracker()
    store = {"/a/int": 1000, "/a/float": float("nan"), "/a/str": "x" * 300, "/a/tup": (1, 2.5, "a"),
             "/a/flag": True}
    tracker.diff(store)
    base = tracker.summaries
    for _ in range(5):  # new objects with equal values each time
        store["/a/int"] = int("1000")
        store["/a/float"] = float("nan")  # NaN equals NaN here (as its summary "NaN" does)
        store["/a/str"] = "".join(["x"] * 300)
        store["/a/tup"] = tuple([1, 2.5, "a"])
        assert tracker.diff(store) == ({}, [])
    assert tracker.summaries == base
    store["/a/tup"] = (1, 2.5, "b")
    store["/a/flag"] = 1  # an int equal to True is another value: its summary is compared
    changed, _ = tracker.diff(store)
    assert changed == {"/a/tup": [1, 2.5, "b"]}


def test_the_shipped_tree_records_every_change_with_few_wasted_summaries(tmp_path):
    """The deterministic proxy of the overhead bound (timing stays in the benchmark).

    The shipped executive on the harness with ~200 candidates: every recorded pcm table is
    the memory's own snapshot() at that tick (nothing lost), and the recorder computes few
    summaries it then finds unchanged (at most 5 a tick, of ~30 keys; 3.7 now).
    """
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from benchmarks.bench_snapshots import crowded_script
    from consistnav_bt.debug.jsonsafe import json_safe
    from consistnav_bt.stack.harness import Harness
    from consistnav_bt.tree import compile_file

    compiled = compile_file(ROOT / "trees" / "consistnav.yaml")
    path = tmp_path / "shipped.snap.jsonl.gz"
    truth = []
    with SnapshotRecorder(path, compiled, post_tick=False) as rec:
        def on_tick(step, store):
            rec.on_tick(step, store)
            pcm = store.get("/memory/pcm")
            truth.append(json.loads(json.dumps(json_safe(pcm.snapshot()))) if pcm is not None else None)
        result = Harness(crowded_script()).run(compiled, max_steps=120, on_tick=on_tick)
    tracker = rec._tracker
    snap = read_snapshot(path)
    assert snap.warning is None and len(snap) == result.steps == 120
    assert len(blackboard.storage()["/memory/pcm"]) >= 150
    recorded = sum(len(t.changed) for t in snap.ticks)
    wasted = tracker.summaries - recorded
    assert 0 <= wasted <= 5 * len(snap), (tracker.summaries, recorded)
    current = None
    for tick, table in zip(snap.ticks, truth):
        if "/memory/pcm" in tick.changed:
            current = tick.changed["/memory/pcm"]["snapshot"]
        assert current == table, tick.index
    keys = len(snap.ticks[0].changed)
    assert keys >= 25 and recorded / len(snap) < keys * 0.6  # most keys are not re-recorded


# -- fast paths equal the generic rules -------------------------------------------------------
def _reference_memory_snapshot(mem, k=5):
    """CandidateMemory.snapshot() as it was written before its fast path: row by row, numpy scalars."""
    from consistnav_bt.algo.memory import TIER_NAMES, confidence_tier

    cols = ["id", "x", "y", "c_hat", "s", "m_plus", "m_minus", "n", "iota_bar", "pi", "tier", "f", "u"]
    n = len(mem)
    if n == 0:
        return {"size": 0, "columns": cols, "rows": []}
    d = mem._data
    pi = d["pi"][:n]
    top = np.argsort(-pi, kind="stable")[:k]
    rows = []
    for i in top:
        rows.append([int(i), round(float(d["mu"][i, 0]), 3), round(float(d["mu"][i, 1]), 3),
                     round(float(d["c_hat"][i]), 3), round(float(d["s"][i]), 3),
                     int(d["m_plus"][i]), int(d["m_minus"][i]), round(float(d["n"][i]), 3),
                     round(float(d["iota_bar"][i]), 3), round(float(pi[i]), 3),
                     TIER_NAMES[int(confidence_tier(d["c_hat"][i]))], int(d["f"][i]), int(d["u"][i])])
    return {"size": n, "columns": cols, "rows": rows}


def _strict(value):
    """A value's JSON text with its Python types spelt out (1 vs 1.0 vs True, -0.0 vs 0.0)."""
    return json.dumps(value, default=repr) + repr(value)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), steps=st.integers(0, 12), k=st.integers(0, 12))
def test_fast_memory_snapshot_equals_the_row_by_row_table(seed, steps, k):
    from consistnav_bt.algo.memory import CandidateMemory

    rng = np.random.default_rng(seed)
    mem = CandidateMemory(capacity=4)
    for t in range(steps):
        m = int(rng.integers(0, 9))
        # positions on a coarse grid, so several candidates share scores (ties in pi)
        pos = rng.integers(-4, 5, (m, 2)) * 1.5 + rng.choice([0.0, 0.0005, -0.0004], (m, 2))
        mem.update(pos, rng.uniform(size=m) < 0.7, rng.choice([0.3, 0.6, 0.9], m), rng.uniform(0, 1, m), t)
        if len(mem) and rng.uniform() < 0.3:
            i = int(rng.integers(0, len(mem)))
            mem.mark_failed(i, t)
        if len(mem) and rng.uniform() < 0.3:
            mem.penalize(int(rng.integers(0, len(mem))), float(rng.uniform()), t)
        mem.observe_agent(rng.uniform(-6, 6, 2), t)
        assert _strict(mem.snapshot(k)) == _strict(_reference_memory_snapshot(mem, k))
    assert _strict(mem.snapshot()) == _strict(_reference_memory_snapshot(mem))


def test_fast_memory_snapshot_equals_the_row_by_row_table_on_odd_values():
    from consistnav_bt.algo.memory import CandidateMemory

    mem = CandidateMemory()
    mem.update(np.arange(20.0).reshape(10, 2), np.ones(10, bool), np.full(10, 0.6), np.zeros(10), 0)
    d, n = mem._data, len(mem)
    d["pi"][:n] = [0.5, 0.5, -0.0, 0.0, np.inf, -np.inf, 0.5, 1e-4, -0.0004, 0.5]  # ties, signed zeros, infinities
    d["mu"][:n, 0] = [np.nan, 1e16, -1e-9, 2.0005, 2.0015, 0.0, -0.0, 3.14159, 1e300, 7.0]
    d["c_hat"][:n] = [0.0, 0.39999, 0.4, 0.69999, 0.7, 1.0, np.nan, 0.5, 0.9, 0.1]
    d["m_plus"][:n] = [2.7, -1.5, 0.0, 3.0, 1e6, 5.0, 1.0, 0.999, 2.0, 4.0]
    d["u"][:n] = [-1, 2 ** 40, 0, 5, 6, 7, 8, 9, 10, 11]
    for k in (0, 1, 3, 5, 10, 20):
        assert _strict(mem.snapshot(k)) == _strict(_reference_memory_snapshot(mem, k))


def _executive_state_objects():
    """The small dataclasses the executive keeps on the blackboard, with varied field values."""
    from consistnav_bt.algo.executive import Pursuit
    from consistnav_bt.algo.memory import CandidateMemory
    from consistnav_bt.algo.stability import RecoveryState, SpinBudget, StallTracker
    from consistnav_bt.interfaces import Detection, Frontier

    rec = RecoveryState()
    rec.start(12, np.array([1.0, np.nan]), 3, float("inf"))
    rec.finish("escaped", 20)
    mem = CandidateMemory()
    mem.update(np.arange(14.0).reshape(7, 2), np.ones(7, bool), np.full(7, 0.6), np.zeros(7), 0)
    mem._data["mu"][2, 0] = np.nan  # a non-finite value in the table: "NaN" in the summary
    return [
        mem, CandidateMemory(),
        SpinBudget(), SpinBudget(2, np.array([1.0, 2.0, 0.5]), 1), SpinBudget(0, np.array([np.inf, 0.0, -0.0]), 0),
        StallTracker(), StallTracker(3, 4, 2.5, np.array([0.0, 1.0, 3.14]), 7, "APPROACH" * 40, 2),
        RecoveryState(), rec, RecoveryState(subgoal=np.arange(40.0), requested="stall"),
        Pursuit(), Pursuit(5, 2.0, 1.5, float("nan"), 3, 4, 9), Pursuit(np.int64(5), np.float64(2.0)),
        Frontier(np.array([3.0, -1.0]), 20, 0.5, float("inf")), Frontier(np.zeros(0), 0),
        Detection("chair", 0.9, (0, 1, 2, 3), 0.4, np.zeros((4, 5), bool), np.array([1.5, 2.5]), 3.0, 7),
        Detection("x" * 250, float("-inf"), [0, 1, 2, 3], mask=None, position=None),
        [Frontier(np.array([1.0, 2.0]), 3), Frontier(np.array([4.0, 5.0]), 6, 0.1, 2.0)] * 5,
    ]


@pytest.mark.parametrize("value", _executive_state_objects(), ids=lambda v: type(v).__name__)
def test_fast_dataclass_summaries_of_the_executive_state_equal_the_generic_rule(value):
    assert _strict(summarise(value)) == _strict(_generic_summarise(value))


def test_a_dataclass_field_that_is_not_set_takes_the_generic_path():
    @dataclasses.dataclass
    class Lazy:
        a: int = 1
        b: float = dataclasses.field(init=False)

    value = Lazy()
    assert summarise(value) == {"$type": "Lazy", "a": 1, "b": None} == _generic_summarise(value)
    value.b = 2.5
    assert summarise(value) == {"$type": "Lazy", "a": 1, "b": 2.5}


@dataclasses.dataclass
class Holder:
    a: object = None
    b: object = None


def _has_nan(v) -> bool:
    """True if ``v`` holds a NaN anywhere (NaN != NaN, so a copy of it never compares equal)."""
    if isinstance(v, float):
        return v != v
    if isinstance(v, dict):
        return any(_has_nan(x) for x in v.values())
    if isinstance(v, (list, tuple)):
        return any(_has_nan(x) for x in v)
    return False


@settings(max_examples=300, deadline=None)
@given(json_values, json_values)
def test_equal_content_tokens_mean_equal_summaries(v, w):
    from consistnav_bt.debug.changes import content_token

    summarise(Holder())  # the class gets its field-name handler
    for make in (lambda x: Holder(x, [x]), lambda x: {"k": x, "l": [x, {"m": x}]}):
        x, y = make(v), make(w)
        tx, ty = content_token(x), content_token(y)
        if tx is not None and tx == ty:
            assert summarise(x) == summarise(y)
        copy = make(json.loads(json.dumps(v))) if tx is not None else None
        if copy is not None and content_token(copy) is not None and _strict(v) == _strict(json.loads(json.dumps(v))):
            assert content_token(copy) == tx or _has_nan(v)  # the same content: the same token (NaN aside)


def test_content_token_covers_plain_contents_only():
    from consistnav_bt.debug.changes import TOKEN_ITEMS, content_token

    summarise(Holder())
    assert content_token(Holder(1, "a")) == content_token(Holder(1, "a")) is not None
    assert content_token(Holder(1, "a")) != content_token(Holder(1, "b"))
    assert content_token(Holder([1, 2], None)) != content_token(Holder({"1": 2}, None))  # list vs dict
    assert content_token({"a": 1}) != content_token(Holder("a", 1))
    for not_plain in (np.array([1.0]), np.float64(1.0), object(), Plain(), {1: 2}, list(range(TOKEN_ITEMS + 1))):
        assert content_token(Holder(not_plain)) is None
    assert content_token({"a": np.int64(1)}) is None and content_token([1, 2]) is None
    assert content_token(SnapDataclass()) is None and content_token(Spec(1, 2.0)) is not None


def test_a_mutated_dataclass_is_recorded_and_a_still_one_is_not_resummarised():
    from consistnav_bt.algo.executive import Pursuit
    from consistnav_bt.algo.stability import RecoveryState

    tracker = ChangeTracker()
    rec, pursuit, counters = RecoveryState(), Pursuit(), {"failovers": 0}
    store = {"/guard/recovery": rec, "/exec/pursuit": pursuit, "/exec/counters": counters}
    tracker.diff(store)
    recorded = []
    for t in range(1, 13):
        if t == 3:
            rec.start(t, None, 2, 4.5)
        if t == 6:
            rec.finish("escaped", t)  # appends a dict to rec.episodes
        if t == 8:
            rec.episodes[-1]["outcome"] = "edited"  # an item edited in place is seen too
        if t % 4 == 0:
            pursuit.rank_hold += 1
        if t == 10:
            counters["failovers"] += 1
        before = tracker.summaries
        changed, _ = tracker.diff(store)
        for key, summary in changed.items():
            assert summary == summarise(store[key])
        recorded.append((t, sorted(changed)))
        if not changed:
            assert tracker.summaries == before  # nothing changed: no summary computed
    assert recorded == [(t, sorted(k for k, ts in (("/guard/recovery", (3, 6, 8)), ("/exec/pursuit", (4, 8, 12)),
                                                     ("/exec/counters", (10,))) if t in ts)) for t in range(1, 13)]


class _ReferenceTracker(ChangeTracker):
    """The change test as written before its inline paths: every key through _same_object /
    _new_object (equal scalars of the same type excepted, as then)."""

    def diff(self, store):
        now, changed = {}, {}
        for key, value in store.items():
            old = self._prev.get(key)
            if old is None:
                entry = (value, fingerprint(value, key), self.summary_of(value, key))
                changed[key] = entry[2]
                now[key] = entry
                continue
            if old[0] is value:
                entry, is_change = self._same_object(key, value, old)
            elif type(value) in (str, int, float, bool, type(None)) and type(old[0]) is type(value) and (
                    value == old[0] or (value != value and old[0] != old[0])):
                now[key] = (value, None, old[2])
                continue
            else:
                entry, is_change = self._new_object(key, value, old)
            now[key] = entry
            if is_change:
                changed[key] = entry[2]
        self._prev = now
        return changed, sorted(k for k in self._prev if k not in store)


class _Opaque:
    def __init__(self):
        self.x = 1


_scalar_or_object = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["a", "b", "x" * 201, "x" * 202]), st.sampled_from(["opaque", "revision", "snapshot", "same"]))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["/a", "/b"]), _scalar_or_object), min_size=1, max_size=30))
def test_inline_scalar_and_opaque_paths_record_what_the_general_rules_record(writes):
    fast, reference = ChangeTracker(), _ReferenceTracker()
    objects = {"/a": _Opaque(), "/b": _Opaque()}
    store = {"/a": 0, "/b": 0}
    assert fast.diff(store) == reference.diff(store)
    for key, value in writes:
        if value in ("opaque", "revision", "snapshot", "same"):
            obj = objects[key]
            if value == "revision":
                obj.revision = getattr(obj, "revision", 0) + 1  # now compared by its revision
            elif value == "snapshot":
                obj.snapshot = lambda obj=obj: {"x": obj.x}
                obj.x += 1
            elif value == "opaque":
                obj.x += 1  # an opaque object edited: not seen (identity only), either way
            value = obj
        elif isinstance(value, str) and value.startswith("x"):
            value = "".join(value)  # a new, equal or longer string object
        store[key] = value
        got, want = fast.diff(store), reference.diff(store)
        assert _strict(got) == _strict(want)
    assert fast.summaries == reference.summaries
