"""The careful peer (trees/peers/careful.yaml), BehaviorTree.CPP style: one test per feature.

First the pure functions of consistnav_bt/algo/careful.py (decay, association, evidence,
in view, goal choice, the stop rule, re-detection on arrival), then the leaves of
behaviours/careful.py in small inline trees and the shipped tree on the scripted harness
(consistnav_bt/stack/harness.py), and last the tree through the command line: it validates
and runs the smoke trial.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from consistnav_bt.algo import careful
from consistnav_bt.algo.careful import (CONFLICT, TARGET, CarefulConfig, TrackStore, View,
                                        arrival_step, choose_goal, stop_rule)
from consistnav_bt.cli import main
from consistnav_bt.engine import blackboard
from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.stack.harness import Harness, Script, ScriptedObject
from consistnav_bt.tree import compile_file, compile_text

TREE = "trees/peers/careful.yaml"


def one(xy, kind=TARGET, score=0.8, itm=0.3):
    """One frame's arrays with a single detection."""
    return np.array([xy], float), np.array([kind]), np.array([score]), np.array([itm])


def none():
    return np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0)


def view(pose=(0.0, 0.0, 0.0), depth=None, camera=CameraSpec()):
    return View.of(camera, pose, depth)


# -- the algorithms ---------------------------------------------------------------------------

def test_only_lookalike_labels_are_conflicting_evidence():
    assert careful.evidence_kind("sofa", "sofa") == TARGET
    assert [careful.evidence_kind(c, "sofa") for c in ("bed", "armchair", "bench")] == [CONFLICT] * 3
    assert careful.evidence_kind("table", "sofa") == careful.IGNORE
    assert careful.evidence_kind("picture", "tv_monitor") == CONFLICT
    assert careful.evidence_kind("sofa", "chair") == careful.IGNORE      # chair has no look-alikes


def test_confidence_decays_every_frame_and_faster_when_in_view_and_not_detected():
    cfg = CarefulConfig(decay=0.9, miss_decay=0.5, itm_threshold=0.2)
    store = TrackStore(cfg)
    store.update(*one((1.5, 0.0)), t=0, view=view())
    assert store.conf[0] == pytest.approx(0.8)
    store.update(*none(), t=1, view=view(pose=(0.0, 0.0, math.pi)))      # looking away
    assert store.conf[0] == pytest.approx(0.8 * 0.9)
    store.update(*none(), t=2, view=view())                                # looking at it: a miss
    assert store.conf[0] == pytest.approx(0.8 * 0.9 * 0.9 * 0.5)
    store.update(*none(), t=3, view=None)                                  # no camera: no miss
    assert store.conf[0] == pytest.approx(0.8 * 0.9 ** 3 * 0.5)


def test_a_track_out_of_range_or_at_the_edge_of_the_view_is_not_looked_at():
    cfg = CarefulConfig()
    v = view()
    inside = careful.in_view([[2.0, 0.0], [4.0, 0.0], [2.0, 2.0], [0.3, 0.0], [-2.0, 0.0]], v,
                             cfg.view_range, cfg.view_margin_deg, cfg.occlusion_margin)
    # ahead at 2 m; beyond view_range; 45 deg off (outside 39.5 - 8); nearer than depth_min; behind
    assert inside.tolist() == [True, False, False, False, False]


def test_a_track_behind_a_nearer_surface_is_occluded_but_not_behind_nothing():
    cam = CameraSpec()
    cfg = CarefulConfig()
    wall = np.full((cam.height, cam.width), 1.0, np.float32)             # a wall 1 m ahead
    far = np.full((cam.height, cam.width), 4.0, np.float32)              # the room behind it
    blind = np.full((cam.height, cam.width), np.nan, np.float32)         # no valid depth
    args = (cfg.view_range, cfg.view_margin_deg, cfg.occlusion_margin)
    assert careful.in_view([[2.2, 0.0]], view(depth=wall), *args).tolist() == [False]
    assert careful.in_view([[2.2, 0.0]], view(depth=far), *args).tolist() == [True]
    assert careful.in_view([[2.2, 0.0]], view(depth=blind), *args).tolist() == [True]
    assert careful.in_view([[1.3, 0.0]], view(depth=wall), *args).tolist() == [True]   # its own face


def test_an_unprojected_detection_whose_box_spans_the_goal_counts_for_the_goal():
    cam = CameraSpec()
    store = arrived_store()                                               # goal 0 at (1, 0)
    v = view(camera=cam)
    u = careful.image_column(store.xy[0], v)
    assert u == pytest.approx(cam.cx)                                     # dead ahead: the centre
    assert careful.place_on_goal((int(u) - 20, 0, int(u) + 20, 50), store, v) == pytest.approx([1.0, 0.0])
    assert careful.place_on_goal((0, 0, 40, 50), store, v) is None        # a box off to the left
    assert careful.place_on_goal((0, 0, cam.width, 50), store, view(pose=(0.0, 0.0, math.pi))) is None
    store.commit(-1)
    assert careful.place_on_goal((0, 0, cam.width, 50), store, v) is None  # no goal


def test_detections_within_the_radius_fuse_and_farther_ones_found_new_tracks():
    store = TrackStore(CarefulConfig(radius=0.5))
    store.update(np.array([[1.0, 0.0], [1.3, 0.0], [3.0, 0.0]]), np.array([TARGET] * 3),
                 np.array([0.6, 0.3, 0.5]), np.array([0.3, 0.3, 0.3]), t=0)
    assert len(store) == 2
    assert store.xy[0] == pytest.approx([(1.0 * 0.6 + 1.3 * 0.3) / 0.9, 0.0])   # score-weighted
    assert store.hits.tolist() == [1, 1]                                      # once per frame
    store.update(*one((1.2, 0.1), kind=CONFLICT), t=1)
    store.update(*one((5.0, 0.0), kind=CONFLICT), t=1)                       # nothing there
    assert len(store) == 2 and store.conflicts.tolist() == [1, 0]            # never founds a track


def test_a_target_detection_boosts_by_score_times_its_itm_weight():
    lo, hi = TrackStore(CarefulConfig(itm_threshold=0.2)), TrackStore(CarefulConfig(itm_threshold=0.2))
    lo.update(*one((1.0, 0.0), score=0.8, itm=0.05), t=0)
    hi.update(*one((1.0, 0.0), score=0.8, itm=0.35), t=0)
    assert lo.conf[0] == pytest.approx(0.8 * 0.25) and hi.conf[0] == pytest.approx(0.8)
    hi.update(*one((1.0, 0.0), score=0.5, itm=0.2), t=1)
    assert hi.conf[0] == pytest.approx(0.8 * 0.99 + (1 - 0.8 * 0.99) * 0.5)
    assert hi.itm_mean[0] == pytest.approx((0.35 + 0.2) / 2)


def test_a_lookalike_label_cuts_the_confidence_by_its_score():
    store = TrackStore(CarefulConfig(decay=1.0, conflict_weight=0.5))
    store.update(*one((1.0, 0.0), score=0.8), t=0)
    store.update(*one((1.1, 0.0), kind=CONFLICT, score=0.6), t=1)
    assert store.conf[0] == pytest.approx(0.8 * (1 - 0.5 * 0.6))
    assert store.xy[0] == pytest.approx([1.0, 0.0])                          # never moves it


def test_the_goal_is_the_most_confident_eligible_track_and_a_committed_goal_is_kept():
    conf, hits, rej = np.array([0.9, 0.7, 0.6]), np.array([3, 1, 3]), np.array([0, 0, 0])
    assert choose_goal(conf, hits, rej, -1, 0.5, 2, 0.25, 0.2) == 0
    assert choose_goal(conf, hits, np.array([1, 0, 0]), -1, 0.5, 2, 0.25, 0.2) == 2   # rejected
    assert choose_goal(conf, hits, rej, 2, 0.5, 2, 0.25, 0.2) == 0       # beaten by more than 0.2
    assert choose_goal(np.array([0.9, 0.7, 0.75]), hits, rej, 2, 0.5, 2, 0.25, 0.2) == 2   # not
    assert choose_goal(np.array([0.9, 0.7, 0.3]), hits, rej, 2, 0.5, 2, 0.25, 0.2) == 0
    assert choose_goal(np.array([0.4, 0.7, 0.3]), hits, rej, 2, 0.5, 2, 0.25, 0.2) == 2   # kept at 0.3
    assert choose_goal(np.array([0.4, 0.7, 0.2]), hits, rej, 2, 0.5, 2, 0.25, 0.2) == -1  # below keep
    assert choose_goal(np.zeros(0), np.zeros(0), np.zeros(0), -1, 0.5, 2, 0.25, 0.2) == -1


def test_the_stop_rule_needs_every_condition():
    ok = dict(hits=4, conflicts=1, itm_mean=0.25, within=True, redetected=True, n_frames=4,
              itm_threshold=0.2)
    assert stop_rule(**ok)
    for change in ({"hits": 3}, {"conflicts": 4}, {"itm_mean": 0.19}, {"within": False},
                   {"redetected": False}):
        assert not stop_rule(**{**ok, **change}), change


def arrived_store(hits=4, itm=0.3):
    store = TrackStore(CarefulConfig(decay=1.0))
    for t in range(hits):
        store.update(*one((1.0, 0.0), itm=itm), t=t)
    store.commit(0)
    return store


def test_arrival_stops_only_on_a_redetection_after_arriving():
    store = arrived_store()
    assert arrival_step(store, 10, 2.0, 0.28, 1.0, 8, 4, 0.2) == careful.GO  # not there yet
    assert arrival_step(store, 11, 0.1, 0.28, 1.0, 8, 4, 0.2) == careful.LOOK       # hits are all from before
    assert arrival_step(store, 11, 0.1, 0.28, 1.0, 8, 4, 0.2) == careful.LOOK       # same step: one frame
    assert store.look_frames == 1 and store.look_start == 11
    store.update(*one((1.0, 0.0)), t=12)                                  # seen again, here
    assert arrival_step(store, 12, 0.1, 0.28, 1.0, 8, 4, 0.2) == careful.STOP_HERE


def test_a_redetection_on_the_final_approach_counts_one_farther_away_does_not():
    store = arrived_store()
    store.update(*one((1.0, 0.0)), t=9)                                   # seen 1.5 m away
    assert arrival_step(store, 9, 1.5, 0.28, 1.0, 8, 4, 0.2) == careful.GO
    assert store.look_start == -1                                         # not arrived yet
    assert arrival_step(store, 10, 0.8, 0.28, 1.0, 8, 4, 0.2) == careful.GO
    assert store.look_start == 10 and store.look_frames == 0              # arriving, no look yet
    assert arrival_step(store, 11, 0.1, 0.28, 1.0, 8, 4, 0.2) == careful.LOOK
    store = arrived_store()
    assert arrival_step(store, 10, 0.8, 0.28, 1.0, 8, 4, 0.2) == careful.GO
    store.update(*one((1.0, 0.0)), t=10)                                  # seen on the final approach
    assert arrival_step(store, 11, 0.1, 0.28, 1.0, 8, 4, 0.2) == careful.STOP_HERE


def test_arrival_rejects_the_goal_after_look_steps_without_a_redetection():
    store = arrived_store(itm=0.1)                                        # ITM too low to stop
    decisions = []
    for t in range(10, 20):
        store.update(*one((1.0, 0.0), itm=0.1), t=t)
        decisions.append(arrival_step(store, t, 0.1, 0.28, 1.0, 3, 4, 0.2))
        if decisions[-1] == careful.REJECT:
            break
    assert decisions == [careful.LOOK, careful.LOOK, careful.REJECT]
    assert store.rejected[0] == 1 and store.committed == -1
    assert choose_goal(store.conf, store.hits, store.rejected, -1, 0.5, 2, 0.25, 0.2) == -1


def test_a_goal_given_up_while_looking_at_it_is_rejected_and_one_given_up_on_the_way_is_not():
    store = arrived_store()
    store.update(*one((3.0, 0.0)), t=4)
    store.update(*one((3.0, 0.0)), t=5)                                   # a second track, 1
    assert careful.settle_goal(store, 0.5, 2, 0.25, 0.2) == 0            # the committed goal
    store.conf[0] = 0.2                                                   # lost on the way
    assert careful.settle_goal(store, 0.5, 2, 0.25, 0.2) == 1 and store.rejected[0] == 0
    store.conf[0] = 0.99
    assert careful.settle_goal(store, 0.5, 2, 0.25, 0.2) == 1            # kept: 0.99 - 0.96 < 0.2
    arrival_step(store, 6, 0.6, 0.28, 1.0, 8, 4, 0.2)                     # arriving at 1 ...
    store.conf[1] = 0.2                                                   # ... lost on the final approach
    assert careful.settle_goal(store, 0.5, 2, 0.25, 0.2) == 0 and store.rejected.tolist() == [0, 0]
    store.conf[1], store.conf[0] = 0.99, 0.7                              # 1 beats 0 by > 0.2
    careful.settle_goal(store, 0.5, 2, 0.25, 0.2)
    assert store.committed == 1
    arrival_step(store, 7, 0.1, 0.28, 1.0, 8, 4, 0.2)                     # at 1, looking
    assert store.look_frames == 1
    store.conf[1] = 0.2                                                   # lost while looking
    assert careful.settle_goal(store, 0.5, 2, 0.25, 0.2) == 0 and store.rejected.tolist() == [0, 1]


def test_the_approach_point_is_kept_while_looking_and_renewed_when_the_goal_moves():
    store = arrived_store()
    assert careful.needs_new_dock(store, math.inf, 0.3)                    # none yet
    store.set_dock((0.3, 0.0))
    assert not careful.needs_new_dock(store, 0.5, 0.3)
    store.xy[0] = (1.5, 0.0)
    assert careful.needs_new_dock(store, 0.5, 0.3)                        # moved 0.5 m
    arrival_step(store, 9, 0.1, 0.28, 1.0, 8, 4, 0.2)
    assert not careful.needs_new_dock(store, math.inf, 0.3)               # looking: keep it


# -- the leaves on the harness ----------------------------------------------------------------

def test_update_careful_tracks_decays_a_track_the_turning_camera_misses():
    # a chair seen once, 1.5 m ahead; the agent then turns in place (30 deg a step)
    text = """
version: 1
name: t
root:
  sequence:
    - Perceive
    - UpdateCarefulTracks: {decay: 0.9, miss_decay: 0.5, itm_threshold: 0.2}
    - EmitAction
"""
    confs = []
    h = Harness(Script(target="chair", max_steps=14, objects=[
        ScriptedObject((1.5, 0.0), "chair", score=0.8, itm=0.3, steps=(0, 1))]))
    h.run(compile_text(text), on_tick=lambda step, store: confs.append(float(store["/memory/careful"].conf[0])))
    looked = [abs(((30 * t + 180) % 360) - 180) <= 39.5 - 8 for t in range(14)]   # 0, 30, ..., 330, 0, 30
    want, c = [], 0.8
    for t in range(1, 14):
        c *= 0.9 * (0.5 if looked[t] else 1.0)
        want.append(c)
    assert confs[0] == pytest.approx(0.8) and confs[1:] == pytest.approx(want)


@pytest.fixture(scope="module")
def tree():
    return compile_file(TREE)


def test_the_careful_tree_stops_at_a_plain_target(tree):
    h = Harness(Script(target="chair", seed=1, frontiers=[(8.0, 0.0)], objects=[
        ScriptedObject((3.0, 2.0), "chair", p_detect=0.6, score=0.7, itm=0.3)]))
    r = h.run(tree)
    assert r.stopped and r.actions[-1] == "STOP"
    store = blackboard.storage()["/memory/careful"]
    assert store.hits[store.committed] >= 4 and store.last_hit[store.committed] >= store.look_start
    assert 0.2 <= math.hypot(h.poses[-1][0] - 3.0, h.poses[-1][1] - 2.0) <= 1.15


def lookalike_script(near_range=1.4):
    # a bed labelled "sofa" from afar (recognised as a bed only on arrival: within 1.4 m, the
    # approach point 0.5-0.85 m from it plus arrive_radius), and a true sofa farther away;
    # both seen only in the field of view
    return Script(target="sofa", seed=2, frontiers=[(8.0, 0.0)], objects=[
        ScriptedObject((2.5, 0.5), "sofa", score=0.8, itm=0.3, near_category="bed",
                       near_range=near_range, fov_only=True),
        ScriptedObject((-3.0, 2.0), "sofa", score=0.6, itm=0.3, p_detect=0.7, fov_only=True)])


def test_a_lookalike_recognised_on_arrival_is_given_up_and_the_true_target_found(tree):
    goals = []
    h = Harness(lookalike_script())
    r = h.run(tree, on_tick=lambda step, store: goals.append(store.get("/plan/goal_object")))
    store = blackboard.storage()["/memory/careful"]
    bed = careful.associate(store.xy, (2.5, 0.5), 0.75)
    assert bed in goals and goals[-1] != bed                              # pursued, then given up
    assert store.conflicts[bed] >= 2                                      # ... once seen as a bed
    assert r.stopped and math.hypot(h.poses[-1][0] + 3.0, h.poses[-1][1] - 2.0) <= 1.15
    h = Harness(lookalike_script())                                       # the baseline: fooled
    assert h.run(compile_file("trees/ablation/non_executive.yaml")).stopped
    assert math.hypot(h.poses[-1][0] - 2.5, h.poses[-1][1] - 0.5) <= 1.15


def test_a_target_label_with_a_low_itm_never_gets_a_stop(tree):
    script = Script(target="sofa", seed=0, frontiers=[(8.0, 0.0)], max_steps=150, objects=[
        ScriptedObject((2.5, 0.5), "sofa", score=0.8, itm=0.05)])
    r = Harness(script).run(tree)
    assert not r.stopped and "STOP" not in r.actions
    store = blackboard.storage()["/memory/careful"]
    assert store.rejected.tolist() == [1]                                 # rejected on arrival


def test_a_single_frame_false_positive_is_never_a_goal(tree):
    script = Script(target="chair", seed=3, max_steps=120, frontiers=[(8.0, 0.0), (0.0, 8.0)],
                    detections={14: [("chair", (2.5, 1.0), 0.95, 0.6)]})
    goals = []
    r = Harness(script).run(tree, on_tick=lambda step, store: goals.append(store.get("/plan/goal_object", -1)))
    assert not r.stopped and set(goals) == {-1}


def vanishing_script():
    # a chair seen during the scan only (in the field of view), then never again
    return Script(target="chair", seed=0, frontiers=[(-8.0, 0.0)], max_steps=60, objects=[
        ScriptedObject((4.0, 0.0), "chair", score=0.8, itm=0.3, steps=(0, 13), fov_only=True)])


def test_a_goal_that_vanishes_in_view_is_dropped_before_arrival_and_rejected_on_arrival():
    goals, looks = [], []

    def on_tick(step, store):
        goals.append(store.get("/plan/goal_object", -1))
        looks.append(store["/memory/careful"].look_frames)

    r = Harness(vanishing_script()).run(compile_file(TREE, overrides={"miss_decay": 0.7}), on_tick=on_tick)
    assert 0 in goals and goals[-1] == -1 and max(looks) == 0             # dropped on the way
    assert blackboard.storage()["/memory/careful"].rejected[0] == 0
    goals.clear(), looks.clear()
    r = Harness(vanishing_script()).run(compile_file(TREE, overrides={"miss_decay": 1.0}), on_tick=on_tick)
    assert max(looks) == 7 and not r.stopped                  # arrived, looked 7 frames, the 8th ...
    assert blackboard.storage()["/memory/careful"].rejected[0] == 1       # ... and rejected it
    assert goals[-1] == -1


# -- the shipped tree through the command line ------------------------------------------------

def test_the_careful_tree_validates(capsys):
    assert main(["validate", TREE]) == 0
    assert capsys.readouterr().out.strip() == f"{TREE}: ok"


@pytest.mark.slow
def test_the_careful_tree_runs_the_smoke_trial(tmp_path):
    out = tmp_path / "careful-smoke"
    assert main(["trial", "--suite", "smoke", "--tree", TREE, "--out", str(out), "--workers", "1",
                 "--no-progress"]) == 0
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 2 and all(r["error"] is None for r in records)
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["tree"], summary["suite"], summary["episodes"], summary["errors"]) == ("careful", "smoke", 2, 0)
