"""The results folder: atomic appends, torn last lines, checked records, the folder lock,
refusing and resuming runs (what changed, --force-resume), unwritable folders."""

import json
import os

import pytest

from consistnav_bt.errors import InputError
from consistnav_bt.trials import identity as ident
from consistnav_bt.trials.lock import FolderLock
from consistnav_bt.trials.record import RECORD_FIELDS, EpisodeRecord
from consistnav_bt.trials.store import (EPISODES_FILE, RUN_FILE, ResultStore, load_run, read_jsonl,
                                        read_run_file)


def make_id(**changes):
    """A small but complete identity (what identity.build returns), its hash filled in."""
    base = {"tree": "t", "tree_path": "t.yaml", "suite": "s", "suite_path": "s.yaml", "seed": 0,
            "overrides": {}, "episode_fn": "m.f", "config": {"perception": {}},
            "params": {"tree": {}, "leaves": []},
            "inputs": {"trees/t.yaml": {"kind": "tree", "sha256": "1"},
                       "trees/subtrees/guards.yaml": {"kind": "tree", "sha256": "2"},
                       "scenes/suites/s.yaml": {"kind": "suite", "sha256": "3"}}}
    base.update(changes)
    base["run_hash"] = ident.run_hash(base)
    return base


ID = make_id()


def rec(i, **fields):
    """A well-formed record (what the runner writes), episode id ``e<i>``."""
    r = EpisodeRecord(episode_id=f"e{i}", scene="apartment-0001", scene_seed=1, target="bed",
                      seed=i, success=True, spl=1.0, steps=3, max_steps=10, stopped=True,
                      path_length=1.0, geodesic=1.0, distance_to_goal=0.1, feasible=True,
                      final_state="SUCCESS", failure_cause="success").to_dict()
    r.update(fields)
    return r


def line(record):
    return json.dumps(record, separators=(",", ":"))


def test_append_writes_whole_lines_and_reads_back(tmp_path):
    store = ResultStore.open(tmp_path / "run", ID)
    for i in range(3):
        store.append(rec(i))
    store.append(rec(1))  # a duplicate id is never written twice
    store.close()
    lines = (tmp_path / "run" / EPISODES_FILE).read_text().splitlines()
    assert [json.loads(l)["episode_id"] for l in lines] == ["e0", "e1", "e2"]


def test_existing_folder_is_refused_without_resume(tmp_path):
    ResultStore.open(tmp_path / "run", ID).close()
    with pytest.raises(InputError) as info:
        ResultStore.open(tmp_path / "run", ID)
    assert "use --resume" in str(info.value) and "another --out" in str(info.value)
    assert "\n" not in str(info.value)


def test_empty_existing_folder_is_fine(tmp_path):
    (tmp_path / "run").mkdir()
    ResultStore.open(tmp_path / "run", ID).close()


def test_a_folder_holding_only_a_stale_lock_file_is_empty(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / ".lock").write_text("12345\n")  # a run killed before run.json
    ResultStore.open(tmp_path / "run", ID).close()
    assert (tmp_path / "run" / RUN_FILE).is_file()


@pytest.mark.parametrize("key, value, option", [("tree", "other", "--tree"),
                                                ("suite", "val", "--suite"),
                                                ("seed", 3, "--seed"),
                                                ("overrides", {"tau_c": 0.2}, "--set")])
def test_resume_of_a_different_run_is_refused_even_when_forced(tmp_path, key, value, option):
    ResultStore.open(tmp_path / "run", ID).close()
    for force in (False, True):
        with pytest.raises(InputError) as info:
            ResultStore.open(tmp_path / "run", make_id(**{key: value}), resume=True,
                             force_resume=force)
        msg = str(info.value)
        assert "cannot resume" in msg and option in msg and "\n" not in msg


def test_a_changed_input_file_is_named_in_one_line_and_force_resume_records_it(tmp_path):
    store = ResultStore.open(tmp_path / "run", ID)
    store.append(rec(0))
    store.close()
    inputs = {**ID["inputs"], "trees/subtrees/guards.yaml": {"kind": "tree", "sha256": "22"}}
    changed = make_id(inputs=inputs)
    with pytest.raises(InputError) as info:
        ResultStore.open(tmp_path / "run", changed, resume=True)
    assert str(info.value) == (
        f"{tmp_path / 'run' / RUN_FILE}: error[bad-resume]: cannot resume: "
        f"trees/subtrees/guards.yaml changed since the run started; use a new --out or "
        f"--force-resume")
    store = ResultStore.open(tmp_path / "run", changed, force_resume=True)
    assert store.finished_ids() == {"e0"}
    store.close()
    run = json.loads((tmp_path / "run" / RUN_FILE).read_text())
    assert run["run_hash"] == changed["run_hash"]        # later records: the new identity
    (entry,) = run["resumes"]
    assert entry["forced"] is True and entry["records_before"] == 1
    assert entry["changes"] == ["trees/subtrees/guards.yaml changed since the run started"]
    assert entry["previous_run_hash"] == ID["run_hash"]
    # the next resume compares with the identity it was forced to: nothing changed now
    ResultStore.open(tmp_path / "run", changed, resume=True).close()
    run = json.loads((tmp_path / "run" / RUN_FILE).read_text())
    assert [e["forced"] for e in run["resumes"]] == [True, False]


def test_several_changes_name_the_first_and_count_the_rest(tmp_path):
    ResultStore.open(tmp_path / "run", ID).close()
    inputs = {k: {**v, "sha256": v["sha256"] + "x"} for k, v in ID["inputs"].items()}
    with pytest.raises(InputError) as info:
        ResultStore.open(tmp_path / "run", make_id(inputs=inputs, config={"perception": {"x": 1}}),
                         resume=True)
    msg = str(info.value)
    assert "cannot resume: trees/subtrees/guards.yaml changed since the run started (and 3 more:" in msg
    assert "\n" not in msg


def test_config_and_params_changes_are_named():
    a = make_id(params={"tree": {"k_s": 12}, "leaves": [
        {"at": "t.yaml:3:5", "type": "Guard", "name": "G", "params": {"patience": 20}}]})
    b = make_id(params={"tree": {"k_s": 12}, "leaves": [
        {"at": "t.yaml:3:5", "type": "Guard", "name": "G", "params": {"patience": 45}}]},
        config={"perception": {}, "renderer": "egl"})
    assert ident.changes(a, b) == [
        'config.renderer changed since the run started (null -> "egl")',
        "the params of leaf G (Guard at t.yaml:3:5) changed since the run started "
        "(patience: 20 -> 45)"]
    assert ident.changes(a, a) == []


def test_a_run_from_before_run_hashes_is_refused_with_a_way_out(tmp_path):
    (tmp_path / "run").mkdir()
    old = {"tree": "t", "tree_digest": "1", "suite": "s", "suite_digest": "2", "seed": 0,
           "overrides": {}, "episode_fn": "m.f"}
    (tmp_path / "run" / RUN_FILE).write_text(json.dumps(old))
    with pytest.raises(InputError, match="older consistnav-bt.*--force-resume"):
        ResultStore.open(tmp_path / "run", ID, resume=True)
    ResultStore.open(tmp_path / "run", ID, force_resume=True).close()


def test_resume_nothing(tmp_path):
    with pytest.raises(InputError, match="nothing to resume"):
        ResultStore.open(tmp_path / "none", ID, resume=True)
    assert not (tmp_path / "none").exists()


def test_torn_last_line_is_dropped_and_truncated_on_resume(tmp_path):
    store = ResultStore.open(tmp_path / "run", ID)
    store.append(rec(0))
    store.append(rec(1))
    store.close()
    path = tmp_path / "run" / EPISODES_FILE
    with open(path, "ab") as fh:
        fh.write(b'{"episode_id": "e2", "succ')  # a kill in the middle of a write
    assert [r["episode_id"] for r in read_jsonl(path)] == ["e0", "e1"]
    store = ResultStore.open(tmp_path / "run", ID, resume=True)
    assert store.finished_ids() == {"e0", "e1"}
    store.append(rec(2))
    store.close()
    assert [json.loads(l)["episode_id"] for l in path.read_text().splitlines()] == ["e0", "e1", "e2"]


def test_corruption_in_the_middle_is_an_error_at_the_json_column(tmp_path):
    path = tmp_path / EPISODES_FILE
    path.write_text(line(rec(0)) + '\n{"episode_id": "e1", "success": tru}\n' + line(rec(2)) + "\n")
    with pytest.raises(InputError) as info:
        read_jsonl(path)
    assert str(info.value).startswith(f"{path}:2:33: error[bad-results]: corrupt episode record")


@pytest.mark.parametrize("fields, field, needle", [
    ({"success": "yes"}, "success", 'success must be true, false or null, not "yes"'),
    ({"steps": -1}, "steps", "steps must be a non-negative integer, not -1"),
    ({"failure_cause": "bad_luck"}, "failure_cause", "failure_cause must be one of success"),
    ({"error": "boom"}, "error", 'error must be null or {"message"'),
    ({"spl": 3.0}, "spl", "spl must be a number in [0, 1] or null, not 3.0"),
    ({"failure_cause": "timeout"}, "failure_cause", "disagrees with success true"),
])
def test_a_record_of_the_wrong_shape_is_refused_at_its_field(tmp_path, fields, field, needle):
    path = tmp_path / EPISODES_FILE
    bad = line(rec(1, **fields))
    path.write_text(line(rec(0)) + "\n" + bad + "\n")
    col = bad.index(f'"{field}":') + len(f'"{field}":') + 1
    with pytest.raises(InputError) as info:
        read_jsonl(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}:2:{col}: error[bad-record]: bad episode record: ") and needle in msg
    assert "\n" not in msg


def test_a_record_with_only_an_id_is_refused(tmp_path):
    path = tmp_path / EPISODES_FILE
    path.write_text('{"episode_id":"x"}\n')
    with pytest.raises(InputError) as info:
        read_jsonl(path)
    assert str(info.value).startswith(f"{path}:1:1: error[bad-record]: bad episode record: "
                                      f"the record lacks {len(RECORD_FIELDS) - 1} of the "
                                      f"{len(RECORD_FIELDS)} fields")


def test_report_reading_refuses_a_yes_success_instead_of_counting_it(tmp_path):
    (tmp_path / RUN_FILE).write_text(json.dumps(ID))
    (tmp_path / EPISODES_FILE).write_text(line(rec(0, success="yes")) + "\n")
    with pytest.raises(InputError, match=r"episodes.jsonl:1:\d+: error\[bad-record\]"):
        load_run(tmp_path)


@pytest.mark.parametrize("text, place, needle", [
    ('{"tree": "t", "suite": ', "1:24", "not valid JSON"),
    ("", "1:1", "is empty"),
    ('[1, 2]', "1:1", "must be a JSON object"),
    ('{\n  "tree": 5,\n  "suite": "s"\n}', "2:11", "'tree' must be a string"),
    ('{"suite": "s"}', "1:1", "lacks 'tree'"),
])
def test_a_bad_run_json_is_one_positioned_line(tmp_path, text, place, needle):
    path = tmp_path / RUN_FILE
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_run_file(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}:{place}: error[bad-run]: ") and needle in msg, msg


def test_a_second_live_run_on_a_folder_is_refused_naming_the_folder_and_holder(tmp_path):
    store = ResultStore.open(tmp_path / "run", ID)
    try:
        with pytest.raises(InputError) as info:
            ResultStore.open(tmp_path / "run", ID, resume=True)
        assert str(info.value) == (f"{tmp_path / 'run'}: error[run-locked]: another run "
                                   f"(pid {os.getpid()}) is using this folder; wait for it to "
                                   f"end, or use another --out")
    finally:
        store.close()
    ResultStore.open(tmp_path / "run", ID, resume=True).close()  # released: fine now


def test_the_lock_is_released_when_opening_fails(tmp_path):
    ResultStore.open(tmp_path / "run", ID).close()
    with pytest.raises(InputError, match="cannot resume"):
        ResultStore.open(tmp_path / "run", make_id(seed=5), resume=True)
    with FolderLock(tmp_path / "run") as lock:
        assert lock.held


@pytest.mark.parametrize("out", ["/proc/x", "/proc/self/status/sub"])
def test_an_unwritable_out_is_bad_out_naming_the_path(out):
    with pytest.raises(InputError) as info:
        ResultStore.open(out, ID)
    msg = str(info.value)
    assert msg.startswith(f"{out}: error[bad-out]: ") and "\n" not in msg
