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


def table_rows(md: str, header: str) -> list[str]:
    """The body rows of the Markdown table whose header line starts with ``header``."""
    lines = md.splitlines()
    start = next(i for i, l in enumerate(lines) if l.startswith(header)) + 2
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return lines[start:end]


def test_table2_layout_commit_and_paired_steps(ablation_runs, tmp_path):
    result = report.write_ablation(ablation_runs, "synth", tmp_path)
    md = (tmp_path / "table2.md").read_text()
    rows = table_rows(md, "| Variant | PCM | FSEC | SAAC | SR | SPL |")
    assert [r.split("|")[1].strip() for r in rows] == [v.label for v in report.ABLATION]
    assert rows[0].count("✗") == 3 and rows[3].count("✓") == 3
    data = json.loads((tmp_path / "table2.json").read_text())
    assert [r["key"] for r in data["rows"]] == ["non_executive", "pcm", "pcm_fsec", "consistnav"]
    sr = ablation_runs["pcm"].summary["sr"]
    assert f"{100 * sr:.2f}" in rows[1]
    png = (tmp_path / "failure_causes.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert result["rows"][0]["failure_causes"] == ablation_runs["non_executive"].summary["failure_causes"]
    # stamped with the one commit its runs were made at, in the Markdown and the JSON
    stamp = ablation_runs["pcm"].run["commit"]
    assert f"Every run made at commit `{stamp}`." in md and data["commit"] == stamp == result["commit"]
    # each step against the one before, and the full tree against the baseline
    assert [(p["a"], p["b"]) for p in data["paired"]] == [
        ("non_executive", "pcm"), ("pcm", "pcm_fsec"), ("pcm_fsec", "consistnav"),
        ("non_executive", "consistnav")]
    paired = table_rows(md, report.PAIRED_HEADER)
    assert len(paired) == 4 and paired[3].startswith("| Non-executive baseline vs + Stability")
    for line, p in zip(paired, data["paired"]):
        cell = f"| {report.diff_cell(p['sr_diff'], p['sr_ci'])} | {p['p']:.3f} | " \
               f"{report.diff_cell(p['spl_diff'], p['spl_ci'])} |"
        assert cell in line, (cell, line)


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
    assert "## How the failures ended" in md and "## Paired comparisons" in md
    mix = data["runs"][0]["stop_mix"]
    assert mix["failures"] == sum(mix["kinds"].values())
    (pair,) = data["paired"]
    assert pair["a"] == "non_executive" and pair["b"] == "consistnav"
    assert pair["both"] + pair["only_a"] + pair["only_b"] + pair["neither"] == pair["episodes"]


def test_report_prints_every_pair_with_its_intervals_beside_mcnemar(ablation_runs, tmp_path, capsys):
    from consistnav_bt import cli
    from consistnav_bt.trials import analysis

    keys = ["non_executive", "pcm", "consistnav"]
    dirs = [str(ablation_runs[k].path) for k in keys]
    assert cli.main(["report", *dirs, "-o", str(tmp_path / "rep")]) == 0
    printed = capsys.readouterr().out
    md = (tmp_path / "rep" / "report.md").read_text()
    assert printed == md
    data = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert [(p["a"], p["b"]) for p in data["paired"]] == [
        ("non_executive", "pcm"), ("non_executive", "consistnav"), ("pcm", "consistnav")]
    rows = table_rows(md, report.PAIRED_HEADER)
    assert len(rows) == 3 and report.INTERVAL_NOTE in md
    for (a, b), p, line in zip([(0, 1), (0, 2), (1, 2)], data["paired"], rows):
        again = analysis.paired(ablation_runs[keys[a]].records, ablation_runs[keys[b]].records)
        assert p["sr_ci"] == list(again["sr_ci"]) and p["spl_ci"] == list(again["spl_ci"])
        assert p["sr_ci"][0] <= p["sr_diff"] <= p["sr_ci"][1]
        assert p["spl_ci"][0] <= p["spl_diff"] <= p["spl_ci"][1]
        assert f"| {report.diff_cell(p['sr_diff'], p['sr_ci'])} | {p['p']:.3f} | " \
               f"{report.diff_cell(p['spl_diff'], p['spl_ci'])} |" in line


def test_diff_cells_are_signed_points_with_the_interval():
    assert report.diff_cell(0.08, (-0.02, 0.18)) == "+8.0 [-2.0, +18.0]"
    assert report.diff_cell(0.0, (0.0, 0.0)) == "0.0 [0.0, 0.0]"
    assert report.diff_cell(-0.0312, (-0.1, 0.04)) == "-3.1 [-10.0, +4.0]"
    assert report.diff_cell(None, None) == "-"


def _restamp(run_dir, commit, resumed_at=None):
    path = run_dir / "run.json"
    run = json.loads(path.read_text())
    run["commit"] = commit          # another commit with other code (a code version of its own)
    run["code"] = None if commit.endswith("+dirty") else commit[:16]
    if resumed_at:
        run["resumes"] = [{"at": "x", "commit": resumed_at, "code": resumed_at[:16]}]
    path.write_text(json.dumps(run))


def test_report_refuses_runs_of_different_commits_in_one_line(ablation_runs, tmp_path, capsys):
    from consistnav_bt import cli

    a, b = ablation_runs["non_executive"].path, ablation_runs["consistnav"].path
    _restamp(a, "a" * 40)
    _restamp(b, "b" * 40 + "+dirty")
    assert cli.main(["report", str(a), str(b), "-o", str(tmp_path / "rep")]) == 1
    (line,) = capsys.readouterr().err.splitlines()
    assert line == (f"{b / 'run.json'}: error[mixed-commits]: runs {a} (commit aaaaaaaaaaaa) and "
                    f"{b} (commit bbbbbbbbbbbb+dirty) were made at different commits; make both "
                    f"at one commit (git checkout aaaaaaaaaaaa, then run {b}'s tree again into a "
                    f"new --out), or pass --allow-mixed-commits to compare them anyway")
    assert not (tmp_path / "rep").exists()
    # on request it compares them, and says so with each run's commit
    assert cli.main(["report", str(a), str(b), "-o", str(tmp_path / "rep"),
                     "--allow-mixed-commits"]) == 0
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "**Runs made at different commits**" in md and f"`{'b' * 40}+dirty`" in md
    data = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert [r["commit"] for r in data["runs"]] == ["a" * 40, "b" * 40 + "+dirty"]


def test_a_run_resumed_at_another_commit_is_mixed_too(ablation_runs, tmp_path):
    a, b = ablation_runs["non_executive"].path, ablation_runs["consistnav"].path
    _restamp(a, "c" * 40)
    _restamp(b, "c" * 40, resumed_at="d" * 40)
    with pytest.raises(InputError) as info:
        report.write_report([a, b], tmp_path / "rep")
    assert info.value.code == "mixed-commits" and info.value.file == str(b / "run.json")
    assert f"run {b} was made at two commits (cccccccccccc, then resumed at dddddddddddd)" \
        in str(info.value)
    runs = {k: report.load(r.path, r.label) for k, r in ablation_runs.items()}
    with pytest.raises(InputError, match=r"error\[mixed-commits\].*ablation table needs every "
                                         r"run at one commit"):
        report.write_ablation(runs, "synth", tmp_path / "abl")


def test_runs_either_side_of_a_docs_only_commit_share_a_report(ablation_runs, tmp_path):
    a, b = ablation_runs["non_executive"].path, ablation_runs["consistnav"].path
    for run_dir, commit in ((a, "a" * 40), (b, "b" * 40)):
        path = run_dir / "run.json"
        run = json.loads(path.read_text())
        path.write_text(json.dumps({**run, "commit": commit, "code": "1" * 16}))   # same code
    md = report.write_report([a, b], tmp_path / "rep")["markdown"]
    assert (f"Every run made with the same code: commits `{'a' * 40}`, `{'b' * 40}` differ only "
            f"outside it (docs, tests).") in md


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
