"""``make demo``'s "how sure" lines, on hand-made records (the demo itself takes minutes)."""

from __future__ import annotations

from consistnav_bt.demo import how_sure
from consistnav_bt.trials.analysis import paired
from consistnav_bt.trials.report import diff_cell


def rec(eid: str, success: bool, spl: float = 0.5) -> dict:
    return {"episode_id": eid, "target": "sofa", "success": success, "stopped": True,
            "steps": 60, "path_length": 6.0, "spl": spl if success else 0.0, "error": None,
            "evidence": {"stop_nearest": None, "frontiers_remaining": 2}}


# 16 episodes, as the default suite: the baseline solves 4, the executive 11
BASE = [rec(f"e{i:02d}", i < 4, spl=0.6) for i in range(16)]
EXEC = [rec(f"e{i:02d}", i < 11, spl=0.4) for i in range(16)]


def test_how_sure_prints_both_intervals_mcnemar_and_where_the_measurement_is():
    text = how_sure(BASE, EXEC, "non_executive", "consistnav")
    p = paired(BASE, EXEC)
    lines = text.splitlines()
    assert lines[0].startswith("How sure, on these 16 episodes (consistnav - non_executive")
    assert lines[1] == (f"  SR  {diff_cell(p['sr_diff'], p['sr_ci'])} points (exact McNemar p = "
                        f"{p['p']:.3f}; 7 episodes only consistnav solved, 0 only non_executive)")
    assert lines[1].startswith("  SR  +43.8 [")
    assert lines[2] == f"  SPL {diff_cell(p['spl_diff'], p['spl_ci'])} points"
    assert lines[3].startswith("An interval this wide is all 16 episodes can tell")
    assert lines[3].endswith("see docs/results.md.")
    # sixteen episodes: the interval is tens of points wide, the point of printing it
    lo, hi = p["sr_ci"]
    assert hi - lo > 0.2 and lo <= p["sr_diff"] <= hi
    assert how_sure(BASE, EXEC, "non_executive", "consistnav") == text   # deterministic


def test_how_sure_of_equal_runs_and_of_runs_without_shared_episodes():
    same = how_sure(BASE, BASE, "a", "b").splitlines()
    assert same[1].startswith("  SR  0.0 [0.0, 0.0] points (exact McNemar p = 1.000")
    assert same[2] == "  SPL 0.0 [0.0, 0.0] points"
    apart = how_sure([rec("x", True)], [rec("y", True)], "a", "b")
    assert apart == "a and b share no finished episode: nothing to compare. The measurement is " \
                    "in docs/results.md."
