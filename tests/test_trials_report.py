"""Reports (Table 2 layout, comparisons, the cause chart) and episode rendering."""

import json

import numpy as np
import pytest

from consistnav_bt.errors import InputError
from consistnav_bt.trials import report
from consistnav_bt.trials.render import render_episode
from consistnav_bt.trials.runner import run_trial
from consistnav_bt.trials.synthetic import synthetic_episode, synthetic_sampler
from consistnav_bt.trials.trace import trace_path, write_trace

SUITE = """version: 1
name: synth
scenes: {generator: apartment, seeds: [1, 2, 3]}
episodes_per_scene: 4
protocol: {max_steps: 40}
"""


@pytest.fixture
def ablation_runs(tmp_path):
    suite = tmp_path / "s.yaml"
    suite.write_text(SUITE)
    runs = {}
    for i, v in enumerate(report.ABLATION):
        tree = tmp_path / f"{v.key}.yaml"
        tree.write_text(f"version: 1\nname: {v.key}\nroot: Running\n")
        run_trial(tree, suite, tmp_path / v.key, seed=i, episode_fn=synthetic_episode,
                  sampler=synthetic_sampler, progress=False)
        runs[v.key] = report.load(tmp_path / v.key, v.label)
    return runs


def test_table2_layout(ablation_runs, tmp_path):
    result = report.write_ablation(ablation_runs, "synth", tmp_path)
    md = (tmp_path / "table2.md").read_text()
    assert "| Variant | PCM | FSEC | SAAC | SR | SPL |" in md
    rows = [l for l in md.splitlines() if l.startswith("| ") and "Variant" not in l]
    assert [r.split("|")[1].strip() for r in rows] == [v.label for v in report.ABLATION]
    assert rows[0].count("✗") == 3 and rows[3].count("✓") == 3
    data = json.loads((tmp_path / "table2.json").read_text())
    assert [r["key"] for r in data["rows"]] == ["non_executive", "pcm", "pcm_fsec", "consistnav"]
    sr = ablation_runs["pcm"].summary["sr"]
    assert f"{100 * sr:.2f}" in rows[1]
    png = (tmp_path / "failure_causes.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert result["rows"][0]["failure_causes"] == ablation_runs["non_executive"].summary["failure_causes"]


def test_compare_runs_with_sr_per_category(ablation_runs, tmp_path):
    dirs = [ablation_runs["non_executive"].path, ablation_runs["consistnav"].path]
    out = report.write_report(dirs, tmp_path / "rep")
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "## SR per target category" in md
    assert "Unstable commitment" in md and "non_executive" in md and "consistnav" in md
    data = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert len(data["runs"]) == 2 and "per_category" in data["runs"][0]
    cats = data["runs"][0]["per_category"]
    assert sum(c["episodes"] for c in cats.values()) == 12
    assert out["dir"] == tmp_path / "rep"
    assert "## How the failures ended" in md and "## Paired against non_executive" in md
    mix = data["runs"][0]["stop_mix"]
    assert mix["failures"] == sum(mix["kinds"].values())
    (pair,) = data["paired"]
    assert pair["a"] == "non_executive" and pair["b"] == "consistnav"
    assert pair["both"] + pair["only_a"] + pair["only_b"] + pair["neither"] == pair["episodes"]


def make_trace(out_dir, episode_id="ep-e00", steps=30):
    states = ["SEARCH"] * 10 + ["SUSPECT"] * 5 + ["APPROACH"] * 10 + ["VERIFY"] * 5
    write_trace(trace_path(out_dir, episode_id), {
        "episode_id": episode_id, "target": "sofa",
        "scene": {"name": "x", "bounds": [0, 0, 6, 4], "walls": [[0, 0, 6, 0.1], [0, 3.9, 6, 4]],
                  "objects": [{"instance_id": 1, "category": "sofa", "center": [5, 2],
                               "size": [1.9, 0.9, 0.85], "yaw": 3.14},
                              {"instance_id": 2, "category": "armchair", "center": [2, 3],
                               "size": [0.85, 0.85, 0.85], "yaw": 0.0}],
                  "target_ids": [1], "view_points": [[4.2, 2.0], [4.2, 2.1]],
                  "start": [1, 1, 0]},
        "steps": [[1 + 0.1 * i, 1 + 0.03 * i, 0.0, states[i], "FORWARD", "frontier"]
                  for i in range(steps)],
        "frames": [{"step": s, "subgoal": [4.2, 2.0], "frontiers": [[5.5, 1.0]],
                    "candidates": [[5.0, 2.0, 0.8, 0], [2.0, 3.0, 0.3, 1]]}
                   for s in range(0, steps, 10)],
        "outcome": {"success": False},
    })


def test_render_png_and_gif(tmp_path):
    make_trace(tmp_path)
    png = render_episode(tmp_path, "ep-e00", tmp_path / "ep.png")
    assert png.read_bytes()[:4] == b"\x89PNG"
    gif = render_episode(tmp_path, "ep-e00", tmp_path / "ep.gif")
    import imageio.v3 as iio

    frames = iio.imread(gif, index=None)
    assert frames.shape[0] == 4  # three trace frames and the final picture
    assert not np.all(frames[0] == frames[-1])


def test_render_errors(tmp_path):
    make_trace(tmp_path)
    with pytest.raises(InputError, match="must end in"):
        render_episode(tmp_path, "ep-e00", tmp_path / "ep.jpg")
    with pytest.raises(InputError, match="no trace for episode 'nope'"):
        render_episode(tmp_path, "nope", tmp_path / "ep.png")


def test_render_mp4_is_a_video_of_the_episode(tmp_path):
    import imageio.v2 as imageio

    make_trace(tmp_path)
    out = render_episode(tmp_path, "ep-e00", tmp_path / "ep.mp4")
    reader = imageio.get_reader(out)
    frames = [f for f in reader]
    reader.close()
    assert len(frames) >= 2 and frames[0].shape[0] % 16 == 0 and frames[0].shape[1] % 16 == 0
    assert not np.array_equal(frames[0], frames[-1])


def test_an_episode_timeout_counts_as_an_error_and_the_report_says_it_timed_out(tmp_path):
    suite = tmp_path / "s.yaml"
    suite.write_text(SUITE)
    tree = tmp_path / "t.yaml"
    tree.write_text("version: 1\nname: t\nroot: Running\n")
    blocked = "apartment-0002-e00"
    result = run_trial(tree, suite, tmp_path / "run", workers=2, episode_timeout=2.0,
                       episode_fn=synthetic_episode, sampler=synthetic_sampler, progress=False,
                       options={"faults": {"block": [blocked], "raise": ["apartment-0003-e00"]}})
    s = result.summary
    assert (s["episodes"], s["errors"]) == (12, 2)
    finished = [r for r in result.records if not r["error"]]
    assert s["sr"] == pytest.approx(sum(r["success"] for r in finished) / 10)  # over the 10 others
    report.write_report([tmp_path / "run"], tmp_path / "rep")
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "| t | synth | 12 | 2 (1 timed out) |" in md
    data = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert data["runs"][0]["error_kinds"] == {"episode-timeout": 1, "exception": 1}


def test_render_of_a_truncated_trace_is_one_positioned_line(tmp_path):
    make_trace(tmp_path)
    path = trace_path(tmp_path, "ep-e00")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])   # as a kill mid-write would, before the rename
    with pytest.raises(InputError) as info:
        render_episode(tmp_path, "ep-e00", tmp_path / "ep.png")
    msg = str(info.value)
    assert msg.startswith(f"{path}:1:") and "error[bad-trace]: the trace is truncated" in msg
    assert not (tmp_path / "ep.png").exists()
