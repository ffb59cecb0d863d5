"""A synthetic, CPU-bound episode: for testing and benchmarking the runner, not navigation.

It exercises everything the runner does (seeding, parallelism, fault handling, resume,
records, causes, reports) without a simulator, so the runner's tests and benchmark do not
depend on the stack and run in seconds. Nothing here pretends to be a navigation result:
the records are drawn from the episode's seed, and every run of the same episode gives the
same record.

- :func:`synthetic_sampler` stands in for the scenes module's sampler: per scene, it draws
  ``episodes_per_scene`` :class:`SyntheticSpec` s (a target, a geodesic length, a
  feasibility flag) from ``derive_seed(seed, "sample/" + scene)``.
- :func:`synthetic_episode` "runs" a spec: a random walk of up to ``max_steps`` steps, each
  burning ``options["work"]`` rounds of a small numpy computation (CPU-bound, so worker
  scaling is measurable), or sleeping ``options["step_seconds"]``; then draws the outcome
  and the evidence the cause rules read.
- :func:`harness_episode` ticks the trial's real tree on the world-free harness
  (:mod:`consistnav_bt.stack.harness`: a scripted target ahead, no pybullet) with the
  episode's recorder, so snapshots and the tick feed (``--live``, ``--groot2``) are tested
  in a fraction of a second per episode; ``options["step_seconds"]`` slows each tick.
- Fault injection, from ``options["faults"]``: ``{"raise": [ids], "exit": [ids],
  "block": [ids]}`` makes the named episodes raise an exception, end their worker process
  with ``os._exit(3)``, or block for ever (a leaf stuck in a call that never returns: only
  ``--episode-timeout`` ends it); ``"edit_tree": [ids]`` makes them append a comment to the
  tree file first, as a user editing the tree during a run would. With
  ``options["check_tree"]`` every episode compiles the tree and checks it against the run's
  as the real episode does (:func:`~consistnav_bt.trials.worker.check_tree_unchanged`).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from consistnav_bt.task import TARGET_CATEGORIES
from consistnav_bt.trials.plan import derive_seed, scene_labels
from consistnav_bt.trials.suite import Suite


@dataclass(frozen=True)
class SyntheticSpec:
    """A stand-in for the scenes module's ``EpisodeSpec``: what the synthetic episode needs."""

    target: str
    geodesic: float
    feasible: bool


def synthetic_sampler(suite: Suite, seed: int) -> list[tuple[str, Any, Any, list[Any]]]:
    """Per scene of the suite, ``episodes_per_scene`` synthetic specs (see module docstring)."""
    out = []
    targets = list(suite.targets or TARGET_CATEGORIES)
    for label, scene_seed in scene_labels(suite):
        rng = np.random.default_rng(derive_seed(seed, f"sample/{label}"))
        specs = [SyntheticSpec(target=str(rng.choice(targets)),
                               geodesic=float(rng.uniform(1.0, 12.0)),
                               feasible=bool(rng.random() > 0.05))
                 for _ in range(suite.episodes_per_scene)]
        out.append((label, scene_seed, None, specs))
    return out


def _burn(rng: np.random.Generator, rounds: int) -> float:
    """``rounds`` small matrix products: a fixed amount of CPU work per step."""
    m = rng.standard_normal((24, 24))
    acc = 0.0
    for _ in range(rounds):
        m = np.tanh(m @ m.T * 0.05)
        acc += float(m[0, 0])
    return acc


def _block_forever() -> None:
    """Never return (the ``block`` fault): sleep in a loop, as a stuck call would wait."""
    while True:
        time.sleep(3600)


def synthetic_episode(task: Any, context: Any) -> dict:
    """Run a :class:`SyntheticSpec` (see the module docstring); returns the record fields."""
    opts = context.options or {}
    faults = opts.get("faults") or {}
    t_setup = time.perf_counter()
    if task.episode_id in faults.get("raise", ()):
        raise RuntimeError(f"injected fault in episode {task.episode_id}")
    if task.episode_id in faults.get("exit", ()):
        os._exit(3)
    if task.episode_id in faults.get("block", ()):
        _block_forever()
    if task.episode_id in faults.get("edit_tree", ()):        # the tree edited during the run
        with open(context.tree_path, "a", encoding="utf-8") as f:
            f.write("# edited during the run\n")
    if opts.get("check_tree"):                  # compile as the real episode does, and check it
        from consistnav_bt.tree import compile_file
        from consistnav_bt.trials.worker import check_tree_unchanged

        check_tree_unchanged(compile_file(context.tree_path, overrides=dict(context.overrides)), context)
    spec: SyntheticSpec = task.spec
    rng = np.random.default_rng(task.seed)
    max_steps = context.max_steps
    work = int(opts.get("work", 0))
    step_seconds = float(opts.get("step_seconds", 0.0))
    setup = time.perf_counter() - t_setup

    # The outcome is drawn first so the walk length follows from it.
    success = spec.feasible and bool(rng.random() < 0.55)
    stopped = success or bool(rng.random() < 0.5)
    steps = int(rng.integers(20, max_steps)) if stopped else max_steps
    t_steps = time.perf_counter()
    path_length = 0.0
    for _ in range(steps):
        if work:
            _burn(rng, work)
        if step_seconds:
            time.sleep(step_seconds)
        path_length += 0.25 if rng.random() < 0.6 else 0.0
    steps_s = time.perf_counter() - t_steps
    path_length = max(path_length, spec.geodesic if success else 0.0)

    committed_true = bool(rng.random() < 0.4) or success
    visible = int(rng.integers(0, 20))
    near = None
    if stopped and (success or rng.random() < 0.7):
        near = {"instance_id": int(rng.integers(1, 50)),
                "category": task.target if success or rng.random() < 0.3 else "armchair",
                "distance": float(rng.uniform(0.3, 1.0)), "is_target": success}
    evidence = {
        "target_visible_frames": visible,
        "target_detected_frames": int(min(visible, rng.integers(0, 10))),
        "false_detection_frames": int(rng.integers(0, 10)),
        "committed_true": committed_true,
        "committed_true_steps": int(rng.integers(1, 60)) if committed_true else 0,
        "committed_false_steps": int(rng.integers(0, 40)),
        "abandoned_true": committed_true and not success,
        "true_rejections": [],
        "stop_nearest": near,
        "frontiers_remaining": int(rng.integers(0, 4)),
    }
    final_state = "SUCCESS" if success else str(rng.choice(["SEARCH", "APPROACH", "FAILOVER"]))
    return {
        "success": success,
        "spl": spec.geodesic / max(path_length, spec.geodesic) if success else 0.0,
        "steps": steps,
        "max_steps": max_steps,
        "stopped": stopped,
        "path_length": path_length,
        "geodesic": spec.geodesic if spec.feasible else None,
        "distance_to_goal": 0.1 if success else float(rng.uniform(0.3, 6.0)),
        "feasible": spec.feasible,
        "final_state": final_state,
        "candidates": {"count": int(rng.integers(0, 12)), "true_target": int(committed_true),
                       "false": int(rng.integers(0, 6)), "failed": int(rng.integers(0, 3)),
                       "max_confidence": float(rng.uniform(0.0, 1.0)), "active": -1},
        "evidence": evidence,
        "state_steps": {"SEARCH": steps},
        "transitions": [],
        "timings": {"setup": setup, "tick": steps_s, "world": 0.0, "record": 0.0},
    }


def harness_episode(task: Any, context: Any) -> dict:
    """Tick ``context.tree_path`` on the harness (see the module docstring): the record's fields.

    The script puts one instance of the target 2.5 m ahead and a frontier behind it, seeded
    by the episode's seed; the episode runs until the tree stops or ``max_steps``. Its
    recorder (:func:`~consistnav_bt.trials.feed.episode_recorder`) writes the snapshot with
    ``--snapshots`` and feeds the live views when the context has a feed.
    """
    from consistnav_bt.stack.harness import Harness, Script, ScriptedObject
    from consistnav_bt.tree import compile_file
    from consistnav_bt.trials.feed_client import episode_recorder

    opts = context.options or {}
    step_seconds = float(opts.get("step_seconds", 0.0))
    spec: SyntheticSpec = task.spec
    t0 = time.perf_counter()
    compiled = compile_file(context.tree_path, overrides=dict(context.overrides))
    harness = Harness(Script(target=spec.target, seed=task.seed, frontiers=[(8.0, 0.0)],
                             objects=[ScriptedObject((2.5, 0.5), spec.target, score=0.8)]))
    recorder = episode_recorder(context, task, compiled)
    setup = time.perf_counter() - t0

    def on_tick(step: int, store: dict) -> None:
        if recorder is not None:
            recorder.on_tick(step, store)
        if step_seconds:
            time.sleep(step_seconds)

    try:
        result = harness.run(compiled, max_steps=context.max_steps, on_tick=on_tick)
    except BaseException as exc:
        if recorder is not None:
            recorder.close(error=exc)
        raise
    success = result.stopped and result.final_state == "SUCCESS"
    if recorder is not None:
        if context.snapshots == "failures" and success:
            recorder.discard()
        else:
            recorder.close()
    steps = result.steps
    return {
        "success": success, "spl": 1.0 if success else 0.0, "steps": steps,
        "max_steps": context.max_steps, "stopped": result.stopped,
        "path_length": 0.25 * steps, "geodesic": spec.geodesic, "distance_to_goal": 0.0 if success else 1.0,
        "feasible": True, "final_state": result.final_state,
        "evidence": {"target_visible_frames": steps, "target_detected_frames": steps,
                     "false_detection_frames": 0, "committed_true": True,
                     "committed_true_steps": steps, "committed_false_steps": 0,
                     "abandoned_true": not success, "true_rejections": [], "stop_nearest": None,
                     "frontiers_remaining": 1},
        "state_steps": {}, "transitions": result.transitions,
        "timings": {"setup": setup, "tick": result.tick_seconds, "world": result.world_seconds},
    }
