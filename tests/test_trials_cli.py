"""The trial commands' own inputs on the command line (issue 8): output folders that cannot
be written, the new options' usage errors, and a resume refused in one line.

``trial --out``, ``report -o`` and ``render -o`` into ``/proc`` used to end in "internal
error"; each is now ``error[bad-out]`` naming the path and the reason, exit 1.
"""

from __future__ import annotations

import json

import pytest

from consistnav_bt.cli import main
from consistnav_bt.trials.runner import run_trial
from consistnav_bt.trials.synthetic import synthetic_episode, synthetic_sampler
from consistnav_bt.trials.trace import trace_path, write_trace

SUITE = "version: 1\nname: synth\nscenes: {generator: apartment, seeds: [1, 2]}\n" \
        "episodes_per_scene: 1\nprotocol: {max_steps: 30}\n"


def one_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "internal error" not in err
    return lines[0]


@pytest.fixture
def run_dir(tmp_path):
    """A finished synthetic run with a trace for its first episode."""
    (tmp_path / "s.yaml").write_text(SUITE)
    (tmp_path / "t.yaml").write_text("version: 1\nname: t\nroot: Running\n")
    out = tmp_path / "run"
    result = run_trial(tmp_path / "t.yaml", tmp_path / "s.yaml", out, progress=False,
                       episode_fn=synthetic_episode, sampler=synthetic_sampler)
    first = result.records[0]["episode_id"]
    write_trace(trace_path(out, first), {
        "episode_id": first, "target": "bed", "scene": {"bounds": [0, 0, 4, 4]},
        "steps": [[1.0, 1.0, 0.0, "SEARCH", "FORWARD", None]] * 3,
        "frames": [{"step": 0, "frontiers": [], "candidates": []}], "outcome": {}})
    return out, first


def test_trial_into_proc_is_bad_out(capsys):
    code = main(["trial", "--tree", "trees/consistnav.yaml", "--suite", "smoke", "--out",
                 "/proc/x", "--no-progress"])
    assert code == 1
    assert one_line(capsys).startswith("/proc/x: error[bad-out]: cannot write to --out /proc/x (")


def test_report_into_proc_is_bad_out(capsys, run_dir):
    out, _ = run_dir
    assert main(["report", str(out), "-o", "/proc/x"]) == 1
    assert one_line(capsys).startswith("/proc/x: error[bad-out]: cannot write to -o /proc/x (")


@pytest.mark.parametrize("target", ["/proc/x.png", "/proc/x/ep.png"])
def test_render_into_proc_is_bad_out(capsys, run_dir, target):
    out, first = run_dir
    assert main(["render", str(out), first, "-o", target]) == 1
    assert one_line(capsys).startswith(f"{target}: error[bad-out]: ")


def test_render_still_draws_into_a_writable_file(capsys, run_dir, tmp_path):
    out, first = run_dir
    assert main(["render", str(out), first, "-o", str(tmp_path / "ep.png")]) == 0
    assert (tmp_path / "ep.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("value", ["0", "-3", "soon", "inf"])
def test_episode_timeout_must_be_a_positive_number_of_seconds(capsys, value):
    with pytest.raises(SystemExit) as info:
        main(["trial", "--tree", "consistnav.yaml", "--suite", "smoke", "--out", "x",
              "--episode-timeout", value])
    assert info.value.code == 2
    assert "--episode-timeout" in capsys.readouterr().err


def test_trial_resume_of_a_changed_tree_is_one_line_naming_it(capsys, tmp_path):
    """Through the command line: a run started, its tree file edited, a --resume refused."""
    tree = tmp_path / "t.yaml"
    tree.write_text("version: 1\nname: t\nparams: {n: 1}\nroot:\n  repeat: {num_success: $n, child: Success}\n")
    (tmp_path / "s.yaml").write_text(SUITE)
    out = tmp_path / "run"
    from consistnav_bt.trials import identity
    from consistnav_bt.trials.episode import default_episode_fn
    from consistnav_bt.trials.runner import identity as run_identity
    from consistnav_bt.trials.store import ResultStore
    from consistnav_bt.trials.suite import load_suite

    # start the run as `trial` would (no episode needs to run for the check)
    ident = run_identity(tree, load_suite(tmp_path / "s.yaml"), 0, {}, default_episode_fn)
    ResultStore.open(out, ident).close()
    tree.write_text(tree.read_text().replace("{n: 1}", "{n: 2}"))
    code = main(["trial", "--tree", str(tree), "--suite", str(tmp_path / "s.yaml"), "--out",
                 str(out), "--resume", "--no-progress"])
    assert code == 1
    assert one_line(capsys) == (
        f"{out / 'run.json'}: error[bad-resume]: cannot resume: {identity.label(tree)} changed "
        f"since the run started (and 2 more: tree param n changed since the run started "
        f"(1 -> 2); the params of leaf Repeat (repeat at {identity.label(tree)}:5:3) changed "
        f"since the run started (num_success: 1 -> 2)); use a new --out or --force-resume")
    assert json.loads((out / "run.json").read_text())["resumes"] == []


def test_a_suite_that_fails_at_planning_leaves_no_run_behind(tmp_path, capsys):
    # the scenes of this suite cannot meet its min_start_distance: the plan fails before
    # the results folder is opened, so a corrected re-run needs no --resume
    from pathlib import Path

    from consistnav_bt.cli import main

    suite = Path(__file__).parent / "data" / "bad_inputs" / "suites" / "protocol_min_start_distance_unmet.yaml"
    out = tmp_path / "out"
    code = main(["trial", "--tree", "trees/consistnav.yaml", "--suite", str(suite), "--out", str(out),
                 "--no-progress"])
    assert code == 1 and "min_start_distance" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())
