"""Where failures stopped, and paired comparisons, on hand-made records."""

from __future__ import annotations

import math

import numpy as np
import pytest

from consistnav_bt.trials import analysis


def rec(eid, success, stopped=True, nearest=None, frontiers=3, target="sofa", steps=50,
        path=5.0, spl=0.5, error=None):
    return {"episode_id": eid, "target": target, "success": success, "stopped": stopped,
            "steps": steps, "path_length": path, "spl": spl if success else 0.0, "error": error,
            "evidence": {"stop_nearest": nearest, "frontiers_remaining": frontiers}}


def obj(category, is_target=False):
    return {"instance_id": 3, "category": category, "distance": 0.4, "is_target": is_target}


@pytest.mark.parametrize("record, kind", [
    (rec("a", False, stopped=False), "no_stop"),
    (rec("a", False, nearest=None, frontiers=0), "give_up"),
    (rec("a", False, nearest=None, frontiers=2), "stop_empty"),
    (rec("a", False, nearest=obj("sofa", True)), "stop_short_of_target"),
    (rec("a", False, nearest=obj("armchair")), "stop_lookalike"),
    (rec("a", False, nearest=obj("toilet")), "stop_other_object"),
])
def test_each_way_a_failure_ends(record, kind):
    assert analysis.stop_kind(record) == kind


def test_stop_mix_counts_wrong_stops_among_failures_and_skips_errors():
    records = [rec("s1", True), rec("s2", True),
               rec("f1", False, nearest=obj("bench")), rec("f2", False, nearest=obj("table")),
               rec("f3", False, stopped=False), rec("f4", False, nearest=obj("sofa", True)),
               rec("e1", False, error={"message": "boom"})]
    mix = analysis.stop_mix(records)
    assert mix["episodes"] == 6 and mix["failures"] == 4
    assert mix["kinds"]["stop_lookalike"] == 1 and mix["kinds"]["stop_other_object"] == 1
    assert mix["wrong_stops"] == 2 and mix["wrong_stop_share"] == pytest.approx(0.5)
    assert analysis.stop_mix([rec("s", True)])["wrong_stop_share"] is None


def test_exact_mcnemar_matches_the_binomial_tail():
    assert analysis.mcnemar_exact(0, 0) == 1.0
    assert analysis.mcnemar_exact(5, 5) == 1.0
    # 1 vs 9 discordant: 2 * P(X <= 1), X ~ Bin(10, 1/2) = 2 * 11 / 1024
    assert analysis.mcnemar_exact(1, 9) == pytest.approx(22 / 1024)
    assert analysis.mcnemar_exact(9, 1) == analysis.mcnemar_exact(1, 9)
    assert analysis.mcnemar_exact(0, 20) == pytest.approx(2 / 2 ** 20)


def test_paired_compares_the_shared_episodes_only():
    a = [rec("e1", True, steps=40, spl=0.8), rec("e2", True), rec("e3", False, nearest=obj("bench")),
         rec("e4", False, stopped=False), rec("only-in-a", True)]
    b = [rec("e1", True, steps=60, spl=0.6), rec("e2", False, stopped=False), rec("e3", True),
         rec("e4", True), rec("only-in-b", False)]
    p = analysis.paired(a, b)
    assert p["episodes"] == 4 and p["both"] == 1 and p["only_a"] == 1 and p["only_b"] == 2
    assert p["neither"] == 0 and p["p"] == pytest.approx(analysis.mcnemar_exact(1, 2))
    assert p["median_steps"] == (40, 60) and p["mean_spl"] == (0.8, 0.6)
    assert p["wrong_stops"] == (1, 0) and p["no_stop"] == (1, 1)
    none_shared = analysis.paired([rec("x", False)], [rec("x", True)])
    assert none_shared["median_steps"] == (None, None) and not math.isnan(none_shared["p"])


# -- paired bootstrap intervals ----------------------------------------------------------------

def test_bootstrap_of_two_episodes_is_the_exact_percentiles_of_its_three_means():
    # differences (1, 0): a resample's mean is 0, 0.5 or 1 with chance 1/4, 1/2, 1/4, so the
    # 2.5th percentile is 0 and the 97.5th is 1
    assert analysis.bootstrap_intervals([1.0, 0.0]) == [(0.0, 1.0)]


def test_bootstrap_is_deterministic_and_contains_the_observed_difference():
    rng = np.random.default_rng(7)
    d = rng.choice([-1.0, 0.0, 0.0, 1.0, 1.0], size=60)
    first = analysis.bootstrap_intervals(d)
    assert first == analysis.bootstrap_intervals(d.copy())          # same data, same interval
    (lo, hi), = first
    assert lo < d.mean() < hi
    # another seed draws other resamples: the ends move by a grid step at most
    (lo2, hi2), = analysis.bootstrap_intervals(d, seed=1)
    assert abs(lo2 - lo) <= 1 / 60 + 1e-9 and abs(hi2 - hi) <= 1 / 60 + 1e-9


def test_bootstrap_width_matches_the_standard_error_of_a_mean():
    # 100 episodes, half won: the mean's standard error is sqrt(0.25 / 100) = 0.05, so a 95%
    # interval is about 0.5 +- 1.96 * 0.05 = [0.402, 0.598]
    (lo, hi), = analysis.bootstrap_intervals([1.0] * 50 + [0.0] * 50)
    assert lo == pytest.approx(0.402, abs=0.015) and hi == pytest.approx(0.598, abs=0.015)


def test_bootstrap_degenerate_cases():
    assert analysis.bootstrap_intervals([0.0] * 12) == [(0.0, 0.0)]
    assert analysis.bootstrap_intervals([0.25] * 5) == [(0.25, 0.25)]
    assert analysis.bootstrap_intervals([]) is None
    # columns are resampled together: a column that is twice another has twice its interval
    two = analysis.bootstrap_intervals(np.c_[[1.0, 0.0, 0.0, 1.0, -1.0], [2.0, 0.0, 0.0, 2.0, -2.0]])
    assert two[1] == pytest.approx((2 * two[0][0], 2 * two[0][1]))


def test_paired_reports_sr_and_spl_differences_with_intervals():
    a = [rec(f"e{i}", i < 4, spl=0.5) for i in range(10)]       # 4 of 10, SPL 0.5 each
    b = [rec(f"e{i}", i < 7, spl=0.6) for i in range(10)]       # 7 of 10, SPL 0.6 each
    p = analysis.paired(a, b)
    assert p["sr"] == (0.4, 0.7) and p["sr_diff"] == pytest.approx(0.3)
    assert p["spl"] == (0.2, pytest.approx(0.42)) and p["spl_diff"] == pytest.approx(0.22)
    assert p["sr_ci"][0] <= p["sr_diff"] <= p["sr_ci"][1]
    assert p["spl_ci"][0] <= p["spl_diff"] <= p["spl_ci"][1]
    # B never does worse on an episode here, so neither interval reaches below 0
    assert p["sr_ci"][0] >= 0 and p["spl_ci"][0] >= 0 and p["sr_ci"][1] <= 0.7
    assert analysis.paired(a, b) == p
    same = analysis.paired(a, a)
    assert same["sr_ci"] == (0.0, 0.0) and same["spl_ci"] == (0.0, 0.0) and same["sr_diff"] == 0.0
    apart = analysis.paired([rec("x", True)], [rec("y", True)])
    assert apart["episodes"] == 0 and apart["sr_ci"] is None and apart["sr_diff"] is None
