"""From a path to one discrete action, and the collision memory for FORWARD steps that failed.

**Path following.** The agent aims at the *lookahead point*: the first path point at least
``lookahead_m`` from the agent (the last point if none is that far). If the heading error
to it exceeds ``turn_threshold_deg`` (15 degrees; half a 30-degree turn, so a turn never
overshoots by more than it corrects) the action is LEFT (counter-clockwise, error > 0) or
RIGHT, otherwise FORWARD. Turning in place first and moving straight second is how
Habitat's discrete agents follow a path (VLFM's PointNav policy does the same).

**Collision memory.** When a FORWARD did not move the agent (``Observation.collided``),
something the depth camera did not show blocks the way (a low obstacle under the view,
or an obstacle nearer than the depth range). :func:`blocked_cells_ahead` gives the world
points of a short segment across the heading just beyond the agent's radius; the stack
marks them permanently occupied, so the inflated grid closes there and the planner goes
around instead of pushing into the same spot again.
"""

from __future__ import annotations

import math

import numpy as np

from consistnav_bt.task import FORWARD, FORWARD_STEP_M, LEFT, RIGHT


def wrap_angle(a: float) -> float:
    """``a`` wrapped to ``(-pi, pi]``."""
    return math.atan2(math.sin(a), math.cos(a))


def lookahead_point(path: np.ndarray, agent_xy: np.ndarray, lookahead_m: float) -> np.ndarray:
    """The first point of ``path`` at least ``lookahead_m`` from ``agent_xy`` (else the last)."""
    d = np.linalg.norm(path - np.asarray(agent_xy, float)[None, :2], axis=1)
    far = np.flatnonzero(d >= lookahead_m)
    return path[far[0]] if far.size else path[-1]


def heading_error(pose: np.ndarray, point: np.ndarray) -> float:
    """Signed angle (radians) from the agent's heading to ``point``; > 0 means to the left."""
    bearing = math.atan2(float(point[1]) - float(pose[1]), float(point[0]) - float(pose[0]))
    return wrap_angle(bearing - float(pose[2]))


def action_towards(pose: np.ndarray, point: np.ndarray, turn_threshold_deg: float = 15.0) -> str:
    """LEFT/RIGHT if the heading error to ``point`` exceeds the threshold, else FORWARD."""
    err = heading_error(pose, point)
    if abs(err) > math.radians(turn_threshold_deg):
        return LEFT if err > 0 else RIGHT
    return FORWARD


def follow_path(pose: np.ndarray, path: np.ndarray, lookahead_m: float = 0.35,
                turn_threshold_deg: float = 15.0) -> str:
    """The discrete action that follows ``path (N, 2)`` from ``pose``."""
    return action_towards(pose, lookahead_point(path, pose[:2], lookahead_m), turn_threshold_deg)


def blocked_cells_ahead(pose: np.ndarray, agent_radius: float, resolution: float,
                        half_width_m: float = 0.12) -> np.ndarray:
    """World points ``(N, 2)`` of the obstacle a failed FORWARD ran into (module docstring).

    The segment lies across the heading at ``agent_radius + FORWARD_STEP_M / 2`` ahead (the
    obstacle is somewhere within one step), ``2 * half_width_m`` wide, sampled at half the
    grid resolution so every cell it crosses is hit.
    """
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    ahead = agent_radius + FORWARD_STEP_M / 2.0
    fwd = np.array([math.cos(th), math.sin(th)])
    left = np.array([-math.sin(th), math.cos(th)])
    s = np.arange(-half_width_m, half_width_m + 1e-9, resolution / 2.0)
    return np.array([x, y]) + ahead * fwd + s[:, None] * left
