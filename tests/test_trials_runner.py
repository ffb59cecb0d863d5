"""The runner with the synthetic episode: files, summary, determinism, faults, resume, the
run hash (what a resume refuses), the episode time limit, workers that die with the trial,
the folder lock, and how Ray is started.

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
from pathlib import Path

import pytest

from consistnav_bt.errors import InputError
from consistnav_bt.trials.record import RECORD_FIELDS, comparable
from consistnav_bt.trials.plan import plan_trial
from consistnav_bt.trials.runner import run_trial
from consistnav_bt.trials.suite import load_suite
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


def poll(predicate, tries=6000, pause=0.01):
    """Check ``predicate`` up to ``tries`` times, ``pause`` seconds apart; its last value.

    A bounded number of checks, not a clock: the tests assert what happened, never how
    long it took (a loaded machine only makes the loop run longer)."""
    for _ in range(tries):
        if predicate():
            return True
        time.sleep(pause)
    return bool(predicate())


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
    assert poll(lambda: episodes.exists() and len(episodes.read_bytes().splitlines()) >= 3)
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


# -- the run hash: a resume refuses a run whose inputs changed -------------------------------
SUBTREE_TREE = """version: 1
name: synthetic_tree
subtrees: {guards: subtrees/guards.yaml}
root:
  sequence: [{subtree: guards}, Running]
"""
GUARDS = "version: 1\nname: guards\nparams: {patience: 20}\nroot:\n  repeat: {num_success: $patience, child: Success}\n"


@pytest.fixture
def subtree_files(tmp_path):
    suite = tmp_path / "synth.yaml"
    suite.write_text(SUITE)
    (tmp_path / "subtrees").mkdir()
    sub = tmp_path / "subtrees" / "guards.yaml"
    sub.write_text(GUARDS)
    tree = tmp_path / "tree.yaml"
    tree.write_text(SUBTREE_TREE)
    return tree, suite, sub


def test_run_json_records_every_input_and_the_compiled_params(subtree_files, tmp_path):
    tree, suite, sub = subtree_files
    run(tree, suite, tmp_path / "out", episodes=2, options={"work": 1})
    run_json = json.loads((tmp_path / "out" / "run.json").read_text())
    kinds = {k: v["kind"] for k, v in run_json["inputs"].items()}
    assert kinds[str(tree.resolve())] == kinds[str(sub.resolve())] == "tree"
    assert kinds[str(suite.resolve())] == "suite"
    assert kinds["consistnav_bt/trials/runner.py"] == "package"
    assert any(v == "leaf" and k.startswith("behaviours/") for k, v in kinds.items())
    assert all(len(v["sha256"]) == 64 for v in run_json["inputs"].values())
    repeat = [l for l in run_json["params"]["leaves"] if l["type"] == "repeat"]
    assert [l["params"] for l in repeat] == [{"num_success": 20}]
    assert repeat[0]["at"] == f"{sub.resolve()}:5:3"
    assert run_json["config"]["options"] == {"work": 1}
    assert run_json["config"]["protocol"]["max_steps"] == 60
    assert set(run_json["config"]) >= {"perception", "protocol", "runtime"}
    assert len(run_json["run_hash"]) == 64 and run_json["resumes"] == []


def test_a_subtree_edited_between_a_kill_and_a_resume_is_refused_in_one_line(subtree_files, tmp_path):
    tree, suite, sub = subtree_files
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", KILLABLE, str(tree), str(suite), str(out)],
                            start_new_session=True)
    episodes = out / "episodes.jsonl"
    assert poll(lambda: episodes.exists() and len(episodes.read_bytes().splitlines()) >= 2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    sub.write_text(GUARDS.replace("patience: 20", "patience: 45"))
    with pytest.raises(InputError) as info:
        run(tree, suite, out, resume=True, options={"step_seconds": 0.004})
    msg = str(info.value)
    assert msg.startswith(f"{out / 'run.json'}: error[bad-resume]: cannot resume: "
                          f"{sub.resolve()} changed since the run started")
    assert "the params of leaf" in msg and "num_success: 20 -> 45" in msg
    assert msg.endswith("; use a new --out or --force-resume") and "\n" not in msg
    done_before = len(episodes.read_bytes().splitlines())
    resumed = run(tree, suite, out, force_resume=True, options={"step_seconds": 0.004})
    assert len(resumed.records) == 12
    (entry,) = json.loads((out / "run.json").read_text())["resumes"]
    assert entry["forced"] and entry["records_before"] in (done_before - 1, done_before)
    assert entry["changes"][0] == f"{sub.resolve()} changed since the run started"


LEAF = '''
import py_trees

from consistnav_bt.engine.behaviour import Leaf, Param


class Patient(Leaf):
    """Succeeds (a leaf with a param, for the run-hash tests)."""

    PARAMS = {"patience": Param(int, 20, "ticks")}

    def update(self):
        return py_trees.common.Status.SUCCESS
'''


def test_an_edited_leaf_file_is_named(files, tmp_path):
    from consistnav_bt import paths

    _, suite = files
    home = tmp_path / "home"
    (home / "behaviours").mkdir(parents=True)
    leaf = home / "behaviours" / "patient.py"
    leaf.write_text(LEAF)
    tree = tmp_path / "leafy.yaml"
    tree.write_text("version: 1\nname: leafy\nroot:\n  sequence: [Patient, Running]\n")
    paths.set_home(home)
    try:
        run(tree, suite, tmp_path / "out", episodes=2)
        leaf.write_text(LEAF.replace("Param(int, 20,", "Param(int, 45,"))
        with pytest.raises(InputError) as info:
            run(tree, suite, tmp_path / "out", resume=True)
    finally:
        paths.set_home(None)
    msg = str(info.value)
    assert f"cannot resume: {leaf.resolve()} changed since the run started" in msg
    assert "patience: 20 -> 45" in msg and "\n" not in msg


def test_an_edited_package_module_and_a_changed_scene_spec_are_named(tmp_path):
    (tmp_path / "specs").mkdir()
    spec = tmp_path / "specs" / "studio.yaml"
    spec.write_text("anything: 1\n")  # the synthetic sampler does not read it
    suite = tmp_path / "files.yaml"
    suite.write_text("version: 1\nname: files\nscenes: {files: [specs/studio.yaml]}\n"
                     "episodes_per_scene: 2\nprotocol: {max_steps: 30}\n")
    tree = tmp_path / "tree.yaml"
    tree.write_text("version: 1\nname: t\nroot: Running\n")
    out = tmp_path / "out"
    run(tree, suite, out)
    run_file = out / "run.json"
    started = json.loads(run_file.read_text())
    assert started["inputs"][str(spec.resolve())]["kind"] == "scene"
    spec.write_text("anything: 2\n")
    with pytest.raises(InputError, match=f"cannot resume: {spec.resolve()} changed since"):
        run(tree, suite, out, resume=True)
    spec.write_text("anything: 1\n")
    # as if consistnav_bt/stack/navigation.py had been edited in an editable checkout since
    edited = json.loads(run_file.read_text())
    edited["inputs"]["consistnav_bt/stack/navigation.py"]["sha256"] = "0" * 64
    run_file.write_text(json.dumps(edited))
    with pytest.raises(InputError) as info:
        run(tree, suite, out, resume=True)
    assert "cannot resume: consistnav_bt/stack/navigation.py changed since the run started; use a " \
           "new --out or --force-resume" in str(info.value)


# -- the per-episode time limit ---------------------------------------------------------------
BLOCKED = "apartment-0002-e00"


def gone(pid):
    """The process has ended (a zombie left unreaped by a container's init counts as ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return True
    return state in ("Z", "X")


@pytest.mark.parametrize("backend", ["local", "ray"])
def test_a_blocked_episode_times_out_its_worker_is_killed_and_the_run_goes_on(files, tmp_path,
                                                                              backend):
    tree, suite = files
    # one worker: the episodes after the blocked one can only run on its replacement
    result = run(tree, suite, tmp_path / "out", workers=1, backend=backend, episodes=8,
                 episode_timeout=2.0, options={"faults": {"block": [BLOCKED]}})
    records = {r["episode_id"]: r for r in result.records}
    assert len(records) == 8
    error = records[BLOCKED]["error"]
    assert error["kind"] == "episode-timeout"
    assert error["message"] == (f"episode-timeout: episode {BLOCKED} ran longer than "
                                f"--episode-timeout 2 s; its worker was killed and replaced")
    assert records[BLOCKED]["failure_cause"] is None
    others = {k: r for k, r in records.items() if k != BLOCKED}
    assert not any(r["error"] for r in others.values())    # the later episodes ran
    assert result.summary["errors"] == 1 and result.summary["episodes"] == 8
    killed = int(error["traceback"].split(" pid ")[1].split()[0])
    assert poll(lambda: gone(killed), tries=400, pause=0.05)
    order = [json.loads(l)["episode_id"]
             for l in (tmp_path / "out" / "episodes.jsonl").read_text().splitlines()]
    later = order[order.index(BLOCKED) + 1:]
    assert len(later) >= 6   # (apartment-0001-e00 may have run before it)
    assert killed not in {records[k]["timings"]["pid"] for k in later}   # a fresh worker did
    clean = by_id(run(tree, suite, tmp_path / "clean", episodes=8).records)
    assert {k: v for k, v in by_id(result.records).items() if k != BLOCKED} == \
        {k: v for k, v in clean.items() if k != BLOCKED}


def test_episode_timeout_must_be_positive(files, tmp_path):
    tree, suite = files
    with pytest.raises(InputError, match="--episode-timeout must be a positive number"):
        run(tree, suite, tmp_path / "out", episode_timeout=0)


# -- dead parent, live worker -----------------------------------------------------------------
SLOW = textwrap.dedent("""
    import sys
    from consistnav_bt.trials.runner import run_trial
    from consistnav_bt.trials.synthetic import synthetic_episode, synthetic_sampler
    run_trial(sys.argv[1], sys.argv[2], sys.argv[3], workers=2, progress=False,
              episode_fn=synthetic_episode, sampler=synthetic_sampler,
              options={"step_seconds": 0.05})
""")


def children(pid):
    """Pids of the live processes whose parent is ``pid``."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == pid and fields[0] not in ("Z", "X"):
            out.append(int(stat.parent.name))
    return out


def test_sigkill_of_the_trial_takes_its_workers_with_it(files, tmp_path):
    tree, suite = files
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", SLOW, str(tree), str(suite), str(out)],
                            start_new_session=True, stderr=subprocess.PIPE)
    try:
        assert poll(lambda: len(children(proc.pid)) >= 2 and (out / "episodes.jsonl").exists())
        workers = children(proc.pid)
        pids = {json.loads(l)["timings"]["pid"] for l in (out / "episodes.jsonl").read_text().splitlines()}
        assert pids <= set(workers)
        os.kill(proc.pid, signal.SIGKILL)      # the parent only: its workers are orphans now
        proc.wait()
        assert poll(lambda: all(gone(p) for p in workers), tries=400, pause=0.05), \
            f"workers still alive: {[p for p in workers if not gone(p)]}"
        assert b"Traceback" not in proc.stderr.read()
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_a_second_live_run_on_the_same_out_is_refused(files, tmp_path):
    tree, suite = files
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", SLOW, str(tree), str(suite), str(out)],
                            start_new_session=True)
    try:
        assert poll(lambda: (out / "episodes.jsonl").exists())
        with pytest.raises(InputError) as info:
            run(tree, suite, out, resume=True, options={"step_seconds": 0.05})
        assert str(info.value) == (f"{out}: error[run-locked]: another run (pid {proc.pid}) is "
                                   f"using this folder; wait for it to end, or use another --out")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    resumed = run(tree, suite, out, resume=True, options={"step_seconds": 0.05}, workers=2,
                  episodes=4)
    assert len(resumed.records) == 4   # the dead run's lock went with it


FALLBACK_PARENT = textwrap.dedent("""
    import os, subprocess, sys
    child = subprocess.Popen([sys.executable, "-c", sys.argv[1], str(os.getpid()), sys.argv[3]],
                             stdout=subprocess.DEVNULL)
    print(child.pid, flush=True)
    if sys.argv[2] == "wait":   # let the child start watching before the parent goes
        sys.stdin.readline()
    # exit without waiting for the child: it is an orphan now
""")
FALLBACK_CHILD = textwrap.dedent("""
    import sys, time
    from consistnav_bt.trials import parent
    parent.set_parent_death_signal = lambda *a: False   # as where prctl does not exist
    parent.die_with_parent(int(sys.argv[1]), poll=0.05)
    open(sys.argv[2], "w").close()   # watching now
    time.sleep(600)
""")


@pytest.mark.parametrize("when", ["wait", "at-once"])
def test_without_prctl_the_parent_watch_ends_an_orphaned_worker(when, tmp_path):
    """``wait``: the parent dies while the child watches; ``at-once``: before the child
    even started watching (it must notice its parent is not the one it was given)."""
    ready = tmp_path / "watching"
    proc = subprocess.Popen([sys.executable, "-c", FALLBACK_PARENT, FALLBACK_CHILD, when,
                             str(ready)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    child = int(proc.stdout.readline())
    if when == "wait":
        assert poll(ready.exists)
        proc.stdin.write("go\n")
        proc.stdin.flush()
    proc.wait()
    try:
        assert poll(lambda: gone(child), tries=600, pause=0.05)
    finally:
        if not gone(child):
            os.kill(child, signal.SIGKILL)


ORPHAN = textwrap.dedent("""
    import multiprocessing as mp, os, sys
    from consistnav_bt.trials.backends import _worker_main
    from consistnav_bt.trials.plan import plan_trial
    from consistnav_bt.trials.suite import load_suite
    from consistnav_bt.trials.synthetic import synthetic_episode, synthetic_sampler
    from consistnav_bt.trials.worker import EpisodeContext
    suite = load_suite(sys.argv[1])
    task = plan_trial(suite, 0, sampler=synthetic_sampler)[0]
    parent, child = mp.Pipe()
    parent.send(task)
    parent.close()        # the parent's end is gone, as when the parent died
    _worker_main(child, synthetic_episode, EpisodeContext(tree_path="t", suite=suite),
                 os.getppid())
    print("returned quietly")
""")


def test_a_worker_whose_parent_pipe_is_gone_leaves_without_a_traceback(files):
    _, suite = files
    proc = subprocess.run([sys.executable, "-c", ORPHAN, str(suite)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "returned quietly"
    assert "Traceback" not in proc.stderr and "BrokenPipeError" not in proc.stderr


# -- Ray: a private local instance, or join and pass no resources ---------------------------
class _FakeRay:
    def __init__(self):
        self.calls = []

    def is_initialized(self):
        return False

    def init(self, **kwargs):
        self.calls.append(kwargs)
        raise ConnectionError("stop here")


@pytest.mark.parametrize("address, expected", [
    (None, {"address": "local", "num_cpus": 3, "include_dashboard": False,
            "log_to_driver": False, "configure_logging": False}),
    ("ray://head:10001", {"address": "ray://head:10001", "log_to_driver": False,
                          "configure_logging": False}),
])
def test_ray_init_starts_a_private_instance_or_joins_without_resources(files, tmp_path,
                                                                       monkeypatch, address,
                                                                       expected):
    from consistnav_bt.trials import backends

    fake = _FakeRay()
    monkeypatch.setattr(backends, "_ray_module", lambda: fake)
    tree, suite = files
    with pytest.raises(InputError, match=r"error\[bad-backend\]: cannot start or join Ray"):
        run(tree, suite, tmp_path / "out", backend="ray", workers=3, address=address)
    assert fake.calls == [expected]


def test_a_later_stack_setting_joins_config_and_a_resume_with_another_value_is_refused(files, tmp_path):
    tree, suite = files
    run(tree, suite, tmp_path / "out", episodes=2, config={"renderer": "tiny"})
    assert json.loads((tmp_path / "out" / "run.json").read_text())["config"]["renderer"] == "tiny"
    with pytest.raises(InputError) as info:
        run(tree, suite, tmp_path / "out", resume=True, config={"renderer": "egl"})
    assert 'cannot resume: config.renderer changed since the run started ("tiny" -> "egl"); ' \
           'use a new --out or --force-resume' in str(info.value)
    run(tree, suite, tmp_path / "out", resume=True, config={"renderer": "tiny"}, episodes=3)


def test_a_tree_edited_during_the_run_stops_it_without_mixing_two_trees(files, tmp_path):
    # each episode compiles the tree from disk: edited mid-run, the rest of the run would be
    # another tree's episodes under the first one's run.json
    tree, suite = files
    order = [t.episode_id for t in plan_trial(load_suite(suite), None, sampler=synthetic_sampler)]
    opts = {"check_tree": True, "faults": {"edit_tree": [order[4]]}}
    with pytest.raises(InputError) as err:
        run(tree, suite, tmp_path / "out", workers=1, options=opts)
    msg = str(err.value)
    assert "error[inputs-changed]" in msg and "tree.yaml changed since the run started" in msg
    assert "the 4 finished episodes are kept" in msg and "\n" not in msg
    kept = [json.loads(line) for line in (tmp_path / "out" / "episodes.jsonl").read_text().splitlines()]
    assert [r["episode_id"] for r in kept] == order[:4] and all(r["error"] is None for r in kept)
    # restored, the run resumes and ends as one uninterrupted run of the same tree
    tree.write_text(tree.read_text().replace("# edited during the run\n", ""))
    resumed = run(tree, suite, tmp_path / "out", workers=1, resume=True, force_resume=True,
                  options={"check_tree": True})            # (the fault option is left out)
    clean = run(tree, suite, tmp_path / "clean", workers=1, options={"check_tree": True})
    assert by_id(resumed.records) == by_id(clean.records)
