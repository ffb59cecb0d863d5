"""The interfaces between the layers: what a world, a detector and a navigation stack are.

A tree never talks to pybullet. It talks to these protocols, and anything that implements
them can drive it:

- :class:`World` (``camera``, ``reset()``, ``step(action)``) gives :class:`Observation` s:
  the pybullet apartments (:mod:`consistnav_bt.sim.world`), the world-free scripted harness
  (:mod:`consistnav_bt.stack.harness`), a robot adapter of yours;
- :class:`Detector` (``detect(obs, camera, target)``) gives :class:`Detection` s: the
  simulated detector over the segmentation (:mod:`consistnav_bt.stack.perception.simulated`)
  or a learned one;
- :class:`NavStack` is the perception-mapping-planning stack every tree shares (the paper
  keeps "the detector, mapper, frontier planner and low-level planner fixed"), published at
  ``/episode/stack``; its :meth:`NavStack.nav` answers :class:`NavQuery` (planner
  distances) and :meth:`NavStack.frontiers` lists :class:`Frontier` s.

The data types are plain dataclasses; the protocols are :class:`typing.Protocol`, so an
implementation needs no base class. This module imports only the standard library, numpy
and :mod:`consistnav_bt.task`. ``docs/architecture.md`` shows where each one plugs in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from consistnav_bt.task import CAMERA_HEIGHT_M, DEPTH_MAX_M, DEPTH_MIN_M, HFOV_DEG


# -- what the world gives ----------------------------------------------------------------------
@dataclass(frozen=True)
class CameraSpec:
    """A pinhole RGB-D camera mounted on the agent, looking along the agent's heading.

    ``fx = fy = (width / 2) / tan(hfov / 2)``; the principal point is the image centre.
    Depth is linear (metres along the optical axis), valid in ``[depth_min, depth_max]``.
    """

    width: int = 320
    height: int = 240
    hfov_deg: float = HFOV_DEG
    height_m: float = CAMERA_HEIGHT_M
    depth_min: float = DEPTH_MIN_M
    depth_max: float = DEPTH_MAX_M

    @property
    def fx(self) -> float:
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def fy(self) -> float:
        return self.fx

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    @property
    def vfov_rad(self) -> float:
        return 2.0 * math.atan((self.height / 2.0) / self.fy)


@dataclass
class Observation:
    """What the agent senses at one step.

    Attributes:
        rgb: ``uint8[H, W, 3]``.
        depth: ``float32[H, W]`` linear depth in metres, NaN where invalid/out of range.
        seg: ``int32[H, W]`` instance id per pixel, -1 for background and structure.
            Only the simulated detector may read it (it is ground truth).
        pose: ``float64[3]``, (x, y, theta): metres in the world frame, theta in radians
            counter-clockwise from +x.
        step: index of this step, from 0.
        collided: the previous FORWARD did not move the agent.
    """

    rgb: np.ndarray
    depth: np.ndarray
    seg: np.ndarray
    pose: np.ndarray
    step: int = 0
    collided: bool = False
    info: dict = field(default_factory=dict)


class World(Protocol):
    """What drives a tree: the pybullet world, the world-free harness, or a robot adapter."""

    camera: CameraSpec

    def reset(self) -> Observation:
        """Start the episode; the first observation."""
        ...

    def step(self, action: str) -> Observation:
        """Apply one action of :data:`consistnav_bt.task.ACTIONS`; the next observation."""
        ...


# -- what a detector gives ---------------------------------------------------------------------
@dataclass
class Detection:
    """One detected object in one frame.

    Attributes:
        category: the detector's label (may be wrong: the simulated detector confuses
            look-alikes and hallucinates false positives).
        score: detector confidence in [0, 1].
        box: ``(x0, y0, x1, y1)`` pixel box, inclusive-exclusive.
        mask: the object's pixels: ``bool[H, W]`` over the frame, or ``bool[y1 - y0, x1 - x0]``
            over the box (cheaper; what the shipped detectors give), or None (the whole box).
        itm: image-text-matching score in [0, 1] (a BLIP-2 ITM stand-in).
        position: world ``(x, y)`` of the object's estimated centre, filled by projection
            from depth, intrinsics and pose (None until projected or if projection failed).
        distance: camera-to-object range in metres, when projected.
        instance_id: the true instance behind the detection, for evaluation only; -1 for a
            false positive. The executive never reads it.
    """

    category: str
    score: float
    box: tuple[int, int, int, int]
    itm: float = 0.0
    mask: np.ndarray | None = None
    position: np.ndarray | None = None
    distance: float | None = None
    instance_id: int = -1


class Detector(Protocol):
    """Turns an observation into detections for a set of categories."""

    def detect(self, obs: Observation, camera: CameraSpec, target: str) -> list[Detection]:
        """Detections in ``obs``; ``target`` is the episode's target category (for ITM)."""
        ...


# -- what the navigation stack answers --------------------------------------------------------
class NavQuery(Protocol):
    """Geodesic queries from the agent's current position on the current map.

    The executive's distances are *planner* distances (paper eq. (approach_to_verify), eq.
    (subgoal), d_best in eq. (verified_gate)): geodesic distances on the planner's inflated
    occupancy grid, from the agent's current position. The stack publishes an object
    implementing this at ``/map/nav`` every step (the pybullet stack: the geodesic planner;
    the world-free harness: a Euclidean stand-in with optional walls), and the executive's
    leaves only ever use these methods. A candidate's position mu is the object's estimated
    centre, inside the furniture; the agent closes distance to the candidate's *docking
    point*, a navigable point beside it, chosen with :meth:`docking_points`.
    """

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
