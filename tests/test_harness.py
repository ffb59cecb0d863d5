"""The world-free harness: motion, obstacles, planner distances, scripted detections."""

import math

import numpy as np
import pytest

from consistnav_bt.stack.harness import (EuclideanNav, Harness, Script, ScriptedObject,
                                         straight_line_action)
from consistnav_bt.tree import compile_text


def test_actions_move_the_point_agent_like_habitat():
    h = Harness(Script(start=(0.0, 0.0, 0.0)))
    h.reset()
    o = h.step("FORWARD")
    np.testing.assert_allclose(o.pose, [0.25, 0.0, 0.0])
    o = h.step("LEFT")
    assert o.pose[2] == pytest.approx(math.radians(30))
    o = h.step("RIGHT")
    o = h.step("RIGHT")
    assert o.pose[2] == pytest.approx(-math.radians(30)) and o.step == 4


def test_hidden_obstacles_block_motion_but_not_the_planner():
    h = Harness(Script(hidden=[(0.3, -1, 0.5, 1)]))
    h.reset()
    o = h.step("FORWARD")
    assert o.collided and o.pose[0] == 0.0 and h.collisions == [0]
    assert h.nav().is_free(np.array([0.4, 0.0]))


def test_walls_are_known_to_the_planner():
    nav = EuclideanNav(np.zeros(2), [(1.0, -1.0, 2.0, 1.0)], (-10, -10, 10, 10))
    assert not nav.is_free(np.array([1.5, 0.0])) and math.isinf(nav.distance(np.array([1.5, 0.0])))
    assert nav.distance(np.array([3.0, 4.0])) == pytest.approx(5.0)
    d = nav.distances(np.array([[3.0, 4.0], [1.5, 0.0]]))
    assert d[0] == pytest.approx(5.0) and math.isinf(d[1])
    pts = nav.docking_points(np.array([1.5, 0.0]), 0.5, 0.85)
    assert len(pts) == 6 and all(nav.is_free(p) for p in pts)  # only beyond the wall's short ends
    big = EuclideanNav(np.zeros(2), [(0.0, -2.0, 3.0, 2.0)], (-10, -10, 10, 10))
    assert len(big.docking_points(np.array([1.5, 0.0]), 0.5, 0.85)) == 0
    pts = EuclideanNav(np.zeros(2), [], (-10, -10, 10, 10)).docking_points(np.array([3.0, 0.0]), 0.5, 0.85)
    dist = np.hypot(pts[:, 0], pts[:, 1])
    assert np.all(np.diff(dist) >= -1e-12) and len(pts) == 48  # nearest first


def test_detection_flicker_is_seeded_and_near_label_differs():
    def stream(seed):
        h = Harness(Script(objects=[ScriptedObject((2.0, 0.0), "sofa", p_detect=0.5,
                                                   near_category="bed", near_range=1.0)], seed=seed))
        h.reset()
        for _ in range(20):
            h.step("LEFT")
        return [len(d) for d in h.emitted]
    a, b = stream(1), stream(1)
    assert a == b and 0 < sum(a) < 21
    h = Harness(Script(start=(1.5, 0.0, 0.0), objects=[ScriptedObject((2.0, 0.0), "sofa",
                                                                      near_category="bed", near_range=1.0)]))
    h.reset()
    assert h.perceive(None, "sofa")[0].category == "bed"


def test_scripted_single_frame_detection_and_window():
    h = Harness(Script(detections={2: [("chair", (1.0, 1.0), 0.9, 0.5)]},
                       objects=[ScriptedObject((3.0, 0.0), "chair", steps=(1, 2))]))
    h.reset()
    seen = [[d.category for d in h.perceive(None, "chair")]]
    for _ in range(3):
        h.step("LEFT")
        seen.append([(d.category, d.instance_id) for d in h.perceive(None, "chair")])
    assert seen[0] == [] and seen[1] == [("chair", 0)] and seen[2] == [("chair", -1)] and seen[3] == []


def test_frontiers_are_explored_by_visiting():
    h = Harness(Script(frontiers=[(0.5, 0.0), (5.0, 0.0)], explore_radius=0.3))
    h.reset()
    assert len(h.frontiers()) == 2
    h.step("FORWARD")
    h.update_maps(None, [], "chair")
    assert [tuple(f.waypoint) for f in h.frontiers()] == [(5.0, 0.0)]


def test_straight_line_planner_and_override():
    assert straight_line_action(np.zeros(3), np.array([1.0, 0.1])) == "FORWARD"
    assert straight_line_action(np.zeros(3), np.array([0.0, 1.0])) == "LEFT"
    assert straight_line_action(np.zeros(3), np.array([0.0, -1.0])) == "RIGHT"
    h = Harness(Script(planner=lambda step, pose, goal: "STOP" if step == 0 else None))
    h.reset()
    assert h.plan_action(np.array([1.0, 0.0]))[0] == "STOP"
    h.step("LEFT")
    assert h.plan_action(np.array([1.0, 0.0]))[0] == "RIGHT"
    assert h.plan_action(None) == ("LEFT", None)


def test_harness_drives_a_compiled_tree_through_the_episode_loop():
    text = """
version: 1
name: walk
root:
  sequence:
    - Perceive
    - UpdateMaps
    - FrontierSubgoal
    - PlanAction
    - EmitAction
"""
    ct = compile_text(text)
    h = Harness(Script(frontiers=[(5.0, 0.0)], max_steps=6))
    r = h.run(ct)
    assert r.steps == 6 and r.actions[:4] == ["FORWARD"] * 4 and not r.stopped
    assert h.poses[0][0] == 0.0 and h.poses[4][0] == pytest.approx(1.0)
