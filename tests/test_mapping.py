"""Mapping: occupancy and explored grids from depth, frontiers on synthetic grids, the value map."""

from __future__ import annotations

import math

import numpy as np
from stack_synthetic import render, room

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.stack.mapping.frontiers import find_frontiers, frontier_mask
from consistnav_bt.stack.mapping.occupancy import OccupancyMap
from consistnav_bt.stack.mapping.value_map import ValueMap

CAM = CameraSpec()


def _scan(boxes, pose=(0.0, 0.0), turns=12, occ=None):
    occ = occ or OccupancyMap(size_m=16.0)
    for k in range(turns):
        p = np.array([pose[0], pose[1], k * math.radians(30)])
        depth, _ = render(boxes, p, CAM)
        occ.update(depth, p, CAM)
    return occ


def test_walls_are_occupied_and_the_floor_free():
    occ = _scan(room(6.0, 4.0))
    # Points on each wall's inner face are occupied; the room's interior is explored and free.
    for xy in [(2.9, 0.0), (-2.9, 0.5), (0.5, 1.98), (-1.0, -1.98)]:
        assert occ.state_at(np.array([[xy[0] + 0.06 * np.sign(xy[0]) * (abs(xy[0]) > 2), xy[1] + 0.04 * np.sign(xy[1]) * (abs(xy[1]) > 1.5)]]))[0] == 1, xy
    for xy in [(1.0, 0.5), (-2.0, -1.0), (2.3, 1.3)]:
        assert occ.state_at(np.array([xy]))[0] == 0, xy
    assert occ.state_at(np.array([[5.0, 5.0]]))[0] == -1  # beyond the walls: never seen


def test_obstacle_band_ignores_low_things():
    boxes = room(6.0, 4.0) + [(1, (2.0, 0.0), (0.4, 0.4, 0.06), 0.0), (2, (0.0, 1.2), (0.4, 0.4, 0.6), 0.0)]
    occ = _scan(boxes)
    assert occ.state_at(np.array([[1.82, 0.0]]))[0] == 0      # 6 cm rug: below the band, free
    assert occ.state_at(np.array([[0.0, 1.01]]))[0] == 1      # 60 cm box: obstacle


def test_update_is_incremental_and_reports_its_window():
    occ = OccupancyMap(size_m=16.0)
    depth, _ = render(room(6.0, 4.0), (0, 0, 0), CAM)
    win = occ.update(depth, np.zeros(3), CAM)
    before = (occ.evidence.copy(), occ.explored.copy())
    depth2, _ = render(room(6.0, 4.0), (0, 0, math.pi), CAM)
    win2 = occ.update(depth2, np.array([0.0, 0.0, math.pi]), CAM)
    assert win2 is not None and occ.last_dirty == win2
    outside = np.ones(occ.shape, bool)
    outside[win2.slices] = False
    assert np.array_equal(occ.evidence[outside], before[0][outside])
    assert np.array_equal(occ.explored[outside], before[1][outside])
    # The window is bounded by the depth range, not by the map.
    assert (win2.r1 - win2.r0) * occ.resolution <= 2 * CAM.depth_max + 0.2


def test_frame_without_valid_depth_changes_nothing():
    occ = OccupancyMap(size_m=8.0)
    assert occ.update(np.full((CAM.height, CAM.width), np.nan, np.float32), np.zeros(3), CAM) is None
    assert not occ.explored.any() and not occ.occupied.any()


def test_false_obstacle_fades_after_repeated_free_views():
    occ = OccupancyMap(size_m=16.0)
    occ.evidence[occ.shape[0] // 2, occ.shape[1] // 2 + 30] = 4  # a stale obstacle 1.5 m ahead
    occ.ensure_frame(np.zeros(3))
    for _ in range(6):
        depth, _ = render(room(8.0, 6.0), (0, 0, 0), CAM)
        occ.update(depth, np.zeros(3), CAM)
    assert occ.evidence[occ.shape[0] // 2, occ.shape[1] // 2 + 30] <= 0


# -- frontiers on synthetic grids -------------------------------------------------------------

def test_frontier_of_an_explored_square_in_unknown_space():
    explored = np.zeros((60, 60), bool)
    explored[20:40, 20:40] = True
    occupied = np.zeros_like(explored)
    f = find_frontiers(explored, occupied, ~occupied, min_size=5)
    assert len(f) == 1
    cells, wp = f[0]
    assert len(cells) == 76                       # the square's boundary ring
    assert frontier_mask(explored, occupied)[tuple(wp)]


def test_walls_split_frontiers_and_a_door_gap_is_one_frontier():
    # A room fully explored, walled except a 1 m door (20 cells) in its right wall.
    explored = np.zeros((80, 80), bool)
    explored[10:50, 10:50] = True
    occupied = np.zeros_like(explored)
    occupied[10, 10:50] = occupied[49, 10:50] = occupied[10:50, 10] = True
    occupied[10:50, 49] = True
    occupied[20:40, 49] = False                   # the door
    f = find_frontiers(explored, occupied, ~occupied, min_size=5)
    assert len(f) == 1
    cells, wp = f[0]
    assert set(cells[:, 1]) == {49} and cells[:, 0].min() == 20 and cells[:, 0].max() == 39
    assert 27 <= wp[0] <= 32 and wp[1] == 49


def test_small_frontiers_are_dropped_and_waypoints_are_navigable():
    explored = np.zeros((60, 60), bool)
    explored[10:50, 10:50] = True
    occupied = np.zeros_like(explored)
    occupied[10, 10:50] = occupied[49, 10:50] = occupied[10:50, 10] = occupied[10:50, 49] = True
    occupied[30:33, 49] = False                   # a 3-cell gap: smaller than min_size
    assert find_frontiers(explored, occupied, ~occupied, min_size=8) == []
    occupied[20:40, 49] = False                   # a wide door, but only its upper end is navigable
    navigable = np.zeros_like(explored)
    navigable[20:24, 49] = True
    (cells, wp), = find_frontiers(explored, occupied, navigable, min_size=8)
    assert navigable[tuple(wp)]
    assert find_frontiers(explored, occupied, np.zeros_like(explored), min_size=8) == []


# -- the value map ----------------------------------------------------------------------------

def test_value_map_confidence_weighted_fusion():
    occ = OccupancyMap(size_m=16.0)
    depth, _ = render(room(8.0, 8.0), (0, 0, 0), CAM)
    occ.update(depth, np.zeros(3), CAM)
    vm = ValueMap(occ.shape, CAM.hfov_deg)
    vm.update(occ.frame, occ.last_seen, np.zeros(3), 1.0)       # head-on: value 1
    axis, edge = np.array([[2.0, 0.0]]), np.array([[2.0, 1.5]])
    assert vm.value_at(axis)[0] == 1.0
    r, c = occ.frame.to_cell(axis)[0]
    assert abs(vm.confidence[r, c] - 1.0) < 1e-3
    # A glancing view (the point at the edge of the new view) barely changes what the
    # head-on view said; a second head-on view with another score averages evenly.
    pose = np.array([0.0, 0.0, math.radians(35)])
    depth, _ = render(room(8.0, 8.0), pose, CAM)
    occ.update(depth, pose, CAM)
    c_old = float(vm.confidence[r, c])
    vm.update(occ.frame, occ.last_seen, pose, 0.0)
    centre = occ.frame.to_world(np.array([r, c]))
    bearing = math.atan2(centre[1], centre[0]) - pose[2]
    c_new = math.cos(abs(bearing) / math.radians(CAM.hfov_deg / 2) * math.pi / 2) ** 2
    assert abs(vm.value_at(axis)[0] - c_old / (c_old + c_new)) < 1e-4
    assert abs(vm.confidence[r, c] - (c_old ** 2 + c_new ** 2) / (c_old + c_new)) < 1e-4
    assert vm.value_at(axis)[0] > 0.6
    assert vm.value_at(np.array([[-3.0, 0.0]]))[0] == 0.0       # never seen


# -- the grid-resolution lattice (speed issue): same maps within a stated tolerance ------------
def _furnished():
    return room(7.0, 5.0) + [(1, (1.5, 1.0), (0.9, 0.5, 0.8), 0.3), (2, (-2.0, -1.2), (0.5, 0.5, 1.0), 0.0),
                             (3, (0.5, -1.6), (1.6, 0.8, 0.45), 0.0), (4, (-1.0, 1.5), (0.3, 0.3, 0.25), 0.7)]


def _walk(occ, camera):
    for pose in [(0.0, 0.0), (2.0, -0.5), (-2.2, 0.4)]:
        for k in range(12):
            p = np.array([pose[0], pose[1], k * math.radians(30)])
            depth, _ = render(_furnished(), p, camera)
            occ.update(depth, p, camera)
    return occ


def _agreement(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boolean grids."""
    return float((a & b).sum()) / max(1, int((a | b).sum()))


def test_grid_strides_follow_camera_and_cell_size():
    from consistnav_bt.stack.mapping.occupancy import grid_strides
    assert grid_strides(CameraSpec(width=320, height=240), 0.05) == (1, 3)
    assert grid_strides(CameraSpec(width=640, height=480), 0.05) == (3, 7)
    assert grid_strides(CameraSpec(width=320, height=240), 0.01) == (1, 1)  # finer grid: every pixel


def test_maps_at_grid_resolution_equal_full_resolution_maps_within_tolerance():
    # Tolerance (docs/stack.md): IoU >= 0.97 on explored cells and >= 0.90 on occupied cells
    # between the map read on the grid's lattice and the map read at every pixel.
    for cam in (CameraSpec(width=320, height=240), CameraSpec(width=640, height=480)):
        fast = _walk(OccupancyMap(size_m=16.0), cam)
        full = _walk(OccupancyMap(size_m=16.0, column_stride=1, row_stride=1), cam)
        assert fast.lattice(cam).cs * fast.lattice(cam).rs > 1   # really sparser
        assert _agreement(fast.explored, full.explored) >= 0.97, cam
        assert _agreement(fast.occupied, full.occupied) >= 0.90, cam
