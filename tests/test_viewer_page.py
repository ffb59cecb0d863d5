"""Snapshot format version 2 (the frames level) and ``consistnav-bt view``, without a browser.

The page itself is tested in a real Chromium by ``test_viewer_browser.py``; here: what the
recorder writes at each level, that version 1 files still read, that the map deltas fold
back to the map, what ``view`` writes and refuses, and ``trial --frames`` end to end.
"""

from __future__ import annotations

import base64
import gzip
import json
import re

import cv2
import numpy as np
import pytest
from viewer_snapshots import ROOT, lookalike_script, record_harness

from consistnav_bt.cli import main
from consistnav_bt.debug import format as fmt
from consistnav_bt.debug import frames
from consistnav_bt.debug.expressions import matching_ticks
from consistnav_bt.debug.reader import read_snapshot
from consistnav_bt.debug.summary import summarise
from consistnav_bt.engine import blackboard
from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.stack.harness import Harness, crowded_script
from consistnav_bt.stack.mapping.occupancy import OccupancyMap
from consistnav_bt.viewer.page import page_data

V1_KEYS = {"tick", "step", "state", "action", "status", "changed", "removed"}


@pytest.fixture(scope="module")
def lookalike(tmp_path_factory):
    path = tmp_path_factory.mktemp("snap") / "lookalike.snap.jsonl.gz"
    return path, record_harness(path)


def record(episode, target, success, steps, final_state, cause) -> dict:
    """An episode record as the trial store writes it."""
    from consistnav_bt.trials.record import EpisodeRecord

    return EpisodeRecord(episode_id=episode, scene="s", scene_seed=1, target=target, seed=1, success=success,
                         steps=steps, max_steps=300, final_state=final_state, failure_cause=cause).to_dict()


def page_of(html_text: str) -> dict:
    m = re.search(r'<script type="application/json" id="viewer-data">(.*?)</script>', html_text, re.S)
    assert m, "the page holds no viewer data"
    return json.loads(m.group(1))


# -- the format ------------------------------------------------------------------------------

def test_the_header_is_version_2_with_each_leafs_params_and_keys(lookalike):
    from consistnav_bt.tree import compile_file

    _, snap = lookalike
    assert snap.version == 2 and snap.header["version"] == fmt.VERSION == 2
    assert snap.recording["frames"] is True and snap.recording["frame_width"] == frames.FRAME_WIDTH
    compiled = compile_file(ROOT / "trees" / "consistnav.yaml")
    live = fmt.tree_nodes(compiled.tree.root)
    assert len(live) == len(snap.nodes)
    leaves = 0
    for node, recorded in zip(live, snap.nodes):
        reads = tuple(getattr(type(node), "READS", ()))
        writes = tuple(getattr(type(node), "WRITES", ()))
        assert recorded.reads == reads and recorded.writes == writes, recorded.name
        params = getattr(node, "params", None) or {}
        assert (recorded.params or {}) == {k: summarise(v) for k, v in params.items()}, recorded.name
        leaves += bool(reads or writes)
    assert leaves > 30  # the shipped tree's leaves all declare keys
    assert sum(1 for n in snap.nodes if n.params) > 10


def test_without_frames_the_tick_lines_are_version_1s(tmp_path, lookalike):
    _, with_frames = lookalike
    plain = record_harness(tmp_path / "plain.snap.jsonl.gz", frames=False)
    assert plain.recording == {"frames": False}
    assert all(t.view is None for t in plain.ticks)
    with gzip.open(tmp_path / "plain.snap.jsonl.gz", "rt") as f:
        lines = [json.loads(x) for x in f][1:-1]
    assert all(set(line) <= V1_KEYS for line in lines)
    # the same episode: every tick equal but for the view
    assert [t.to_line() for t in plain.ticks] == [
        {k: v for k, v in t.to_line().items() if k != "view"} for t in with_frames.ticks]


def test_a_version_1_file_still_reads_and_views(tmp_path, lookalike):
    path, snap = lookalike
    with gzip.open(path, "rt") as f:
        rows = [json.loads(x) for x in f]
    header = dict(rows[0], version=1)
    header.pop("recording")
    for node in header["tree"]["nodes"]:
        for k in ("params", "reads", "writes"):
            node.pop(k, None)
    ticks = [{k: v for k, v in r.items() if k != "view"} for r in rows[1:]]
    v1 = tmp_path / "v1.snap.jsonl.gz"
    v1.write_bytes(gzip.compress("".join(json.dumps(r) + "\n" for r in [header] + ticks).encode()))
    old = read_snapshot(v1)
    assert old.version == 1 and old.warning is None and old.recording == {"frames": False}
    assert [t.state for t in old.ticks] == [t.state for t in snap.ticks]
    assert old.nodes[5].params is None and old.nodes[5].reads == ()
    out = tmp_path / "v1.html"
    assert main(["view", str(v1), "-o", str(out)]) == 0
    data = page_of(out.read_text())
    assert data["header"]["version"] == 1 and len(data["ticks"]) == len(snap.ticks)


def test_frames_level_views_hold_the_frame_and_its_boxes(lookalike):
    _, snap = lookalike
    views = [t.view for t in snap.ticks]
    assert all(v is not None and "frame" in v for v in views)  # a new /obs/rgb every tick
    img = cv2.imdecode(np.frombuffer(base64.b64decode(views[10]["frame"]), np.uint8), cv2.IMREAD_COLOR)
    cam = Harness.camera  # the harness's camera is 4 x 3: narrower than 160, kept as it is
    assert img.shape == (cam.height, cam.width, 3)
    # the harness detects both sofas once near: boxes follow /perception/detections
    counts = [len(v["boxes"]) for v in views]
    assert max(counts) >= 1 and all(len(b) == 6 for v in views for b in v["boxes"])


def test_a_real_frame_is_a_160_pixel_jpeg():
    rgb = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    rgb[:, :, 0] = 200  # a red cast the JPEG must keep in the R channel (RGB in, BGR for OpenCV)
    text, w, h = frames.encode_frame(rgb)
    img = cv2.imdecode(np.frombuffer(base64.b64decode(text), np.uint8), cv2.IMREAD_COLOR)
    assert (w, h) == (160, 120) and img.shape == (120, 160, 3)
    assert abs(float(img[:, :, 2].mean()) - 200) < 12   # OpenCV decodes BGR: index 2 is red
    assert frames.encode_frame(np.zeros((3, 4), np.float32)) is None


def test_every_candidate_and_every_frontier_is_kept(tmp_path):
    script = crowded_script(40)
    script.frontiers = [(30.0 + i, float(i)) for i in range(12)]
    snap = record_harness(tmp_path / "crowded.snap.jsonl.gz", script=script, max_steps=20)
    pcm = blackboard.storage()["/memory/pcm"]
    table = frames.candidates_at(snap.ticks, len(snap.ticks) - 1)
    assert table["size"] == len(pcm) > 40 and len(table["rows"]) == len(pcm)
    assert table == frames.candidate_table(pcm)
    assert table["columns"] == list(frames.CANDIDATE_COLUMNS)
    # the whole table once, then only the rows that changed or are new
    parts = [t.view["candidates"] for t in snap.ticks if t.view and "candidates" in t.view]
    assert parts[0]["full"] is True and not any(p.get("full") for p in parts[1:])
    assert sum(len(p["rows"]) for p in parts[1:]) < len(parts[1:]) * len(pcm) / 4
    # the blackboard summary keeps only the top five rows and the list's head and tail
    summary = snap.blackboard_at(len(snap.ticks) - 1)
    assert len(summary["/memory/pcm"]["snapshot"]["rows"]) == 5
    assert summary["/map/frontiers"]["$type"] == "list" and summary["/map/frontiers"]["len"] == 12
    first = next(t.view["frontiers"] for t in snap.ticks if t.view and "frontiers" in t.view)
    assert [r[:2] for r in first] == [[30.0 + i, float(i)] for i in range(12)]


def test_the_candidate_rows_fold_to_the_memory_at_every_tick(tmp_path):
    """Every tick, the table folded from the recorded rows equals the memory's whole table."""
    from consistnav_bt.debug.recorder import SnapshotRecorder
    from consistnav_bt.tree import compile_file

    compiled = compile_file(ROOT / "trees" / "consistnav.yaml")
    path = tmp_path / "fold.snap.jsonl.gz"
    expected = []
    with SnapshotRecorder(path, compiled, post_tick=False, frames=True) as rec:
        def hook(step, store):
            rec.on_tick(step, store)
            expected.append(frames.candidate_table(store["/memory/pcm"]))
        Harness(crowded_script(60)).run(compiled, max_steps=40, on_tick=hook)
    snap = read_snapshot(path)
    for n in range(len(snap.ticks)):
        assert frames.candidates_at(snap.ticks, n) == expected[n], n


def test_cells_pack_four_to_a_byte_and_back():
    rng = np.random.default_rng(3)
    for n in (1, 3, 4, 5, 17, 1000):
        cells = rng.integers(0, 3, n).astype(np.uint8)
        assert np.array_equal(frames.unpack_cells(frames.pack_cells(cells), n), cells)
    # the documented layout: cell k in bits 2*(k%4), low bits first
    assert base64.b64decode(frames.pack_cells(np.array([1, 2, 0, 2, 1]))) == bytes([1 | 2 << 2 | 2 << 6, 1])


def _coarse(occ: OccupancyMap, f: int) -> np.ndarray:
    h, w = occ.shape
    return frames.coarse_cells(occ, f, (0, h, 0, w))


def test_the_map_deltas_fold_back_to_the_map():
    """Depth frames from random poses, collisions marked: after each update the folded
    deltas equal the whole map reduced to 0.1 m cells (each cell: any occupied, else any
    explored)."""
    cam = CameraSpec()
    occ = OccupancyMap(resolution=0.05, size_m=12.0)
    rng = np.random.default_rng(7)
    deltas = frames.MapDeltas()
    grid, cells = None, None
    for step in range(25):
        pose = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)])
        depth = rng.uniform(0.6, 4.0, (cam.height, cam.width)).astype(np.float32)
        depth[rng.uniform(size=depth.shape) < 0.2] = np.nan
        occ.update(depth, pose, cam)
        if step % 5 == 4:
            occ.mark_blocked(pose[None, :2] + 0.3)
        view: dict = {}
        deltas.capture(occ, view)
        if "grid" in view:
            grid = view["grid"]
            cells = np.zeros(grid["shape"], np.uint8)
        if "map" in view:
            frames.apply_map(cells, view["map"])
        expected = _coarse(occ, 2)
        assert np.array_equal(cells, expected), step
    assert grid["cell"] == pytest.approx(0.1) and grid["shape"] == [120, 120]
    assert np.count_nonzero(cells == frames.OCCUPIED) > 0 and np.count_nonzero(cells == frames.FREE) > 0
    view = {}
    deltas.capture(occ, view)
    assert view == {}  # nothing changed: nothing written


# -- the page ---------------------------------------------------------------------------------

def test_view_writes_one_self_contained_page(tmp_path, lookalike, capsys):
    path, snap = lookalike
    out = tmp_path / "ep.html"
    assert main(["view", str(path), "-o", str(out), "--when", "state == VERIFY"]) == 0
    text = out.read_text(encoding="utf-8")
    # nothing fetched: no external script, style, image or font
    assert not re.search(r"<(script|link|img|iframe)[^>]*\s(src|href)\s*=", text, re.I)
    assert "@import" not in text and "url(" not in text
    assert "function Viewer(" in text and ".tree ul" in text  # the script and style are inline
    data = page_of(text)
    assert data["ticks"] == [t.to_line() for t in snap.ticks]
    assert data["header"]["tree"]["nodes"] == snap.header["tree"]["nodes"]
    assert data["when"] == {"expr": "state == VERIFY", "ticks": matching_ticks(snap, "state == VERIFY")}
    assert data["when"]["ticks"] and data["warning"] is None and data["complete"] is True
    assert "wrote" in capsys.readouterr().err


def test_a_string_that_closes_the_script_element_cannot(tmp_path, lookalike):
    path, snap = lookalike
    data = page_data(snap)
    data["title"] = "x</script><script>alert(1)</script>"
    data["ticks"][0]["changed"]["/episode/id"] = "</script><!-- <script>"
    from consistnav_bt.viewer.page import render_page

    text = render_page(data)
    assert text.count("</script>") == 3  # the data element, the script, the boot script
    assert page_of(text)["ticks"][0]["changed"]["/episode/id"] == "</script><!-- <script>"


def test_a_truncated_snapshot_gives_a_page_for_the_ticks_it_holds(tmp_path, lookalike, capsys):
    path, snap = lookalike
    raw = path.read_bytes()
    cut = tmp_path / "cut.snap.jsonl.gz"
    cut.write_bytes(raw[: len(raw) // 2])
    held = read_snapshot(cut)
    assert 0 < len(held.ticks) < len(snap.ticks)
    out = tmp_path / "cut.html"
    assert main(["view", str(cut), "-o", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len([e for e in err if "warning[snapshot-damaged]" in e]) == 1
    data = page_of(out.read_text())
    assert data["warning"] == held.warning and f"read ticks 0..{len(held.ticks) - 1}" in data["warning"]
    assert len(data["ticks"]) == len(held.ticks) and data["complete"] is False


@pytest.mark.parametrize("header, code", [
    (b'{"format": "consistnav-bt-snapshot", "version": 3, "tree": {"nodes": []}}\n', "snapshot-version"),
    (b'{"format": "consistnav-bt-snapshot", "version": "2"}\n', "snapshot-version"),
    (b"plain text\n", "not-a-snapshot"),
])
def test_a_file_view_cannot_read_is_one_line_exit_1(tmp_path, capsys, header, code):
    bad = tmp_path / "bad.snap.jsonl.gz"
    bad.write_bytes(gzip.compress(header))
    out = tmp_path / "bad.html"
    assert main(["view", str(bad), "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{bad}:1: error[{code}]") and not out.exists()


def test_a_bad_when_or_a_bad_out_is_one_line_exit_1(tmp_path, lookalike, capsys):
    path, _ = lookalike
    assert main(["view", str(path), "-o", str(tmp_path / "x.html"), "--when", "state == VERFY"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error[bad-expression]" in err[0] and "did you mean 'VERIFY'" in err[0]
    assert main(["view", str(path), "-o", str(tmp_path / "no" / "x.html")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error[bad-out]" in err[0]
    assert main(["view", str(tmp_path / "missing.snap.jsonl.gz"), "-o", str(tmp_path / "x.html")]) == 1
    assert "error[snapshot-missing]" in capsys.readouterr().err


def test_view_of_a_run_writes_a_page_per_snapshot_and_an_index(tmp_path, capsys):
    run = tmp_path / "run"
    (run / "snapshots").mkdir(parents=True)
    a = record_harness(run / "snapshots" / "ep-a.snap.jsonl.gz")
    record_harness(run / "snapshots" / "ep-b.snap.jsonl.gz", script=lookalike_script(objects=[]), max_steps=30)
    (run / "snapshots" / "ep-c.snap.jsonl.gz").write_bytes(b"not a snapshot")
    records = [
        record("ep-a", "sofa", True, len(a.ticks), "SUCCESS", "success"),
        record("ep-b", "sofa", False, 30, "SEARCH", "frontier_exhaustion"),
        record("ep-d", "chair", True, 12, "SUCCESS", "success"),
    ]
    (run / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    out = tmp_path / "pages"
    assert main(["view", str(run), "-o", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len([e for e in err if "ep-c.snap.jsonl.gz" in e and "error[not-a-snapshot]" in e]) == 1
    assert sorted(p.name for p in out.iterdir()) == ["ep-a.html", "ep-b.html", "index.html"]
    index = (out / "index.html").read_text()
    rows = re.findall(r"<tr>(.*?)</tr>", index.split("<tbody>")[1], re.S)
    assert len(rows) == 4  # three records (one without a snapshot) and the unreadable one
    assert '<a href="ep-a.html">ep-a</a>' in rows[0] and "frontier_exhaustion" in rows[1]
    assert "no snapshot" in rows[2] and "not-a-snapshot" in rows[3]
    assert page_of((out / "ep-b.html").read_text())["ticks"][-1]["tick"] == 29
    # a run without snapshots is one error line
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["view", str(empty), "-o", str(tmp_path / "p2")]) == 1
    assert "error[no-snapshots]" in capsys.readouterr().err


def test_a_run_whose_records_are_refused_still_gets_its_pages(tmp_path, capsys):
    run = tmp_path / "run"
    (run / "snapshots").mkdir(parents=True)
    record_harness(run / "snapshots" / "ep-a.snap.jsonl.gz", max_steps=10)
    (run / "episodes.jsonl").write_text('{"episode_id": "ep-a"}\n{"episode_id": "ep-b"}\n')
    out = tmp_path / "pages"
    assert main(["view", str(run), "-o", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len([e for e in err if "episodes.jsonl" in e and "error[" in e]) == 1
    assert sorted(p.name for p in out.iterdir()) == ["ep-a.html", "index.html"]


def test_trial_frames_needs_snapshots(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["trial", "--tree", "trees/consistnav.yaml", "--suite", "smoke", "--out", str(tmp_path / "o"),
              "--frames", "--no-progress"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--frames needs --snapshots" in err[0]


@pytest.mark.slow
def test_trial_frames_records_the_map_and_the_camera(tmp_path, capsys):
    """One smoke episode end to end: ``trial --snapshots all --frames`` then ``view``."""
    out = tmp_path / "run"
    assert main(["trial", "--tree", str(ROOT / "trees" / "consistnav.yaml"), "--suite", "smoke",
                 "--episodes", "1", "--out", str(out), "--snapshots", "all", "--frames",
                 "--no-progress"]) == 0
    [path] = (out / "snapshots").glob("*.snap.jsonl.gz")
    snap = read_snapshot(path)
    assert snap.recording["frames"] and snap.warning is None
    grid, cells = frames.map_at(snap.ticks, len(snap.ticks) - 1)
    assert grid is not None and grid["cell"] == pytest.approx(0.1)
    assert np.count_nonzero(cells == frames.FREE) > 500 and np.count_nonzero(cells == frames.OCCUPIED) > 50
    frame = next(t.view["frame"] for t in snap.ticks if t.view and "frame" in t.view)
    img = cv2.imdecode(np.frombuffer(base64.b64decode(frame), np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (120, 160, 3)
    assert any(t.view and t.view.get("boxes") for t in snap.ticks)
    # the executive's state is on every tick (whether it moved depends on the episode's outcome)
    assert all(t.state for t in snap.ticks)
    pages = tmp_path / "pages"
    assert main(["view", str(out), "-o", str(pages)]) == 0
    assert (pages / f"{snap.meta['episode']}.html").is_file() and (pages / "index.html").is_file()
    capsys.readouterr()
