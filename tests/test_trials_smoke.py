"""The smoke trial on the real stack, through the command line, as CI runs it.

scenes/suites/smoke.yaml (2 apartments x 1 episode, 120 steps) with trees/consistnav.yaml:
pybullet world, simulated detector, maps, planner, the full executive. Checks the files,
the summary's format, that the causes sum to 1 and that SR is the success fraction; that
traces render and snapshots read back; and the command-line refusals.
"""

import json

import pytest

from consistnav_bt.cli import main
from consistnav_bt.debug.reader import read_snapshot
from consistnav_bt.trials.record import RECORD_FIELDS

CAUSES = ["success", "infeasible", "unstable_commitment", "frontier_exhaustion", "timeout",
          "missing_target"]


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke") / "run"
    code = main(["trial", "--tree", "consistnav.yaml", "--suite", "smoke", "--out", str(out),
                 "--workers", "2", "--snapshots", "all", "--no-progress"])
    assert code == 0
    return out


def test_smoke_trial_files_and_summary(smoke):
    records = [json.loads(l) for l in (smoke / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 2
    assert all(list(r) == list(RECORD_FIELDS) for r in records)
    assert all(r["error"] is None for r in records), [r["error"] for r in records]
    summary = json.loads((smoke / "summary.json").read_text())
    assert list(summary) == ["tree", "suite", "episodes", "errors", "sr", "spl", "failure_causes"]
    assert (summary["tree"], summary["suite"], summary["episodes"], summary["errors"]) == \
        ("consistnav", "smoke", 2, 0)
    assert list(summary["failure_causes"]) == CAUSES
    assert sum(summary["failure_causes"].values()) == pytest.approx(1.0)
    assert summary["sr"] == pytest.approx(sum(r["success"] for r in records) / len(records))
    for r in records:
        assert r["failure_cause"] in CAUSES
        assert 0 < r["steps"] <= 120 and r["max_steps"] == 120
        assert r["geodesic"] is None or r["geodesic"] > 0
        assert sum(r["state_steps"].values()) == r["steps"]
        t = r["timings"]
        assert t["tick"] + t["world"] <= t["total"]


def test_traces_render_and_snapshots_read_back(smoke, tmp_path):
    records = [json.loads(l) for l in (smoke / "episodes.jsonl").read_text().splitlines()]
    eid = records[0]["episode_id"]
    assert main(["render", str(smoke), eid, "-o", str(tmp_path / "ep.png")]) == 0
    assert (tmp_path / "ep.png").read_bytes()[:4] == b"\x89PNG"
    snap = read_snapshot(smoke / "snapshots" / f"{eid}.snap.jsonl.gz")
    assert len(snap) == records[0]["steps"] and snap.warning is None


def test_cli_refuses_an_occupied_out_and_a_different_resume(smoke, capsys):
    capsys.readouterr()
    args = ["trial", "--tree", "consistnav.yaml", "--suite", "smoke", "--out", str(smoke),
            "--no-progress"]
    assert main(args) == 1
    err = capsys.readouterr().err.strip()
    assert "use --resume" in err and len(err.splitlines()) == 1
    assert main(args + ["--resume", "--seed", "7"]) == 1
    err = capsys.readouterr().err.strip()
    assert "cannot resume" in err and "--seed" in err and len(err.splitlines()) == 1
    assert main(args + ["--resume"]) == 0  # nothing left to run: same summary
    assert json.loads((smoke / "summary.json").read_text())["episodes"] == 2


def test_cli_bad_suite_is_one_positioned_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: bad\nscenes: {generator: apartment, seeds: [1]}\n"
                   "episodes_per_scene: 1\ntargets: [couch]\n")
    code = main(["trial", "--tree", "consistnav.yaml", "--suite", str(bad), "--out",
                 str(tmp_path / "o"), "--no-progress"])
    assert code == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{bad}:5:11: error[bad-suite]: unknown target category 'couch'")


def test_real_stack_records_are_the_same_on_1_worker_and_on_ray(smoke, tmp_path):
    from consistnav_bt import paths
    from consistnav_bt.trials.record import comparable
    from consistnav_bt.trials.runner import run_trial

    tree = paths.resolve("trees", "consistnav.yaml")
    reference = {json.loads(l)["episode_id"]: comparable(json.loads(l))
                 for l in (smoke / "episodes.jsonl").read_text().splitlines()}
    one = run_trial(tree, "smoke", tmp_path / "one", workers=1, progress=False)
    ray = run_trial(tree, "smoke", tmp_path / "ray", workers=2, backend="ray", progress=False)
    assert {r["episode_id"]: comparable(r) for r in one.records} == reference
    assert {r["episode_id"]: comparable(r) for r in ray.records} == reference


BOOM = '''
import py_trees

from consistnav_bt.engine.behaviour import Leaf


class Boom(Leaf):
    """Raises at step 3 of episode apartment-0001-e00 (fault injection for the trial tests).

    Usage in YAML::

        - Boom
    """

    READS = ("/episode/id", "/obs/step")

    def update(self):
        if self.read("/episode/id") == "apartment-0001-e00" and self.read("/obs/step") == 3:
            raise RuntimeError("a leaf that raises")
        return py_trees.common.Status.SUCCESS
'''


def test_a_leaf_that_raises_is_an_error_record_and_the_other_episode_finishes(tmp_path):
    from consistnav_bt import paths
    from consistnav_bt.trials.runner import run_trial

    home = tmp_path / "home"
    (home / "behaviours").mkdir(parents=True)
    (home / "behaviours" / "boom.py").write_text(BOOM)
    tree = tmp_path / "boom.yaml"
    tree.write_text("version: 1\nname: boom\nroot:\n  sequence: [Boom, EmitAction]\n")
    paths.set_home(home)  # the workers must see the user's behaviours/ too
    try:
        result = run_trial(tree, "smoke", tmp_path / "out", workers=2, progress=False)
    finally:
        paths.set_home(None)
    records = {r["episode_id"]: r for r in result.records}
    failed = records["apartment-0001-e00"]
    assert failed["error"]["message"] == "RuntimeError: a leaf that raises"
    assert "boom.py" in failed["error"]["traceback"] and failed["failure_cause"] is None
    other = records["apartment-0002-e00"]
    assert other["error"] is None and other["steps"] == 120 and other["failure_cause"]
    assert result.summary["episodes"] == 2 and result.summary["errors"] == 1
