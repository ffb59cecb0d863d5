"""The episode loop: observe, tick the tree once, act, until STOP or the step budget.

One tick of the tree is one step of the episode. The loop writes the observation to
``/obs/*``, ticks, reads ``/act/action`` and applies it to the world. It is shared by the
world-free harness, the trial runner and anything a user writes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import py_trees

from consistnav_bt.engine import blackboard
from consistnav_bt.errors import ConsistNavError
from consistnav_bt.interfaces import Observation
from consistnav_bt.task import ACTIONS, STOP


class EpisodeError(ConsistNavError):
    """The tree produced no valid action at a step."""


@dataclass
class LoopResult:
    """What the loop saw: the actions, the poses, the executive's trajectory of states."""

    steps: int
    stopped: bool
    actions: list[str] = field(default_factory=list)
    poses: list[np.ndarray] = field(default_factory=list)
    states: list[str] = field(default_factory=list)
    transitions: list[dict] = field(default_factory=list)
    final_state: str | None = None
    tick_seconds: float = 0.0
    world_seconds: float = 0.0


def write_observation(store: dict, obs: Observation, camera: Any) -> None:
    """Publish an observation on the blackboard (``/obs/*``)."""
    store["/obs/rgb"] = obs.rgb
    store["/obs/depth"] = obs.depth
    store["/obs/seg"] = obs.seg
    store["/obs/pose"] = obs.pose
    store["/obs/step"] = obs.step
    store["/obs/collided"] = obs.collided
    store["/obs/camera"] = camera


def run_episode(tree: py_trees.trees.BehaviourTree, world: Any, stack: Any, target: str,
                max_steps: int = 500, episode_id: str = "episode",
                initial: dict[str, Any] | None = None,
                on_tick: Callable[[int, dict], None] | None = None) -> LoopResult:
    """Run one episode of ``tree`` in ``world`` over ``stack``; the tree must be set up.

    ``on_tick(step, store)`` is called after every tick (the snapshot recorder uses it).
    An action outside FORWARD/LEFT/RIGHT/STOP raises :class:`EpisodeError`.
    """
    init = {
        "/episode/target": target,
        "/episode/max_steps": max_steps,
        "/episode/id": episode_id,
        "/episode/stack": stack,
    }
    init.update(initial or {})
    blackboard.reset(init)
    store = blackboard.storage()
    result = LoopResult(steps=0, stopped=False)
    t0 = time.perf_counter()
    obs = world.reset()
    result.world_seconds += time.perf_counter() - t0
    for step in range(max_steps):
        obs.step = step
        write_observation(store, obs, world.camera)
        store["/act/action"] = None
        t0 = time.perf_counter()
        tree.tick()
        result.tick_seconds += time.perf_counter() - t0
        action = store.get("/act/action")
        result.poses.append(np.asarray(obs.pose, dtype=float).copy())
        result.states.append(store.get("/exec/state"))
        if on_tick is not None:
            on_tick(step, store)
        if action not in ACTIONS:
            raise EpisodeError(f"episode {episode_id}, step {step}: the tree emitted no valid action "
                               f"(/act/action = {action!r}); a tree must end in EmitAction")
        result.actions.append(action)
        result.steps = step + 1
        if action == STOP:
            result.stopped = True
            break
        t0 = time.perf_counter()
        obs = world.step(action)
        result.world_seconds += time.perf_counter() - t0
    result.final_state = store.get("/exec/state")
    result.transitions = list(store.get("/exec/transitions", []))
    return result
