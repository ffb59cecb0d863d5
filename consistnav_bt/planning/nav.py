"""The navigation query the executive asks the planner: the :class:`NavQuery` protocol.

The executive's distances are *planner* distances (paper eq. (approach_to_verify), eq.
(subgoal), d_best in eq. (verified_gate)): geodesic distances on the planner's inflated
occupancy grid, from the agent's current position. The mapping stack publishes an object
implementing :class:`NavQuery` at ``/map/nav`` every step (the pybullet stack: the geodesic
planner; the world-free harness: a Euclidean stand-in with optional walls), and the
executive's leaves only ever use these methods.

A candidate's position mu is the object's estimated centre, inside the furniture; the agent
closes distance to the candidate's *docking point*, a navigable point beside it, chosen with
:meth:`NavQuery.docking_points`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class NavQuery(Protocol):
    """Geodesic queries from the agent's current position on the current map."""

    def agent_xy(self) -> np.ndarray:
        """The agent's position ``(x, y)`` the distances are measured from."""
        ...

    def distance(self, goal_xy: np.ndarray) -> float:
        """Planner (geodesic) distance from the agent to ``goal_xy``; ``inf`` if unreachable."""
        ...

    def distances(self, goals_xy: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`distance` for ``goals_xy`` of shape ``(K, 2)``."""
        ...

    def is_free(self, xy: np.ndarray) -> bool:
        """True if ``xy`` is navigable for the agent (inflated free space, or unknown)."""
        ...

    def docking_points(self, center_xy: np.ndarray, r_min: float, r_max: float) -> np.ndarray:
        """Navigable points ``(K, 2)`` at distance ``r_min..r_max`` from ``center_xy``.

        Ordered by planner distance from the agent, nearest first; empty if none.
        """
        ...
