"""The data that crosses the world boundary: actions, poses, the camera, an observation.

Everything that drives a tree (the pybullet world, the world-free harness, a real robot
adapter) implements :class:`World`, and everything a tree sees of it is an
:class:`Observation`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

FORWARD = "FORWARD"
LEFT = "LEFT"
RIGHT = "RIGHT"
STOP = "STOP"
#: Habitat ObjectNav's discrete action space.
ACTIONS: tuple[str, ...] = (FORWARD, LEFT, RIGHT, STOP)

#: Habitat ObjectNav conventions (DESIGN.md, "The simulated task").
FORWARD_STEP_M = 0.25
TURN_ANGLE_RAD = math.radians(30.0)
MAX_STEPS = 500
AGENT_RADIUS_M = 0.18
CAMERA_HEIGHT_M = 0.88
HFOV_DEG = 79.0
DEPTH_MIN_M = 0.5
DEPTH_MAX_M = 5.0
SUCCESS_DISTANCE_M = 0.2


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
        """Apply one action of :data:`ACTIONS`; the next observation."""
        ...
