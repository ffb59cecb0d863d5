"""``consistnav-bt replay``: a tick's tree and diff, --when expressions, and bad input.

The snapshot is recorded here from a hand-built tree shaped like the executive: a selector
of state-gated branches, each a sequence that starts with a state check.
"""

from __future__ import annotations

import py_trees
import pytest
from py_trees.common import Status

from consistnav_bt import cli
from consistnav_bt.debug import replay
from consistnav_bt.debug.expressions import ExpressionError, matching_ticks, tokenize
from consistnav_bt.debug.reader import read_snapshot
from consistnav_bt.debug.recorder import SnapshotRecorder
from consistnav_bt.engine import blackboard
from consistnav_bt.engine.behaviour import Leaf

#: step -> state the executive enters at that step (SEARCH before)
SCRIPT = {2: "SUSPECT", 4: "APPROACH", 6: "VERIFY", 8: "FAILOVER", 9: "SEARCH"}


class InState(Leaf):
    READS = ("/exec/state",)

    def __init__(self, state):
        super().__init__(f"In{state.title().replace('_', '')}")
        self.state = state

    def update(self):
        return Status.SUCCESS if self.read("/exec/state") == self.state else Status.FAILURE


class Advance(Leaf):
    """Follows SCRIPT; fails at step 7 (the VERIFY check that sends the run to FAILOVER)."""

    READS = ("/obs/step", "/exec/state")
    WRITES = ("/exec/state", "/exec/entered_step", "/exec/transitions", "/exec/active", "/act/action")
    FORCES = (("*", "*"),)

    def update(self):
        step = self.read("/obs/step")
        if step + 1 in SCRIPT:
            self.transition(SCRIPT[step + 1], "script")
        if step == 3:
            self.write("/exec/active", 2)
        self.write("/act/action", "STOP" if step == 10 else ("LEFT" if step % 3 == 0 else "FORWARD"))
        return Status.FAILURE if step == 7 else Status.SUCCESS


def build_tree():
    branches = []
    for st in ("SEARCH", "SUSPECT", "APPROACH", "VERIFY", "FAILOVER"):
        branches.append(py_trees.composites.Sequence(f"branch {st}", memory=False,
                                                     children=[InState(st), Advance(f"Step{st.title()}")]))
    branches.append(py_trees.behaviours.Success("Idle"))
    root = py_trees.composites.Sequence("step", memory=False, children=[
        py_trees.composites.Selector("executive", memory=False, children=branches),
        py_trees.behaviours.Success("EmitAction"),
    ])
    return py_trees.trees.BehaviourTree(root)


@pytest.fixture(scope="module")
def snap_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "ep.snap.jsonl.gz"
    blackboard.reset()
    tree = build_tree()
    with SnapshotRecorder(path, tree, sources={"trees/t.yaml": "version: 1\nname: t\n"},
                          meta={"episode": "ep7", "seed": 7}):
        for step in range(11):
            blackboard.storage()["/obs/step"] = step
            tree.tick()
    return path


@pytest.fixture(scope="module")
def snap(snap_path):
    return read_snapshot(snap_path)


def run_cli(capsys, *argv):
    code = cli.main(["replay", *map(str, argv)])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


# -- the states the script produces ---------------------------------------------------------
def test_the_recorded_run_follows_the_script(snap):
    states = [t.state for t in snap.ticks]
    assert states == ["SEARCH", "SUSPECT", "SUSPECT", "APPROACH", "APPROACH", "VERIFY", "VERIFY",
                      "FAILOVER", "SEARCH", "SEARCH", "SEARCH"]


# -- --tick ---------------------------------------------------------------------------------
def test_tick_shows_each_nodes_status_in_py_trees_style(capsys, snap_path):
    code, out, err = run_cli(capsys, snap_path, "--tick", 7, "--ascii")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert "tick 7 of 0..10 (step 7)" in lines[0]
    assert "state: FAILOVER  (changed from VERIFY)" in out
    tree = {line.strip().split(" ", 1)[1]: line for line in lines if line.lstrip().startswith(("[", "-->"))}
    # at step 7 the VERIFY branch runs and StepVerify fails, so the selector moves on
    assert tree["InSearch [x]"] and tree["InSuspect [x]"] and tree["InApproach [x]"]
    assert "InVerify [o]" in tree and "StepVerify [x]" in tree and "branch VERIFY [x]" in tree
    # StepVerify moved the state to FAILOVER before failing, so the FAILOVER branch ran too
    assert "InFailover [o]" in tree and "StepFailover [x]" in tree
    assert "Idle [o]" in tree and "executive [o]" in tree
    # nodes behind a failed check did not run
    assert "StepSearch -- not ticked" in tree and "StepApproach -- not ticked" in tree
    assert lines[4] == "[-] step [o]" and lines[5] == "    [o] executive [o]"
    assert "        [-] branch SEARCH [x]" in lines and "            --> StepSearch -- not ticked" in lines


def test_tick_unicode_symbols_and_the_blackboard_diff(capsys, snap_path):
    code, out, _ = run_cli(capsys, snap_path, "--tick", 3)
    assert code == 0
    assert "--> StepSuspect [\u2713]" in out and "--> InSearch [\u2715]" in out
    assert "blackboard changes at tick 3:" in out
    assert '/exec/active = 2  (was -1)' in out
    assert '/exec/state = "APPROACH"  (was "SUSPECT")' in out
    assert "/obs/step = 3  (was 2)" in out
    assert "/exec/counters" not in out.split("blackboard changes")[1]  # unchanged: not listed


def test_tick_zero_lists_every_key_and_negative_ticks_count_from_the_end(capsys, snap_path):
    _, out, _ = run_cli(capsys, snap_path, "--tick", 0)
    assert "the first tick records every key" in out and "/exec/counters = {}" in out
    _, out, _ = run_cli(capsys, snap_path, "--tick", -1)
    assert "tick 10 of 0..10" in out and "action: STOP" in out


def test_full_and_visited_only(capsys, snap_path):
    _, out, _ = run_cli(capsys, snap_path, "--tick", 5, "--full", "--visited-only", "--ascii")
    assert "blackboard after tick 5" in out and "  /exec/active = 2" in out and "* /obs/step = 5" in out
    assert "[-] branch FAILOVER -- not ticked\n            ...\n" in out


def test_overview_and_sources(capsys, snap_path):
    _, out, _ = run_cli(capsys, snap_path)
    assert "11 ticks, complete" in out and 'episode="ep7"' in out and "seed=7" in out
    assert "states: SEARCH 0, SUSPECT 1-2, APPROACH 3-4, VERIFY 5-6, FAILOVER 7, SEARCH 8-10" in out
    assert "leaves that returned FAILURE most often: InSearch 7, InSuspect 5" in out and "StepVerify 1" in out
    _, out, _ = run_cli(capsys, snap_path, "--sources")
    assert out == "== trees/t.yaml ==\nversion: 1\nname: t\n"


# -- --when ---------------------------------------------------------------------------------
@pytest.mark.parametrize("expr, ticks", [
    ("state changed", [1, 3, 5, 7, 8]),
    ("state == VERIFY", [5, 6]),
    ("state != SEARCH and state != SUSPECT", [3, 4, 5, 6, 7]),
    ("StepVerify == FAILURE", [7]),
    ("Idle == SUCCESS", [7]),
    ("StepFailover == FAILURE and state == FAILOVER", [7]),
    ("StepFailover == NOT_TICKED", [0, 1, 2, 3, 4, 5, 6, 9, 10]),
    ("StepVerify changed", [6, 7, 8]),
    ("/act/action == STOP", [10]),
    ("action == LEFT", [0, 3, 6, 9]),
    ("/exec/active changed", [3]),
    ("/exec/active >= 0 and not state == SEARCH", [3, 4, 5, 6, 7]),
    ("state == SEARCH or /act/action == STOP", [0, 8, 9, 10]),
    ("(state == VERIFY or state == FAILOVER) and step >= 6", [6, 7]),
    ("'branch VERIFY' == FAILURE", [7, 8]),
    ("tick < 2", [0, 1]),
    ("/exec/state == \"VERIFY\"", [5, 6]),
])
def test_when_forms(snap, expr, ticks):
    assert matching_ticks(snap, expr) == ticks


def test_when_nesting_up_to_the_limit_still_works(snap):
    deep = "(" * 32 + "not " * 31 + "state changed" + ")" * 32   # 63 levels, an odd count of nots
    assert matching_ticks(snap, deep) == matching_ticks(snap, "not state changed")


def test_when_on_the_command_line(capsys, snap_path):
    code, out, _ = run_cli(capsys, snap_path, "--when", "state changed")
    assert code == 0
    assert out.splitlines()[0] == "tick 1  step 1  state SUSPECT  action FORWARD"
    assert out.splitlines()[-1] == "5 of 11 ticks match 'state changed'"


@pytest.mark.parametrize("expr, needle", [
    ("state == VERFY", "did you mean 'VERIFY'"),
    ("StepVerfy == FAILURE", "did you mean 'StepVerify'"),
    ("StepVerify == FAILED", "did you mean 'FAILURE'"),
    ("/exec/activ changed", "did you mean '/exec/active'"),
    ("state == VERIFY and", "ends where a condition should start"),
    ("state VERIFY", "expected 'changed' or a comparison"),
    ("(state changed", "expected ')'"),
    ("state changed extra", "join conditions with 'and' or 'or'"),
    ("", "empty"),
    ("state == VERIFY; rm -rf /", "unexpected character ';'"),
    ("__import__('os') changed", "expected 'changed' or a comparison"),
    ("step changed", "holds at every tick"),
    ("state > VERIFY", "compared with == or !="),
    ("/obs/step > high", "compares numbers"),
    # 5,000 nested parentheses or nots: a one-line error, not a RecursionError
    ("(" * 5000 + "state changed" + ")" * 5000, "nest more than 64 deep"),
    ("not " * 5000 + "state changed", "nest more than 64 deep"),
])
def test_bad_expressions_are_one_line_errors(capsys, snap_path, snap, expr, needle):
    with pytest.raises(ExpressionError) as info:
        matching_ticks(snap, expr)
    assert needle in str(info.value)
    code, out, err = run_cli(capsys, snap_path, "--when", expr)
    assert code == 1 and out == ""
    assert len(err.strip().splitlines()) == 1 and "error[bad-expression]" in err and str(snap_path) in err


def test_tokens_carry_their_columns():
    assert [(t.kind, t.col) for t in tokenize("a == -1")] == [("word", 1), ("op", 3), ("number", 6), ("end", 8)]


# -- bad files and usage --------------------------------------------------------------------
def test_tick_out_of_range_is_a_one_line_error(capsys, snap_path):
    code, out, err = run_cli(capsys, snap_path, "--tick", 11)
    assert code == 1 and out == ""
    assert err.strip() == (f"{snap_path}: error[tick-range]: tick 11 is out of range: the snapshot has "
                           "ticks 0..10; use --tick 0..10 (or -1 for the last)")


@pytest.mark.parametrize("content", [b"", b"not a snapshot\n", b"\x1f\x8b\x08garbage", b"\x00" * 64])
def test_bad_files_never_print_a_traceback(capsys, tmp_path, content):
    p = tmp_path / "bad.snap.jsonl.gz"
    p.write_bytes(content)
    for extra in ([], ["--tick", "0"], ["--when", "state changed"]):
        code, out, err = run_cli(capsys, p, *extra)
        assert code == 1 and out == ""
        assert len(err.strip().splitlines()) == 1 and str(p) in err and "error[" in err


def test_a_missing_file(capsys, tmp_path):
    code, _, err = run_cli(capsys, tmp_path / "missing.gz", "--tick", 0)
    assert code == 1 and "missing.gz: error[snapshot-missing]: no such file" in err


def test_a_truncated_file_replays_with_one_warning(capsys, tmp_path, snap_path):
    raw = snap_path.read_bytes()
    p = tmp_path / "cut.snap.jsonl.gz"
    p.write_bytes(raw[: len(raw) - 20])
    code, out, err = run_cli(capsys, p, "--when", "state changed")
    assert code == 0 and len(err.strip().splitlines()) == 1 and "warning[snapshot-damaged]" in err
    assert "ticks match" in out


def test_usage_errors_exit_2(capsys, snap_path):
    with pytest.raises(SystemExit) as info:
        cli.main(["replay", str(snap_path), "--tick", "1", "--when", "state changed"])
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        cli.main(["replay", str(snap_path), "--tick", "one"])
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        cli.main(["replay"])
    assert info.value.code == 2
    capsys.readouterr()


def test_render_functions_are_pure(snap):
    text = replay.render_tick(snap, 2, unicode=False)
    assert text == replay.render_tick(snap, 2, unicode=False)
    assert "InSuspect [o]" in text
