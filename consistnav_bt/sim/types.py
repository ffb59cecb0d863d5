"""Deprecated: the task's vocabulary moved out of the simulator (one release of grace).

Actions and protocol constants are in :mod:`consistnav_bt.task`; ``CameraSpec``,
``Observation`` and ``World`` in :mod:`consistnav_bt.interfaces`. Importing this module
warns; its names are the same objects.
"""

from __future__ import annotations

import warnings

from consistnav_bt.interfaces import CameraSpec, Observation, World  # noqa: F401
from consistnav_bt.task import (ACTIONS, AGENT_RADIUS_M, CAMERA_HEIGHT_M, DEPTH_MAX_M,  # noqa: F401
                                DEPTH_MIN_M, FORWARD, FORWARD_STEP_M, HFOV_DEG, LEFT, MAX_STEPS,
                                RIGHT, STOP, SUCCESS_DISTANCE_M, TURN_ANGLE_RAD)

warnings.warn("consistnav_bt.sim.types is deprecated: import actions and protocol constants from "
              "consistnav_bt.task, and CameraSpec, Observation, World from consistnav_bt.interfaces",
              DeprecationWarning, stacklevel=2)
