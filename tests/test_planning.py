"""Planning: geodesic distances, a maze the planner must solve, path -> action, collision memory."""

from __future__ import annotations

import math

import numpy as np

from consistnav_bt.stack.mapping.occupancy import OccupancyMap, Window
from consistnav_bt.stack.planning.actions import (action_towards, blocked_cells_ahead, follow_path,
                                                  heading_error)
from consistnav_bt.stack.planning.geodesic import GeodesicNav, GeodesicPlanner
from consistnav_bt.task import FORWARD, FORWARD_STEP_M, LEFT, RIGHT, TURN_ANGLE_RAD


def _map(size_m=12.0):
    occ = OccupancyMap(size_m=size_m)
    occ.ensure_frame(np.zeros(3))        # origin at (-size/2, -size/2)
    occ.explored[:] = True
    occ.explored_window = Window(0, occ.shape[0], 0, occ.shape[1])
    return occ


def _wall(occ, x0, y0, x1, y1):
    """Occupy the axis-aligned rectangle [x0, x1] x [y0, y1] (metres)."""
    a = occ.frame.to_cell(np.array([x0, y0]))
    b = occ.frame.to_cell(np.array([x1, y1]))
    occ.evidence[a[0]:b[0] + 1, a[1]:b[1] + 1] = 5


def _planner(occ):
    pl = GeodesicPlanner(occ)
    pl.mark_dirty(Window(0, occ.shape[0], 0, occ.shape[1]))
    return pl


def _maze(occ):
    # A box 8 x 8 m with three staggered inner walls: the way from left to right snakes.
    _wall(occ, -4.0, -4.0, 4.0, -3.9)
    _wall(occ, -4.0, 3.9, 4.0, 4.0)
    _wall(occ, -4.0, -4.0, -3.9, 4.0)
    _wall(occ, 3.9, -4.0, 4.0, 4.0)
    _wall(occ, -2.0, -4.0, -1.9, 2.8)      # gap at the top
    _wall(occ, 0.0, -2.8, 0.1, 4.0)        # gap at the bottom
    _wall(occ, 2.0, -4.0, 2.1, 2.8)        # gap at the top


def _drive(occ, pl, pose, goal, max_steps=400):
    """Follow plan -> action with Habitat's discrete motion; FORWARD blocked by the true map."""
    nav_free = lambda xy: not occ.state_at(np.atleast_2d(xy))[0] == 1
    radius = 0.18
    for step in range(max_steps):
        if np.linalg.norm(pose[:2] - goal) < 0.2:
            return step, pose
        path = pl.plan(pose[:2], goal)
        assert path is not None
        a = follow_path(pose, path)
        if a == FORWARD:
            nxt = pose[:2] + FORWARD_STEP_M * np.array([math.cos(pose[2]), math.sin(pose[2])])
            ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
            ring = nxt + radius * np.stack([np.cos(ang), np.sin(ang)], 1)
            assert all(nav_free(p) for p in ring), f"collision at step {step}, {nxt}"
            pose = np.array([nxt[0], nxt[1], pose[2]])
        else:
            pose = pose + [0, 0, TURN_ANGLE_RAD if a == LEFT else -TURN_ANGLE_RAD]
    raise AssertionError(f"did not reach {goal} in {max_steps} steps; at {pose}")


def test_planner_reaches_the_goal_in_a_maze():
    occ = _map()
    _maze(occ)
    pl = _planner(occ)
    start, goal = np.array([-3.0, -3.0, 0.0]), np.array([3.0, -3.0])
    steps, _ = _drive(occ, pl, start, goal)
    nav = GeodesicNav(pl, start[:2])
    d = nav.distance(goal)
    assert d > 3 * np.linalg.norm(goal - start[:2])        # the snake is long
    assert steps < 250
    assert pl.replans <= 3                                  # the map did not change: one field


def test_geodesic_is_at_least_euclidean_and_equal_in_open_space():
    occ = _map()
    pl = _planner(occ)
    nav = GeodesicNav(pl, np.array([0.0, 0.0]))
    rng = np.random.default_rng(0)
    goals = rng.uniform(-4.5, 4.5, size=(40, 2))
    d = nav.distances(goals)
    eu = np.linalg.norm(goals, axis=1)
    assert np.all(d >= eu - 1e-9)
    assert np.allclose(d[eu < 3.0], eu[eu < 3.0])
    assert np.all(d[eu >= 3.0] <= eu[eu >= 3.0] + 0.1 + 0.03 * eu[eu >= 3.0])
    _maze(occ)
    pl2 = _planner(occ)
    nav2 = GeodesicNav(pl2, np.array([-3.0, -3.0]))
    goals = rng.uniform(-3.7, 3.7, size=(40, 2))
    goals = goals[pl2.is_free_xy(goals)]
    d2 = nav2.distances(goals)
    assert np.all(d2 >= np.linalg.norm(goals - [-3.0, -3.0], axis=1) - 1e-9)


def test_unreachable_goal_gives_no_path_and_inf_distance():
    occ = _map()
    _wall(occ, -1.0, -1.0, 1.0, -0.9)
    _wall(occ, -1.0, 0.9, 1.0, 1.0)
    _wall(occ, -1.0, -1.0, -0.9, 1.0)
    _wall(occ, 0.9, -1.0, 1.0, 1.0)          # a closed box around the origin
    pl = _planner(occ)
    assert pl.plan(np.array([3.0, 3.0]), np.array([0.0, 0.0])) is None
    assert GeodesicNav(pl, np.array([3.0, 3.0])).distance(np.array([0.0, 0.0])) == math.inf


def test_replanning_only_when_the_map_around_the_path_changes():
    occ = _map()
    _maze(occ)
    pl = _planner(occ)
    start, goal = np.array([-3.0, -3.0]), np.array([3.0, -3.0])
    path = pl.plan(start, goal)
    assert pl.replans == 1
    pl.plan(path[3], goal)                      # moved along the path, nothing changed
    assert pl.replans == 1
    a = occ.frame.to_cell(np.array([-3.8, 3.5]))
    occ.evidence[a[0], a[1]] = 5                # far from the path
    pl.mark_dirty(Window(a[0], a[0] + 1, a[1], a[1] + 1))
    pl.plan(path[3], goal)
    assert pl.replans == 1
    mid = path[len(path) // 2]                  # block the path itself
    b = occ.frame.to_cell(mid)
    occ.evidence[b[0] - 1:b[0] + 2, b[1] - 1:b[1] + 2] = 5
    pl.mark_dirty(Window(b[0] - 1, b[0] + 2, b[1] - 1, b[1] + 2))
    new = pl.plan(path[3], goal)
    assert pl.replans == 2 and new is not None
    assert np.min(np.linalg.norm(new - mid, axis=1)) > 0.18


def test_heading_rule_turns_above_15_degrees():
    pose = np.array([0.0, 0.0, 0.0])
    assert action_towards(pose, np.array([1.0, math.tan(math.radians(14))])) == FORWARD
    assert action_towards(pose, np.array([1.0, math.tan(math.radians(16))])) == LEFT
    assert action_towards(pose, np.array([1.0, -math.tan(math.radians(16))])) == RIGHT
    assert action_towards(pose, np.array([-1.0, 0.01])) == LEFT
    assert abs(heading_error(np.array([0, 0, math.pi - 0.1]), np.array([-1.0, -0.2])) - (0.1 + math.atan(0.2))) < 1e-9
    path = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.2], [0.3, 1.0]])
    assert follow_path(pose, path, lookahead_m=0.1) == FORWARD
    assert follow_path(pose, path, lookahead_m=0.5) == LEFT


def test_collision_memory_blocks_the_cell_ahead_and_the_planner_goes_around():
    occ = _map()
    pl = _planner(occ)
    pose = np.array([0.0, 0.0, 0.0])
    goal = np.array([2.5, 0.0])
    assert pl.plan(pose[:2], goal).shape[0] == 2            # straight line
    pts = blocked_cells_ahead(pose, 0.18, occ.resolution)
    assert abs(np.linalg.norm(pts - pose[:2], axis=1).min() - (0.18 + FORWARD_STEP_M / 2)) < 0.01
    pl.mark_dirty(occ.mark_blocked(pts))
    assert occ.state_at(np.array([[0.18 + FORWARD_STEP_M / 2, 0.0]]))[0] == 1
    path = pl.plan(pose[:2], goal)
    assert path is not None and len(path) > 2
    assert follow_path(pose, path) in (LEFT, RIGHT)          # no longer straight ahead


def test_docking_points_are_free_reachable_and_sorted():
    occ = _map()
    _wall(occ, 1.7, -0.3, 2.3, 0.3)                           # a 0.6 m object centred at (2, 0)
    pl = _planner(occ)
    nav = GeodesicNav(pl, np.array([0.0, 0.0]))
    pts = nav.docking_points(np.array([2.0, 0.0]), 0.5, 0.85)
    assert len(pts) > 10
    r = np.linalg.norm(pts - [2.0, 0.0], axis=1)
    assert np.all((r >= 0.5 - 1e-9) & (r <= 0.85 + 1e-9))
    d = nav.distances(pts)
    assert np.all(np.diff(d) >= -1e-9) and np.all(np.isfinite(d))
    assert all(nav.is_free(p) for p in pts)
    assert not nav.is_free(np.array([2.0, 0.0]))
    assert pts[0][0] < 2.0                                    # the nearest is on the agent's side


def test_distances_outside_the_explored_window_extend_the_field():
    occ = OccupancyMap(size_m=12.0)
    occ.ensure_frame(np.zeros(3))
    a = occ.frame.to_cell(np.array([-0.5, -0.5]))
    occ.explored[a[0]:a[0] + 20, a[1]:a[1] + 20] = True      # only 1 m around the origin is known
    occ.explored_window = Window(a[0], a[0] + 20, a[1], a[1] + 20)
    pl = _planner(occ)
    nav = GeodesicNav(pl, np.array([0.0, 0.0]))
    far = np.array([[4.5, 4.5], [-4.0, 3.0]])
    d = nav.distances(far)
    assert np.all(np.isfinite(d)) and np.allclose(d, np.linalg.norm(far, axis=1), rtol=0.05)


def test_unreachable_frontier_waypoint_moves_to_the_reachable_cell_nearest_the_mean():
    """A frontier whose middle runs through a closed pocket: the waypoint leaves the pocket."""
    from consistnav_bt.stack.navigation import reachable_waypoints

    occ = _map()
    _wall(occ, -0.5, -0.5, 0.5, -0.4)
    _wall(occ, -0.5, 0.4, 0.5, 0.5)
    _wall(occ, -0.5, -0.5, -0.4, 0.5)
    _wall(occ, 0.4, -0.5, 0.5, 0.5)          # a closed pocket round the origin
    pl = _planner(occ)
    nav = GeodesicNav(pl, np.array([3.0, 0.0]))
    cells = np.array([[x, 0.0] for x in np.arange(-2.0, 2.01, 0.05)])   # a frontier across it
    inside = np.array([0.0, 0.0])
    assert not nav.reachable(inside[None])[0]
    (kept, wp), = reachable_waypoints([(cells, inside)], nav)
    assert kept is cells
    assert nav.reachable(wp[None])[0] and math.isfinite(nav.distance(wp))
    assert 0.5 < np.linalg.norm(wp) < 1.0      # the reachable cell nearest the middle, just outside
    assert reachable_waypoints([(cells, wp)], nav)[0][1] is wp   # a reachable waypoint is kept
    boxed = cells[np.abs(cells[:, 0]) < 0.3]
    assert reachable_waypoints([(boxed, inside)], nav)[0][1] is inside   # none reachable: kept
