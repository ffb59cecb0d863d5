"""The NavigationStack end to end: bad input is counted, the leaves run an episode in pybullet."""

from __future__ import annotations

import math

import numpy as np
from stack_synthetic import observation, room

from consistnav_bt.interfaces import CameraSpec, Observation
from consistnav_bt.stack.navigation import NavigationStack
from consistnav_bt.stack.perception.noise import NoiseModel
from consistnav_bt.stack.perception.simulated import SimulatedDetector
from consistnav_bt.task import LEFT

CAM = CameraSpec()
BOXES = room(6.0, 5.0) + [(1, (1.5, 1.0), (0.5, 0.5, 0.9), 0.3), (2, (-1.5, -1.0), (1.8, 0.9, 0.8), 0.0)]


def _stack(detector=None):
    return NavigationStack(detector or SimulatedDetector({1: "chair", 2: "sofa"}, seed=0), CAM)


def _step(stack, obs, target="chair"):
    dets = stack.perceive(obs, target)
    stack.update_maps(obs, dets, target)
    return dets


class Raising:
    def detect(self, obs, camera, target):
        raise RuntimeError("model crashed")


def test_bad_frames_and_a_raising_detector_are_counted_not_fatal():
    stack = _stack()
    good = observation(BOXES, (0, 0, 0), CAM)
    _step(stack, good)
    nan = Observation(rgb=good.rgb, depth=np.full_like(good.depth, np.nan), seg=good.seg, pose=good.pose)
    inf = Observation(rgb=good.rgb, depth=np.where(good.seg == 1, np.inf, good.depth).astype(np.float32),
                      seg=good.seg, pose=good.pose)
    empty = Observation(rgb=np.zeros((0, 0, 3), np.uint8), depth=np.zeros((0, 0), np.float32),
                        seg=np.zeros((0, 0), np.int32), pose=good.pose)
    bad_pose = Observation(rgb=good.rgb, depth=good.depth, seg=good.seg, pose=np.array([np.nan, 0, 0]))
    for obs in (nan, inf, empty, bad_pose):
        assert isinstance(_step(stack, obs), list)
    s = stack.stats
    assert s["frames"] == 5 and s["no_depth_frames"] == 1 and s["empty_frames"] == 1
    assert s["nonfinite_depth_frames"] == 1 and s["nonfinite_depth_pixels"] == int((good.seg == 1).sum())
    raising = _stack(Raising())
    assert _step(raising, good) == [] and raising.stats["detector_errors"] == 1
    assert "model crashed" in raising.last_error
    assert raising.occupancy.explored.any()          # the map still updates from depth
    # the frontiers of the one good frame (the others add nothing), asserted below
    assert len(stack.frontiers()) == 2
    action, path = stack.plan_action(np.array([np.nan, 0.0]))
    assert action == LEFT and path is None


def test_frontiers_of_one_frame_are_the_view_edge_and_the_chairs_shadow():
    # One frame from (0, 0) facing +x in a 6 x 5 m room: the explored wedge (HFOV 79 deg)
    # reaches the far wall (x = 3), which is occupied, so it is no frontier. What borders
    # unknown space is the wedge's right edge (at -39.5 deg, unobstructed) and the shadow
    # behind the chair at (1.5, 1.0) (bearing 33.7 deg, 1.8 m away), which also hides the
    # wedge's left edge beyond it.
    stack = _stack()
    _step(stack, observation(BOXES, (0, 0, 0), CAM))
    found = stack.frontiers()
    assert len(found) == 2
    edge, shadow = found                                  # largest first
    bearing = lambda f: np.degrees(np.arctan2(f.waypoint[1], f.waypoint[0]))  # noqa: E731
    half_fov = CAM.hfov_deg / 2
    assert abs(bearing(edge) + half_fov) < 3.0            # on the right edge of the view
    assert edge.size > 2 * shadow.size                    # a whole ray against a short shadow
    chair_bearing = np.degrees(np.arctan2(1.0, 1.5))
    assert abs(bearing(shadow) - chair_bearing) < 12.0    # behind the chair ...
    assert np.hypot(*shadow.waypoint) > np.hypot(1.5, 1.0)  # ... farther than it
    for f in found:                                       # waypoints inside the room, reachable
        assert -3 < f.waypoint[0] < 3 and -2.5 < f.waypoint[1] < 2.5
        assert np.isfinite(f.distance) and f.distance > 0


def test_detections_are_projected_and_maps_fill_during_a_scan():
    clean = NoiseModel(miss_rate=0.0, false_positive_rate=0.0, confusion_rate=0.0)
    stack = _stack(SimulatedDetector({1: "chair", 2: "sofa"}, clean, seed=1))
    seen = {}
    for k in range(12):
        dets = _step(stack, observation(BOXES, (0, 0, k * np.pi / 6), CAM, step=k))
        for d in dets:
            if d.position is not None and d.instance_id == 1:
                seen.setdefault(1, []).append(d.position)
    assert np.linalg.norm(np.mean(seen[1], axis=0) - [1.5, 1.0]) < 0.1
    fr = stack.frontiers()
    assert all(f.distance > 0 and 0.0 <= f.value <= 1.0 for f in fr)
    action, path = stack.plan_action(np.array([2.5, -2.0]))
    assert action in ("FORWARD", "LEFT", "RIGHT") and path is not None


def test_collision_marks_the_cell_ahead():
    stack = _stack()
    obs = observation(BOXES, (0, 0, 0), CAM)
    _step(stack, obs)
    obs2 = observation(BOXES, (0, 0, 0), CAM, step=1, collided=True)
    _step(stack, obs2)
    assert stack.stats["collisions_marked"] == 1
    assert stack.occupancy.state_at(np.array([[0.18 + 0.125, 0.0]]))[0] == 1


TREE = """
version: 1
name: explore
description: Frontier exploration with the initial scan (stack leaves only).
subtrees:
  initial_scan: {scan}
root:
  sequence:
    children:
      - Perceive
      - UpdateMaps
      - selector:
          children:
            - subtree: initial_scan
            - sequence: [FrontierSubgoal, PlanAction]
            - Success
      - EmitAction
"""


def test_leaves_run_a_frontier_episode_in_pybullet(tmp_path):
    from consistnav_bt.engine.loop import run_episode
    from consistnav_bt.paths import builtin
    from consistnav_bt.sim.generator import generate
    from consistnav_bt.sim.world import PyBulletWorld
    from consistnav_bt.tree import compile_text

    scan = (builtin("trees") / "subtrees" / "initial_scan.yaml").resolve()
    tree = compile_text(TREE.format(scan=scan), path=str(tmp_path / "explore.yaml")).tree
    tree.setup()
    with PyBulletWorld(generate(1)) as world:
        stack = NavigationStack.for_world(world, seed=0)
        res = run_episode(tree, world, stack, target="bed", max_steps=80)
        assert res.steps == 80 and not res.stopped
        assert res.actions[:12] == ["LEFT"] * 12
        assert "FORWARD" in res.actions[12:]
        travelled = np.linalg.norm(res.poses[-1][:2] - res.poses[0][:2])
        assert travelled > 1.0
        assert stack.occupancy.explored.sum() * stack.occupancy.resolution ** 2 > 20.0
        assert stack.stats["detector_errors"] == 0 and stack.stats["frames"] == 80


def _step_peak_bytes(camera) -> int:
    """tracemalloc peak of perceive + update_maps over 12 steps after 12 warm-up steps."""
    import tracemalloc

    boxes = room(7.0, 5.0) + [(1, (1.5, 1.0), (0.9, 0.5, 0.8), 0.3), (2, (-2.0, -1.2), (0.5, 0.5, 1.0), 0.0)]
    stack = NavigationStack(SimulatedDetector({1: "chair", 2: "plant"}), camera)
    frames = [observation(boxes, (0.0, 0.0, k * math.radians(30)), camera, step=k) for k in range(24)]
    for obs in frames[:12]:
        stack.update_maps(obs, stack.perceive(obs, "chair"), "chair")
    peak = 0
    tracemalloc.start()
    try:
        for obs in frames[12:]:
            tracemalloc.reset_peak()
            base = tracemalloc.get_traced_memory()[0]
            stack.update_maps(obs, stack.perceive(obs, "chair"), "chair")
            peak = max(peak, tracemalloc.get_traced_memory()[1] - base)
    finally:
        tracemalloc.stop()
    return peak


def test_a_step_allocates_no_array_of_the_frames_size():
    # Deterministic proxy for "no per-step allocation of full-frame arrays": a step's peak of
    # new memory does not grow with the camera (640x480 has 4x the pixels of 320x240) and stays
    # below two float32 frames at 640x480 (before the lattice: 6.3 MB and 19 MB).
    small = _step_peak_bytes(CameraSpec(width=320, height=240))
    large = _step_peak_bytes(CameraSpec(width=640, height=480))
    assert large <= 1.25 * small + 64 * 1024, (small, large)
    assert large < 2 * 640 * 480 * 4, large
