"""SR, SPL (eq. exp_metrics), cause fractions and how error records count."""

import pytest

from consistnav_bt.trials.metrics import (cause_fractions, episode_spl, per_category, spl,
                                          success_rate, summarize)


def rec(eid, success, path, geo, cause, target="chair", error=None):
    return {"episode_id": eid, "target": target, "success": success, "path_length": path,
            "geodesic": geo, "failure_cause": cause, "error": error}


RECORDS = [
    rec("a", True, 10.0, 5.0, "success"),                # 5/10
    rec("b", True, 4.0, 4.0, "success", target="bed"),   # 1
    rec("c", False, 7.0, 3.0, "timeout", target="bed"),  # 0
    rec("d", False, 2.0, 1.0, "missing_target"),         # 0
    rec("x", None, 0.0, None, None, error={"message": "boom"}),
]


def test_episode_spl_is_eq_exp_metrics():
    assert episode_spl(True, 10.0, 5.0) == 0.5
    assert episode_spl(True, 3.0, 5.0) == 1.0        # max(l, l*) guards a shorter path
    assert episode_spl(False, 5.0, 5.0) == 0.0
    assert episode_spl(True, 0.0, 0.0) == 1.0        # started on a view point


def test_sr_and_spl_leave_errors_out():
    assert success_rate(RECORDS) == pytest.approx(2 / 4)
    assert spl(RECORDS) == pytest.approx((0.5 + 1.0) / 4)


def test_summary_shape_and_fractions_sum_to_one():
    s = summarize(RECORDS, "consistnav", "val")
    assert list(s) == ["tree", "suite", "episodes", "errors", "sr", "spl", "failure_causes"]
    assert s["episodes"] == 5 and s["errors"] == 1
    assert list(s["failure_causes"]) == ["success", "infeasible", "unstable_commitment",
                                         "frontier_exhaustion", "timeout", "missing_target"]
    assert sum(s["failure_causes"].values()) == pytest.approx(1.0)
    assert s["failure_causes"]["success"] == pytest.approx(s["sr"])


def test_no_valid_episode_gives_nulls():
    s = summarize([RECORDS[-1]], "t", "s")
    assert s["sr"] is None and s["spl"] is None
    assert set(s["failure_causes"].values()) == {None}


def test_unknown_cause_is_refused():
    with pytest.raises(ValueError, match="unknown failure causes"):
        cause_fractions([rec("a", False, 1, 1, "bad_luck")])


def test_per_category():
    pc = per_category(RECORDS)
    assert pc["chair"] == {"episodes": 2, "sr": 0.5, "spl": 0.25}
    assert pc["bed"]["sr"] == 0.5
