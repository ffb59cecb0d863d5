"""The commit stamp of a run (run.json's ``commit``) and the mixed-commits check."""

from __future__ import annotations

import json
import subprocess

import pytest

from consistnav_bt.errors import InputError
from consistnav_bt.trials import commit
from consistnav_bt.trials.runner import run_trial
from consistnav_bt.trials.synthetic import synthetic_episode, synthetic_sampler


def git(root, *args) -> str:
    return subprocess.run(["git", "-C", str(root), "-c", "user.name=t", "-c", "user.email=t@t",
                           *args], check=True, capture_output=True, text=True).stdout.strip()


@pytest.fixture
def checkout(tmp_path):
    """A git checkout with code, docs and a .gitignore, one commit."""
    root = tmp_path / "repo"
    (root / "consistnav_bt").mkdir(parents=True)
    (root / "docs").mkdir()
    (root / "consistnav_bt" / "a.py").write_text("A = 1\n")
    (root / "docs" / "x.md").write_text("# x\n")
    (root / ".gitignore").write_text("__pycache__/\n")
    git(root, "init", "-q")
    git(root, "add", "-A")
    git(root, "commit", "-qm", "one")
    return root


def test_a_clean_checkout_is_its_head_commit(checkout):
    sha = git(checkout, "rev-parse", "HEAD")
    assert commit.code_commit(checkout) == sha and len(sha) == 40
    (checkout / "docs" / "x.md").write_text("# changed\n")          # not code
    (checkout / "notes.txt").write_text("scratch\n")                 # untracked, not code
    (checkout / "consistnav_bt" / "__pycache__").mkdir()
    (checkout / "consistnav_bt" / "__pycache__" / "a.pyc").write_bytes(b"\0")   # ignored
    assert commit.code_commit(checkout) == sha


@pytest.mark.parametrize("change", ["edit", "new_tree", "deleted"])
def test_changed_code_makes_it_dirty(checkout, change):
    sha = git(checkout, "rev-parse", "HEAD")
    if change == "edit":
        (checkout / "consistnav_bt" / "a.py").write_text("A = 2\n")
    elif change == "new_tree":   # an uncommitted peer tree changes what ablate runs
        (checkout / "trees" / "peers").mkdir(parents=True)
        (checkout / "trees" / "peers" / "careful.yaml").write_text("version: 1\n")
    else:
        (checkout / "consistnav_bt" / "a.py").unlink()
    assert commit.code_commit(checkout) == sha + "+dirty"


def test_outside_a_checkout_of_its_own_the_commit_is_unknown(tmp_path, checkout):
    assert commit.code_commit(tmp_path / "nowhere") == "unknown"       # no repository
    (checkout / "sub").mkdir()
    assert commit.code_commit(checkout / "sub") == "unknown"          # inside another's
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    git(fresh, "init", "-q")
    assert commit.code_commit(fresh) == "unknown"                     # no commit yet


def test_run_commits_the_start_and_each_other_resume():
    assert commit.run_commits({}) == ["unknown"]
    run = {"commit": "a" * 40, "resumes": [{"commit": "a" * 40}, {"forced": False},
                                           {"commit": "b" * 40}]}
    assert commit.run_commits(run) == ["a" * 40, "b" * 40]
    assert commit.commit_of(run) == f"{'a' * 40} then {'b' * 40}"
    assert commit.short("c" * 40 + "+dirty") == "cccccccccccc+dirty"


def test_check_one_commit_names_the_two_runs_their_commits_and_the_fix():
    runs = [("runs/a", {"commit": "a" * 40}), ("runs/b", {"commit": "a" * 40})]
    assert commit.check_one_commit(runs, "FIX") == "a" * 40
    with pytest.raises(InputError) as info:
        commit.check_one_commit(runs + [("runs/c", {"commit": "c" * 40 + "+dirty"})],
                                "git checkout {commit}, rerun {odd}")
    assert str(info.value) == (
        "runs/c/run.json: error[mixed-commits]: runs runs/a (commit aaaaaaaaaaaa) and runs/c "
        "(commit cccccccccccc+dirty) were made at different commits; git checkout aaaaaaaaaaaa, "
        "rerun runs/c")


SUITE = """version: 1
name: synth
scenes: {generator: apartment, seeds: [1, 2]}
episodes_per_scene: 2
protocol: {max_steps: 30}
"""


def test_a_run_stamps_its_commit_and_code_and_each_resume_its_own(tmp_path):
    (tmp_path / "s.yaml").write_text(SUITE)
    tree = tmp_path / "t.yaml"
    tree.write_text("version: 1\nname: t\nroot: Running\n")
    kw = dict(episode_fn=synthetic_episode, sampler=synthetic_sampler, progress=False)
    run_trial(tree, tmp_path / "s.yaml", tmp_path / "out", episodes=2, **kw)
    here = commit.code_commit()
    run_file = tmp_path / "out" / "run.json"
    run = json.loads(run_file.read_text())
    assert run["commit"] == here and run["code"] == commit.code_version()
    # as if the run had started at another commit with other code: the start stays, the
    # resume adds its own commit and code version
    run_file.write_text(json.dumps({**run, "commit": "e" * 40, "code": "e" * 16}))
    run_trial(tree, tmp_path / "s.yaml", tmp_path / "out", resume=True, **kw)
    run = json.loads(run_file.read_text())
    assert run["commit"] == "e" * 40 and run["resumes"][-1]["commit"] == here
    assert run["code"] == "e" * 16 and run["resumes"][-1]["code"] == commit.code_version()
    assert commit.run_commits(run) == ["e" * 40, here]


# -- the same code across docs-only commits ------------------------------------------------------

def test_a_docs_only_commit_keeps_the_code_version_a_code_commit_changes_it(checkout):
    before = commit.code_version(checkout)
    assert before and len(before) == 16
    (checkout / "docs" / "x.md").write_text("# reworded\n")
    git(checkout, "commit", "-qam", "docs only")
    assert commit.code_version(checkout) == before                     # HEAD moved, code did not
    (checkout / "consistnav_bt" / "a.py").write_text("A = 3\n")
    assert commit.code_version(checkout) is None                       # dirty: no version
    git(checkout, "commit", "-qam", "code")
    assert commit.code_version(checkout) not in (None, before)


def test_a_resume_after_a_docs_only_commit_is_the_same_code():
    a, b, c = "a" * 40, "b" * 40, "c" * 40
    run = {"commit": a, "code": "1" * 16,
           "resumes": [{"commit": b, "code": "1" * 16}, {"commit": c, "code": "2" * 16}]}
    assert commit.run_commits(run) == [a, c]                           # b held a's code
    assert commit.same_code({"commit": a, "code": None}, {"commit": a, "code": "1" * 16})
    assert not commit.same_code({"commit": a, "code": None}, {"commit": b, "code": None})


def test_runs_at_two_commits_with_one_code_version_share_a_table():
    a, b = "a" * 40, "b" * 40
    runs = [("runs/a", {"commit": a, "code": "1" * 16}), ("runs/b", {"commit": b, "code": "1" * 16})]
    assert commit.check_one_commit(runs, "FIX") == a
    with pytest.raises(InputError, match="were made at different commits"):
        commit.check_one_commit(runs + [("runs/c", {"commit": "c" * 40, "code": "2" * 16})], "FIX")
    with pytest.raises(InputError, match="were made at different commits"):   # no versions: by commit
        commit.check_one_commit([("runs/a", {"commit": a}), ("runs/b", {"commit": b})], "FIX")


def test_ablate_resumes_after_a_docs_only_commit_and_refuses_after_a_code_commit(tmp_path):
    from consistnav_bt.trials.ablate import check_commits, ablation_variants

    variants = ablation_variants()[:1]
    sub = tmp_path / variants[0].key
    sub.mkdir()
    (sub / "run.json").write_text(json.dumps({"tree": "t", "suite": "s", "commit": "a" * 40,
                                              "code": "1" * 16}))
    check_commits(tmp_path, variants, "b" * 40, "1" * 16)                # docs-only in between
    with pytest.raises(InputError) as info:
        check_commits(tmp_path, variants, "b" * 40, "2" * 16)
    assert info.value.code == "mixed-commits" and "aaaaaaaaaaaa" in str(info.value)
