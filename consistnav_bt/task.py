"""The task's vocabulary: Habitat ObjectNav's actions and protocol, and the object categories.

Everything in the project that speaks about *the task* - the executive choosing an action,
the stack planning one, the simulator applying it, the trial runner scoring an episode -
takes these names from here, so the simulator is one implementation of the task, not its
definition. This module imports nothing but the standard library.

Actions (Habitat's discrete action space): FORWARD moves :data:`FORWARD_STEP_M`, LEFT and
RIGHT turn :data:`TURN_ANGLE_RAD`, STOP ends the episode.

Protocol (DESIGN.md, "The simulated task"): :data:`MAX_STEPS` actions, an agent of radius
:data:`AGENT_RADIUS_M` with its camera :data:`CAMERA_HEIGHT_M` above the floor (HFOV
:data:`HFOV_DEG`, depth :data:`DEPTH_MIN_M`-:data:`DEPTH_MAX_M`), success a STOP within
:data:`SUCCESS_DISTANCE_M` of a view point of the target.

Categories: the six :data:`TARGET_CATEGORIES` and the :data:`DISTRACTORS` that are never a
target (several are built to look like one); :data:`LOOKALIKE_GROUPS` are the groups of
categories a detector confuses with each other (the simulated detector's confusions, and the
trial analysis's "stopped at a look-alike").
"""

from __future__ import annotations

import math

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

#: The six ObjectNav target categories (DESIGN.md).
TARGET_CATEGORIES: tuple[str, ...] = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")
#: Categories that are never a target; several look like one.
DISTRACTORS: tuple[str, ...] = ("armchair", "bench", "picture", "decor_plant", "cabinet", "table")
#: Every category an object of a scene may have.
CATEGORIES: tuple[str, ...] = TARGET_CATEGORIES + DISTRACTORS

#: Groups of categories a detector confuses with each other (targets and distractors).
LOOKALIKE_GROUPS: tuple[frozenset[str], ...] = (
    frozenset({"sofa", "bed", "armchair", "bench"}),
    frozenset({"tv_monitor", "picture"}),
    frozenset({"plant", "decor_plant"}),
)


def lookalike_group(category: str) -> frozenset[str]:
    """The look-alike group of ``category`` (a singleton if it has no look-alikes)."""
    for group in LOOKALIKE_GROUPS:
        if category in group:
            return group
    return frozenset({category})
