"""The perception-mapping-planning stack every tree shares: the :class:`NavStack` protocol.

The paper keeps "the detector, mapper, frontier planner and low-level planner fixed" and
varies only the executive. Here that fixed stack is one object, published at
``/episode/stack`` when an episode starts, and the stack's leaves (``Perceive``,
``UpdateMaps``, ``FrontierSubgoal``, ``PlanAction``) are thin over it:

- the pybullet stack, :class:`consistnav_bt.navstack.NavigationStack`, runs the simulated
  detector, depth projection, occupancy/explored/value maps, frontiers and the geodesic
  planner;
- the world-free harness, :mod:`consistnav_bt.harness`, implements the same protocol from
  a scripted stream, so the executive can be tested without a simulator;
- a real robot adapter would implement it around a real detector and mapper.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from consistnav_bt.perception.detection import Detection
from consistnav_bt.planning.nav import NavQuery
from consistnav_bt.sim.types import Observation


@dataclass
class Frontier:
    """A frontier: the boundary between explored free space and unknown space.

    Attributes:
        waypoint: navigable ``(x, y)`` the agent drives to when it explores this frontier.
        size: number of boundary cells.
        value: semantic value in [0, 1] from the value map (VLFM-style), higher is better.
        distance: planner distance from the agent to ``waypoint`` (``inf`` if unreachable).
    """

    waypoint: np.ndarray
    size: int
    value: float = 0.0
    distance: float = float("inf")


class NavStack(Protocol):
    """The fixed stack under every tree (see the module docstring)."""

    def perceive(self, obs: Observation, target: str) -> list[Detection]:
        """Detections in ``obs``, each with its world ``position`` when it could be projected."""
        ...

    def update_maps(self, obs: Observation, detections: list[Detection], target: str) -> None:
        """Fold this step's depth and detections into the maps."""
        ...

    def nav(self) -> NavQuery:
        """Planner distance queries from the agent's current position on the current map."""
        ...

    def frontiers(self) -> list[Frontier]:
        """The current frontiers, with waypoints, values and distances."""
        ...

    def plan_action(self, goal_xy: np.ndarray) -> tuple[str, np.ndarray | None]:
        """The next discrete action (FORWARD, LEFT or RIGHT) towards ``goal_xy``, and the path.

        Never STOP: stopping is the tree's decision. If the goal is unreachable, the action
        turns in place and the path is None.
        """
        ...
