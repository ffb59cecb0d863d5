"""The episode loop: one tick per step, the action applied, STOP ends the episode."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest

from consistnav_bt.engine import blackboard
from consistnav_bt.engine.behaviour import Leaf, Param
from consistnav_bt.engine.loop import EpisodeError, run_episode
from consistnav_bt.interfaces import CameraSpec, Observation


class LineWorld:
    """A 1-D world: FORWARD moves +x by 0.25 m."""

    camera = CameraSpec(width=8, height=6)

    def __init__(self):
        self.x = 0.0
        self.steps = 0

    def _obs(self):
        z = np.zeros((6, 8), np.float32)
        return Observation(rgb=np.zeros((6, 8, 3), np.uint8), depth=z, seg=z.astype(np.int32),
                           pose=np.array([self.x, 0.0, 0.0]))

    def reset(self):
        return self._obs()

    def step(self, action):
        self.steps += 1
        if action == "FORWARD":
            self.x += 0.25
        return self._obs()


class DriveTo(Leaf):
    """FORWARD until x >= goal, then STOP."""

    PARAMS = {"goal": Param(float, 1.0, "where to stop"), "emit": Param(str, "ok", "test switch")}
    READS = ("/obs/pose",)
    WRITES = ("/act/action",)

    def update(self):
        x = self.read("/obs/pose")[0]
        if self.p.emit == "bad":
            self.write("/act/action", "JUMP")
        else:
            self.write("/act/action", "STOP" if x >= self.p.goal else "FORWARD")
        return py_trees.common.Status.SUCCESS


def _tree(**params):
    tree = py_trees.trees.BehaviourTree(DriveTo(**params))
    tree.setup()
    return tree


def test_the_loop_ticks_once_per_step_and_stops_on_stop():
    world = LineWorld()
    seen = []
    result = run_episode(_tree(goal=1.0), world, stack=None, target="chair", max_steps=50,
                         on_tick=lambda step, store: seen.append(store["/obs/step"]))
    assert result.stopped and result.actions == ["FORWARD"] * 4 + ["STOP"]
    assert result.steps == 5 and seen == [0, 1, 2, 3, 4] and world.steps == 4
    assert result.final_state == "SEARCH"
    assert blackboard.storage()["/episode/target"] == "chair"


def test_the_step_budget_ends_an_episode_that_never_stops():
    result = run_episode(_tree(goal=100.0), LineWorld(), stack=None, target="bed", max_steps=7)
    assert not result.stopped and result.steps == 7 and len(result.poses) == 7


def test_an_invalid_action_is_an_episode_error_naming_the_step():
    with pytest.raises(EpisodeError, match="step 0: the tree emitted no valid action"):
        run_episode(_tree(emit="bad"), LineWorld(), stack=None, target="bed", max_steps=3)
