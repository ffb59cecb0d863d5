"""The evidence tracker on hand-made blackboards, and the progress counters."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from consistnav_bt.interfaces import Detection
from consistnav_bt.trials.evidence import (EvidenceTracker, candidate_stats, footprint_distance,
                                           instance_under, nearest_object)
from consistnav_bt.trials.progress import TrialProgress, running_sr


def obj(iid, cat, center, size=(1.0, 0.5, 1.0), yaw=0.0):
    return SimpleNamespace(instance_id=iid, category=cat, center=center, size=size, yaw=yaw)


SOFA = obj(1, "sofa", (5.0, 2.0), size=(2.0, 1.0, 0.8))        # 1.0 along x, 2.0 along y
ARMCHAIR = obj(2, "armchair", (1.0, 1.0), size=(0.8, 0.8, 0.8))
OBJECTS = [SOFA, ARMCHAIR]


def test_footprint_distance_respects_yaw():
    assert footprint_distance(SOFA, (5.0, 2.0)) == 0.0
    assert footprint_distance(SOFA, (6.5, 2.0)) == pytest.approx(1.0)   # depth 1.0 along x
    assert footprint_distance(SOFA, (5.0, 4.0)) == pytest.approx(1.0)   # width 2.0 along y
    turned = obj(3, "sofa", (0.0, 0.0), size=(2.0, 1.0, 0.8), yaw=math.pi / 2)
    assert footprint_distance(turned, (2.0, 0.0)) == pytest.approx(1.0)
    assert footprint_distance(turned, (0.0, 1.5)) == pytest.approx(1.0)
    assert nearest_object(OBJECTS, np.array([9.0, 9.0]), 1.0) is None


def store(step, seg_ids=(), kind="frontier", subgoal=None, dets=(), state="SEARCH"):
    seg = np.full((24, 32), -1, dtype=np.int32)
    for iid, n in seg_ids:
        seg.ravel()[:n] = iid
    return {"/obs/seg": seg, "/perception/detections": list(dets), "/plan/subgoal_kind": kind,
            "/plan/subgoal": subgoal, "/exec/state": state, "/exec/active": -1}


def det(cat, iid):
    return Detection(category=cat, score=0.8, box=(0, 0, 1, 1), instance_id=iid)


def test_tracker_counts_visibility_detections_and_pursuit():
    t = EvidenceTracker(OBJECTS, "sofa", [1], visible_min_pixels=50)
    t.on_tick(0, store(0, seg_ids=[(1, 49)]))                                  # below threshold
    t.on_tick(1, store(1, seg_ids=[(1, 60)], dets=[det("sofa", 1)]))          # visible, true hit
    t.on_tick(2, store(2, dets=[det("sofa", 2), det("chair", 1)]))            # false hit only
    t.on_tick(3, store(3, kind="approach", subgoal=(5.0, 3.5), state="APPROACH"))  # true pursuit
    t.on_tick(4, store(4, kind="approach", subgoal=(1.0, 1.8), state="APPROACH"))  # look-alike
    t.on_tick(5, store(5))
    ev = t.finish(np.array([1.0, 1.9]), frontiers_remaining=0)
    assert ev["target_visible_frames"] == 1
    assert ev["target_detected_frames"] == 1 and ev["false_detection_frames"] == 1
    assert ev["committed_true"] and ev["committed_true_steps"] == 1
    assert ev["committed_false_steps"] == 1 and ev["abandoned_true"]
    assert ev["stop_nearest"] == {"instance_id": 2, "category": "armchair", "distance": 0.5,
                                  "is_target": False}
    assert ev["frontiers_remaining"] == 0
    assert dict(t.state_steps) == {"SEARCH": 4, "APPROACH": 2}


def test_pursuit_through_the_candidate_memory():
    class Memory:  # the CandidateMemory surface the tracker reads: len, mu, c_hat, f
        mu = np.array([[5.1, 2.1], [1.0, 1.0]])
        c_hat = np.array([0.9, 0.4])
        f = np.array([0, 1])

        def __len__(self):
            return 2

    memory = Memory()
    t = EvidenceTracker(OBJECTS, "sofa", [1])
    s = store(0, kind="none", state="VERIFY")
    s.update({"/exec/active": 0, "/memory/pcm": memory})
    t.on_tick(0, s)
    assert t.committed_true_steps == 1
    s["/exec/state"] = "SEARCH"   # not committed: the memory's active id does not count
    t.on_tick(1, s)
    assert t.committed_true_steps == 1
    stats = candidate_stats(memory, OBJECTS, [1], active=0)
    assert stats == {"count": 2, "true_target": 1, "false": 1, "failed": 1,
                     "max_confidence": 0.9, "active": 0}
    assert candidate_stats(None, OBJECTS, [1], -1)["count"] == 0


def test_a_detection_without_an_instance_is_judged_by_the_segmentation_under_its_mask():
    # the learned detector sets instance_id -1 on every detection: the tracker used to count
    # all of them as false detections (0 target frames under learned perception)
    seg = np.full((24, 32), -1, dtype=np.int32)
    seg[4:10, 4:12] = 1                                          # the sofa
    seg[12:20, 20:30] = 2                                        # the armchair
    on_sofa = Detection(category="sofa", score=0.8, box=(4, 4, 12, 10), instance_id=-1)
    masked = Detection(category="sofa", score=0.8, box=(2, 2, 12, 10), instance_id=-1,
                       mask=np.pad(np.ones((6, 8), bool), ((2, 0), (2, 0))))   # box-local
    half_off = Detection(category="sofa", score=0.8, box=(0, 0, 12, 10), instance_id=-1)
    on_wall = Detection(category="sofa", score=0.8, box=(0, 20, 4, 24), instance_id=-1)
    assert instance_under(on_sofa, seg) == 1 and instance_under(masked, seg) == 1
    assert instance_under(half_off, seg) == -1                   # 48 of 120 pixels: too few
    assert instance_under(on_wall, seg) == -1
    assert instance_under(det("sofa", 2), seg) == 2              # the detector's own id first
    t = EvidenceTracker(OBJECTS, "sofa", [1])
    t.on_tick(0, {**store(0), "/obs/seg": seg, "/perception/detections": [on_sofa]})
    t.on_tick(1, {**store(1), "/obs/seg": seg, "/perception/detections": [on_wall]})
    assert t.detected_frames == 1 and t.false_frames == 1


def test_a_true_target_given_up_is_kept_with_its_evidence():
    # VERIFY on the true sofa (candidate 0), then FAILOVER: one rejection with the memory's
    # counts; a look-alike given up (candidate 1) and a SEARCH -> FAILOVER are not recorded
    from consistnav_bt.algo.memory import CandidateMemory

    mem = CandidateMemory()
    for t in range(3):
        mem.update(np.array([[5.0, 2.0], [1.0, 1.0]]), np.array([True, False]),
                   np.array([0.8, 0.7]), np.array([0.3, 0.2]), t)
    tracker = EvidenceTracker(OBJECTS, "sofa", [1])

    def tick(step, state, active, reason=None):
        s = store(step, kind="none", state=state)
        s.update({"/exec/active": active, "/memory/pcm": mem,
                  "/exec/transitions": [{"reason": reason}] if reason else []})
        tracker.on_tick(step, s)

    tick(0, "VERIFY", 0)
    tick(1, "FAILOVER", 0, reason="verify_timeout")         # the true sofa given up
    tick(2, "APPROACH", 1)
    tick(3, "FAILOVER", 1, reason="refuted")                # a look-alike: not recorded
    tick(4, "SEARCH", -1)
    ev = tracker.finish(np.array([0.0, 0.0]), frontiers_remaining=1)
    row = mem.row(0)
    assert ev["true_rejections"] == [{
        "step": 1, "from": "VERIFY", "reason": "verify_timeout", "m_plus": row["m_plus"],
        "m_minus": row["m_minus"], "c_hat": round(row["c_hat"], 4),
        "iota_bar": round(row["iota_bar"], 4)}]
    assert row["m_plus"] == 3 and row["m_minus"] == 0


def test_progress_counts_resumed_and_new_episodes():
    done = [{"success": True, "error": None}, {"success": None, "error": {"message": "x"}}]
    bar = TrialProgress(5, done, enabled=False)
    with bar:
        bar.update({"success": False, "error": None})
        bar.update({"success": True, "error": None})
    assert (bar.done, bar.errors, bar.successes, bar.valid) == (4, 1, 2, 3)
    assert running_sr(bar.successes, bar.valid) == "0.67" and running_sr(0, 0) == "-"
