"""The runner with the synthetic episode: files, summary, determinism, faults, resume.

The synthetic episode (consistnav_bt.trials.synthetic) stands in for the simulator so these
tests exercise the runner alone; tests/test_trials_smoke.py runs the real stack.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from consistnav_bt.errors import InputError
from consistnav_bt.trials.record import RECORD_FIELDS, comparable
from consistnav_bt.trials.runner import run_trial
from consistnav_bt.trials.synthetic import synthetic_episode, synthetic_sampler

SUITE = """version: 1
name: synth
seed: 4
scenes:
  generator: apartment
  seeds: [1, 2, 3, 4]
episodes_per_scene: 3
protocol: {max_steps: 60}
"""
CAUSES = ["success", "infeasible", "unstable_commitment", "frontier_exhaustion", "timeout",
          "missing_target"]


@pytest.fixture
def files(tmp_path):
    suite = tmp_path / "synth.yaml"
    suite.write_text(SUITE)
    tree = tmp_path / "tree.yaml"
    tree.write_text("version: 1\nname: synthetic_tree\nroot: Running\n")
    return tree, suite


def run(tree, suite, out, **kw):
    kw.setdefault("episode_fn", synthetic_episode)
    kw.setdefault("sampler", synthetic_sampler)
    kw.setdefault("progress", False)
    return run_trial(tree, suite, out, **kw)


def by_id(records):
    return {r["episode_id"]: comparable(r) for r in records}


def test_trial_writes_records_and_a_summary_in_the_design_shape(files, tmp_path):
    tree, suite = files
    result = run(tree, suite, tmp_path / "out", workers=2)
    lines = (tmp_path / "out" / "episodes.jsonl").read_text().splitlines()
    records = [json.loads(l) for l in lines]
    assert len(records) == 12 and len({r["episode_id"] for r in records}) == 12
    assert all(list(r) == list(RECORD_FIELDS) for r in records)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary == result.summary
    assert list(summary) == ["tree", "suite", "episodes", "errors", "sr", "spl", "failure_causes"]
    assert (summary["tree"], summary["suite"], summary["episodes"], summary["errors"]) == \
        ("synthetic_tree", "synth", 12, 0)
    assert list(summary["failure_causes"]) == CAUSES
    assert sum(summary["failure_causes"].values()) == pytest.approx(1.0)
    assert summary["sr"] == pytest.approx(sum(r["success"] for r in records) / 12)
    assert summary["sr"] == pytest.approx(summary["failure_causes"]["success"])
    assert 0 < summary["sr"] < 1  # the synthetic mix has successes and failures


def test_episodes_limit_takes_a_scene_interleaved_prefix(files, tmp_path):
    tree, suite = files
    result = run(tree, suite, tmp_path / "out", episodes=4)
    assert [r["episode_id"] for r in result.records] == [
        "apartment-0001-e00", "apartment-0002-e00", "apartment-0003-e00", "apartment-0004-e00"]


def test_same_records_for_1_and_2_workers_and_ray(files, tmp_path):
    tree, suite = files
    one = run(tree, suite, tmp_path / "one", workers=1, episodes=8, options={"work": 5})
    two = run(tree, suite, tmp_path / "two", workers=2, episodes=8, options={"work": 5})
    ray = run(tree, suite, tmp_path / "ray", workers=2, episodes=8, options={"work": 5},
              backend="ray")
    assert by_id(one.records) == by_id(two.records) == by_id(ray.records)
    assert one.summary == two.summary == ray.summary
    assert len({r["timings"]["pid"] for r in two.records}) == 2


def test_seed_changes_results(files, tmp_path):
    tree, suite = files
    a = run(tree, suite, tmp_path / "a")
    b = run(tree, suite, tmp_path / "b", seed=5)
    assert by_id(a.records) != by_id(b.records)


def test_an_episode_that_raises_and_a_worker_that_exits_become_error_records(files, tmp_path):
    tree, suite = files
    faults = {"raise": ["apartment-0002-e00"], "exit": ["apartment-0003-e01"]}
    result = run(tree, suite, tmp_path / "out", workers=2, options={"faults": faults})
    errors = {r["episode_id"]: r for r in result.records if r["error"]}
    assert set(errors) == {"apartment-0002-e00", "apartment-0003-e01"}
    raised = errors["apartment-0002-e00"]["error"]
    assert "injected fault" in raised["message"]
    assert "Traceback" in raised["traceback"] and "synthetic.py" in raised["traceback"]
    died = errors["apartment-0003-e01"]["error"]
    assert "worker died" in died["message"] and "exit code 3" in died["traceback"]
    assert all(r["failure_cause"] is None for r in errors.values())
    assert result.summary["episodes"] == 12 and result.summary["errors"] == 2
    assert sum(result.summary["failure_causes"].values()) == pytest.approx(1.0)
    # the other ten are exactly what a fault-free run gives
    clean = by_id(run(tree, suite, tmp_path / "clean", workers=1).records)
    assert {k: v for k, v in by_id(result.records).items() if k not in errors} == \
        {k: v for k, v in clean.items() if k not in errors}


def test_worker_exit_on_ray_is_an_error_record(files, tmp_path):
    tree, suite = files
    result = run(tree, suite, tmp_path / "out", workers=2, episodes=4, backend="ray",
                 options={"faults": {"exit": ["apartment-0002-e00"]}})
    errors = [r for r in result.records if r["error"]]
    assert [r["episode_id"] for r in errors] == ["apartment-0002-e00"]
    assert "worker died" in errors[0]["error"]["message"]
    assert result.summary["episodes"] == 4


def test_occupied_out_and_different_resume_are_refused(files, tmp_path):
    tree, suite = files
    run(tree, suite, tmp_path / "out", episodes=2)
    with pytest.raises(InputError, match="use --resume"):
        run(tree, suite, tmp_path / "out", episodes=2)
    with pytest.raises(InputError, match="cannot resume.*seed"):
        run(tree, suite, tmp_path / "out", episodes=2, resume=True, seed=9)
    other = tmp_path / "other.yaml"
    other.write_text("version: 1\nname: another_tree\nroot: Running\n")
    with pytest.raises(InputError, match="cannot resume.*tree"):
        run(other, suite, tmp_path / "out", resume=True)


KILLABLE = textwrap.dedent("""
    import sys
    from consistnav_bt.trials.runner import run_trial
    from consistnav_bt.trials.synthetic import synthetic_episode, synthetic_sampler
    run_trial(sys.argv[1], sys.argv[2], sys.argv[3], workers=2, progress=False,
              episode_fn=synthetic_episode, sampler=synthetic_sampler,
              options={"step_seconds": 0.004})
""")


def test_sigkill_then_resume_ends_with_the_uninterrupted_summary(files, tmp_path):
    tree, suite = files
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", KILLABLE, str(tree), str(suite), str(out)],
                            start_new_session=True)
    episodes = out / "episodes.jsonl"
    deadline = time.time() + 60
    while time.time() < deadline:
        if episodes.exists() and len(episodes.read_bytes().splitlines()) >= 3:
            break
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(episodes.read_bytes().splitlines())
    assert 3 <= done_before < 12, "the kill should land part-way"
    assert not (out / "summary.json").exists()
    resumed = run(tree, suite, out, resume=True, workers=2, options={"step_seconds": 0.004})
    assert resumed.ran <= 12 - done_before + 1   # at most one torn line re-runs
    ids = [json.loads(l)["episode_id"] for l in episodes.read_text().splitlines()]
    assert len(ids) == len(set(ids)) == 12
    fresh = run(tree, suite, tmp_path / "fresh", workers=1)
    assert resumed.summary == fresh.summary
    assert by_id(resumed.records) == by_id(fresh.records)
