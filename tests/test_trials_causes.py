"""The failure-cause rules on hand-made records: one test per cause, one per precedence case."""

import pytest

from consistnav_bt.trials.causes import CAUSES, RULES, CauseParams, assign_cause


def record(**kw):
    """A minimal non-error record: feasible, not stopped, nothing seen, frontiers left."""
    evidence = {"target_visible_frames": 0, "committed_true": False, "stop_nearest": None,
                "frontiers_remaining": 3}
    evidence.update(kw.pop("evidence", {}))
    base = {"episode_id": "e", "success": False, "feasible": True, "stopped": False,
            "steps": 500, "max_steps": 500, "error": None, "evidence": evidence}
    base.update(kw)
    return base


LOOKALIKE = {"instance_id": 7, "category": "armchair", "distance": 0.4, "is_target": False}
TRUE_NEAR = {"instance_id": 3, "category": "sofa", "distance": 0.6, "is_target": True}


def test_rules_are_the_six_causes_in_a_stated_order():
    assert sorted(c for c, _ in RULES) == sorted(CAUSES)
    assert [c for c, _ in RULES] == ["success", "infeasible", "unstable_commitment",
                                     "missing_target", "frontier_exhaustion", "timeout"]


# -- one per cause -----------------------------------------------------------------------
def test_success():
    assert assign_cause(record(success=True, stopped=True, steps=80)) == "success"


def test_infeasible():
    assert assign_cause(record(feasible=False)) == "infeasible"


def test_unstable_commitment_stop_on_lookalike():
    r = record(stopped=True, steps=90, evidence={"stop_nearest": LOOKALIKE})
    assert assign_cause(r) == "unstable_commitment"


def test_unstable_commitment_stop_on_false_positive_in_empty_space_with_frontiers_left():
    r = record(stopped=True, steps=90, evidence={"stop_nearest": None, "frontiers_remaining": 2})
    assert assign_cause(r) == "unstable_commitment"


def test_unstable_commitment_stop_short_of_the_true_target():
    r = record(stopped=True, steps=90, evidence={"stop_nearest": TRUE_NEAR})
    assert assign_cause(r) == "unstable_commitment"


def test_unstable_commitment_true_target_pursued_then_abandoned():
    r = record(evidence={"committed_true": True, "target_visible_frames": 12})
    assert assign_cause(r) == "unstable_commitment"


def test_missing_target():
    r = record(evidence={"target_visible_frames": 5})
    assert assign_cause(r) == "missing_target"


def test_frontier_exhaustion():
    assert assign_cause(record(evidence={"frontiers_remaining": 0})) == "frontier_exhaustion"


def test_timeout():
    assert assign_cause(record()) == "timeout"


# -- precedence --------------------------------------------------------------------------
def test_success_beats_everything():
    r = record(success=True, stopped=True, feasible=False,
               evidence={"committed_true": True, "frontiers_remaining": 0})
    assert assign_cause(r) == "success"


def test_infeasible_beats_unstable_commitment():
    r = record(feasible=False, stopped=True, evidence={"stop_nearest": LOOKALIKE,
                                                        "committed_true": True})
    assert assign_cause(r) == "infeasible"


def test_unstable_commitment_beats_missing_target():
    r = record(stopped=True, evidence={"stop_nearest": LOOKALIKE, "target_visible_frames": 30})
    assert assign_cause(r) == "unstable_commitment"


def test_unstable_commitment_beats_timeout_and_exhaustion():
    r = record(evidence={"committed_true": True, "frontiers_remaining": 0})
    assert assign_cause(r) == "unstable_commitment"


def test_missing_target_beats_frontier_exhaustion_and_timeout():
    r = record(evidence={"target_visible_frames": 9, "frontiers_remaining": 0})
    assert assign_cause(r) == "missing_target"


def test_frontier_exhaustion_beats_timeout():
    r = record(stopped=False, evidence={"frontiers_remaining": 0})
    assert assign_cause(r) == "frontier_exhaustion"


def test_give_up_stop_with_no_frontier_left_is_exhaustion_not_unstable():
    r = record(stopped=True, steps=300, evidence={"stop_nearest": None, "frontiers_remaining": 0})
    assert assign_cause(r) == "frontier_exhaustion"


def test_give_up_stop_after_seeing_the_target_is_missing_target():
    r = record(stopped=True, evidence={"stop_nearest": None, "frontiers_remaining": 0,
                                       "target_visible_frames": 6})
    assert assign_cause(r) == "missing_target"


def test_visible_below_k_is_not_missing():
    assert assign_cause(record(evidence={"target_visible_frames": 4})) == "timeout"
    assert assign_cause(record(evidence={"target_visible_frames": 4}),
                        CauseParams(k_visible=3)) == "missing_target"


def test_error_record_has_no_cause():
    assert assign_cause(record(error={"message": "boom", "traceback": "..."})) is None


def test_a_partial_rule_list_is_caught(monkeypatch):
    from consistnav_bt.trials import causes

    monkeypatch.setattr(causes, "RULES", causes.RULES[:2])
    with pytest.raises(ValueError, match="no failure-cause rule"):
        assign_cause(record())
