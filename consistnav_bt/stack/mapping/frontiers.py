"""Frontiers: where explored free space meets unknown space, each with a waypoint to drive to.

A *frontier cell* is an explored, unoccupied cell with at least one 4-neighbour that is
unexplored (Yamauchi's definition, as VLFM and ApexNav use it). Frontier cells are grouped
into frontiers by their OpenCV contours (``cv2.findContours`` on the frontier-cell mask,
external contours, every point kept): each contour is one frontier, its ``size`` the number
of distinct cells on it, and frontiers smaller than ``min_size`` cells are dropped (the
slivers that appear behind furniture legs and at the edge of the depth range).

Each frontier's *waypoint* is the navigable cell of the frontier (not inside the planner's
inflated obstacles, ``navigable``) nearest to the frontier's mean; a frontier with no
navigable cell (a gap narrower than the agent) is dropped, since nothing can reach it.
"""

from __future__ import annotations

import cv2
import numpy as np

from consistnav_bt.stack.mapping.occupancy import GridFrame, Window

_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=np.uint8)


def frontier_mask(explored: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """``bool[H, W]``: explored free cells with an unexplored 4-neighbour.

    Cells on the array's border count the outside as unexplored.
    """
    free = explored & ~occupied
    unknown = np.pad(~explored, 1, constant_values=True).astype(np.uint8)
    near_unknown = cv2.dilate(unknown, _CROSS)[1:-1, 1:-1].astype(bool)
    return free & near_unknown


def find_frontiers(explored: np.ndarray, occupied: np.ndarray, navigable: np.ndarray,
                   min_size: int = 8) -> list[tuple[np.ndarray, np.ndarray]]:
    """Frontiers of a grid (or a window of one) as ``(cells (K, 2) row/col, waypoint (2,) row/col)``.

    Sorted by size, largest first. ``navigable`` is the planner's free space (True where
    the agent's centre may be); waypoints are chosen among navigable frontier cells.
    """
    mask = frontier_mask(explored, occupied)
    if not mask.any():
        return []
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = []
    for contour in contours:
        if len(contour) < min_size:  # fewer points than min_size: fewer distinct cells too
            continue
        xy = contour.reshape(-1, 2)
        flat = np.unique(xy[:, 1].astype(np.int64) * mask.shape[1] + xy[:, 0])  # sorted (row, col)
        cells = np.stack([flat // mask.shape[1], flat % mask.shape[1]], axis=1)
        if len(cells) < min_size:
            continue
        ok = navigable[cells[:, 0], cells[:, 1]]
        if not ok.any():
            continue
        mean = cells.mean(axis=0)
        candidates = cells[ok]
        waypoint = candidates[np.argmin(((candidates - mean) ** 2).sum(axis=1))]
        out.append((cells, waypoint))
    out.sort(key=lambda f: -len(f[0]))
    return out


def frontiers_in_window(explored: np.ndarray, occupied: np.ndarray, navigable: np.ndarray,
                        window: Window, frame: GridFrame, min_size: int = 8):
    """:func:`find_frontiers` on ``window`` of full-size grids, in world coordinates.

    Returns ``[(cells_xy (K, 2), waypoint_xy (2,))]``. The window must contain every
    explored cell plus a one-cell margin, so that no frontier is cut. Each of the three grids
    is either full-size or already cut to ``window`` (what the stack passes: no full-map
    array is made per step).
    """
    sl = window.slices
    shape = (window.r1 - window.r0, window.c1 - window.c0)

    def cut(grid: np.ndarray) -> np.ndarray:
        return grid if grid.shape == shape else grid[sl]

    found = find_frontiers(cut(explored), cut(occupied), cut(navigable), min_size)
    off = np.array([window.r0, window.c0])
    return [(frame.to_world(cells + off), frame.to_world(wp + off)) for cells, wp in found]
