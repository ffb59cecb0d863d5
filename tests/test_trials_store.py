"""The results folder: atomic appends, torn last lines, refusing and resuming runs."""

import json

import pytest

from consistnav_bt.errors import InputError
from consistnav_bt.trials.store import EPISODES_FILE, ResultStore, read_jsonl

ID = {"tree": "t", "tree_digest": "1", "suite": "s", "suite_digest": "2", "seed": 0,
      "overrides": {}}


def rec(i):
    return {"episode_id": f"e{i}", "success": True}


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


@pytest.mark.parametrize("key, value, option", [("tree", "other", "--tree"),
                                                ("suite", "val", "--suite"),
                                                ("seed", 3, "--seed"),
                                                ("overrides", {"tau_c": 0.2}, "--set")])
def test_resume_of_a_different_run_is_refused(tmp_path, key, value, option):
    ResultStore.open(tmp_path / "run", ID).close()
    with pytest.raises(InputError) as info:
        ResultStore.open(tmp_path / "run", {**ID, key: value}, resume=True)
    msg = str(info.value)
    assert "cannot resume" in msg and option in msg and "\n" not in msg


def test_resume_nothing(tmp_path):
    with pytest.raises(InputError, match="nothing to resume"):
        ResultStore.open(tmp_path / "none", ID, resume=True)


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


def test_corruption_in_the_middle_is_an_error(tmp_path):
    path = tmp_path / EPISODES_FILE
    path.write_text('{"episode_id": "e0"}\nnot json\n{"episode_id": "e2"}\n')
    with pytest.raises(InputError, match=r"episodes.jsonl:2:1: error\[bad-results\]"):
        read_jsonl(path)
