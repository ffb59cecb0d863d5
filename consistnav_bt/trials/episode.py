"""The default episode function: compile the tree, build the world and the stack, run, record.

:func:`default_episode_fn` is what ``consistnav-bt trial`` runs for each episode, in a
worker process:

1. compile the tree file with the run's ``--set`` overrides
   (:func:`consistnav_bt.tree.compile_file`), fresh for each episode so no leaf state
   leaks from one episode into the next (the leaf registry, which only maps names to
   classes, is loaded once per worker: loading it is 300 ms, compiling 1 ms);
2. build the pybullet world of the episode's scene
   (:class:`consistnav_bt.sim.world.PyBulletWorld`, odometry noise from
   ``protocol.odometry_noise``, seeded by the episode's seed, with the run's camera:
   ``context.config["camera"]``, renderer and image size) at the episode's start pose,
   and the shared stack over it (:meth:`consistnav_bt.stack.navigation.NavigationStack.for_world`,
   with the suite's ``perception:`` knobs, seeded by the episode's seed);
3. run :func:`consistnav_bt.engine.loop.run_episode` with three ``on_tick`` hooks: the
   :class:`~consistnav_bt.trials.evidence.EvidenceTracker` (the cause rules' inputs), the
   :class:`~consistnav_bt.trials.trace.TraceRecorder` (for ``render``) and, with
   ``--snapshots`` or a tick feed (``--live``, ``--groot2``), the
   :class:`consistnav_bt.debug.recorder.SnapshotRecorder` (at the frames level when
   ``context.options["frames"]`` is set: ``trial --frames``;
   :func:`consistnav_bt.trials.feed.episode_recorder`);
4. score the stop with :func:`consistnav_bt.sim.episodes.evaluate_stop` and return the
   record's fields; the trace goes to ``traces/<id>.json.gz`` and, with ``--snapshots
   failures``, a successful episode's snapshot is discarded.

Everything random is seeded from ``task.seed``; nothing reads the worker's identity, the
clock or the order of episodes, so the fields are the same on any backend.

Before any of it, in the process that starts the trial, :func:`preflight` checks that the
run's renderer can run here (``egl``: the eglRenderer plugin and Mesa render a test frame,
:func:`consistnav_bt.sim.egl.egl_problem`), so a machine without EGL fails with one line
before a folder is opened or a worker started.
"""

from __future__ import annotations

import functools
import math
import time
from typing import Any

import numpy as np

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.trials.evidence import EvidenceTracker, candidate_stats
from consistnav_bt.trials.feed_client import episode_recorder
from consistnav_bt.trials.metrics import episode_spl
from consistnav_bt.trials.trace import TraceRecorder, scene_summary, trace_path, write_trace
from consistnav_bt.trials.worker import check_tree_unchanged


def path_length(positions: list[np.ndarray]) -> float:
    """Metres driven along a sequence of (x, y[, theta]) poses."""
    if len(positions) < 2:
        return 0.0
    xy = np.asarray(positions, dtype=float)[:, :2]
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())


def frontier_points(store: dict) -> list:
    """Frontier waypoints on the blackboard (``/map/frontiers``), as ``[[x, y], ...]``."""
    out = []
    for f in store.get("/map/frontiers") or ():
        wp = getattr(f, "waypoint", None)
        if wp is not None:
            out.append([round(float(wp[0]), 3), round(float(wp[1]), 3)])
    return out


def candidate_points(store: dict, limit: int = 64) -> list:
    """Candidates of ``/memory/pcm`` as ``[[x, y, c_hat, failed], ...]`` (at most ``limit``)."""
    pcm = store.get("/memory/pcm")
    if pcm is None or len(pcm) == 0:
        return []
    mu = np.asarray(pcm.mu, dtype=float)[:limit]
    c_hat = np.asarray(pcm.c_hat, dtype=float)[:limit]
    failed = np.asarray(pcm.f)[:limit]
    return [[round(float(m[0]), 3), round(float(m[1]), 3), round(float(c), 3), int(f > 0)]
            for m, c, f in zip(mu, c_hat, failed)]


@functools.lru_cache(maxsize=4)
def worker_registry(home: str | None) -> Any:
    """The leaf registry for ``home`` (built-in ``behaviours/`` and the user's), once per process."""
    from consistnav_bt import paths
    from consistnav_bt.tree import load_registry

    paths.set_home(home)
    return load_registry()


def camera_of(config: dict | None) -> tuple[CameraSpec, str]:
    """``(CameraSpec, renderer)`` of a run's ``config["camera"]`` (default 320x240, tiny)."""
    settings = dict((config or {}).get("camera") or {})
    camera = CameraSpec(width=int(settings.get("width", 320)), height=int(settings.get("height", 240)))
    return camera, str(settings.get("renderer", "tiny"))


def preflight(suite: Any, config: dict, workers: int) -> list[str]:
    """Can this run's episodes render here? Raises a one-line
    :class:`~consistnav_bt.sim.egl.RendererError` (at the suite's ``camera.renderer`` when
    the suite chose it) if not; returns warning lines (EGL threads beyond the cores)."""
    from consistnav_bt.sim import egl

    _, renderer = camera_of(config)
    if renderer != "egl":
        return []
    problem = egl.egl_problem()
    if problem is not None:
        if suite.camera.get("renderer") == "egl":
            line, col = suite.where("camera", "renderer")
            raise egl.RendererError(f"camera.renderer: egl: {problem}", str(suite.path), line, col)
        raise egl.RendererError(f"--renderer egl: {problem}")
    warning = egl.thread_warning(workers)
    return [warning] if warning else []


def warm_up(context: Any) -> None:
    """Import the simulator and load the registry before the first episode (called once by
    each worker), so that cost (about 0.7 s) is not billed to an episode's setup; with the
    EGL renderer, also its probe (a child process rendering one frame, about 1 s)."""
    import consistnav_bt.sim.world  # noqa: F401
    import consistnav_bt.stack.navigation  # noqa: F401

    worker_registry(getattr(context, "home", None))
    if camera_of(getattr(context, "config", None))[1] == "egl":
        from consistnav_bt.sim import egl

        egl.egl_problem()


def build_stack(world: Any, suite: Any, seed: int) -> Any:
    """The shared perception-mapping-planning stack over ``world`` (the suite's knobs)."""
    from consistnav_bt.stack.navigation import NavigationStack

    return NavigationStack.for_world(world, noise=dict(suite.perception), seed=seed)


def default_episode_fn(task: Any, context: Any) -> dict:
    """Run one episode of the real stack (see the module docstring); the record's fields."""
    from consistnav_bt.engine.loop import run_episode
    from consistnav_bt.sim.episodes import evaluate_stop
    from consistnav_bt.sim.world import PyBulletWorld
    from consistnav_bt.tree import compile_file

    t_start = time.perf_counter()
    suite = context.suite
    episode = task.spec
    scene = task.scene_spec
    compiled = compile_file(context.tree_path, overrides=dict(context.overrides),
                            registry=worker_registry(getattr(context, "home", None)))
    check_tree_unchanged(compiled, context)
    camera, renderer = camera_of(context.config)
    world = PyBulletWorld(scene, camera,
                          odometry_noise=float(suite.protocol.get("odometry_noise", 0.0)),
                          seed=task.seed, renderer=renderer)
    recorder = None
    try:
        world.set_start(np.asarray(episode.start, dtype=float))
        stack = build_stack(world, suite, task.seed)
        target_ids = [int(i) for i in episode.target_instances]
        tracker = EvidenceTracker(scene.objects, task.target, target_ids)
        trace = TraceRecorder(lambda: world.pose, candidate_points, frontier_points)
        recorder = episode_recorder(context, task, compiled)
        hook_seconds = [0.0]

        def on_tick(step: int, store: dict) -> None:
            t0 = time.perf_counter()
            tracker.on_tick(step, store)
            trace.on_tick(step, store)
            if recorder is not None:
                recorder.on_tick(step, store)
            hook_seconds[0] += time.perf_counter() - t0

        setup = time.perf_counter() - t_start
        result = run_episode(compiled.tree, world, stack, task.target,
                             max_steps=suite.max_steps, episode_id=task.episode_id,
                             on_tick=on_tick)
        t_rec = time.perf_counter()
        from consistnav_bt.engine import blackboard

        store = blackboard.storage()
        trace.finish(store)
        final = np.asarray(world.pose, dtype=float)
        positions = [s[:2] for s in trace.steps] + [final[:2]]
        success, distance = evaluate_stop(episode, final[:2], suite.success_distance)
        success = bool(success) and result.stopped
        length = path_length(positions)
        geodesic = float(episode.geodesic) if math.isfinite(float(episode.geodesic)) else None
        frontiers = stack.frontiers()
        evidence = tracker.finish(final[:2], len(frontiers))
        fields = {
            "success": success,
            "spl": episode_spl(success, length, geodesic),
            "steps": result.steps,
            "max_steps": suite.max_steps,
            "stopped": result.stopped,
            "path_length": length,
            "geodesic": geodesic,
            "distance_to_goal": float(distance),
            "feasible": bool(episode.feasible),
            "final_state": result.final_state,
            "candidates": candidate_stats(store.get("/memory/pcm"), scene.objects, target_ids,
                                          store.get("/exec/active", -1)),
            "evidence": evidence,
            "state_steps": dict(tracker.state_steps),
            "transitions": result.transitions,
        }
        write_trace(trace_path(context.out_dir, task.episode_id), {
            "episode_id": task.episode_id, "target": task.target,
            "scene": scene_summary(scene, episode), "steps": trace.steps,
            "frames": trace.frames,
            "outcome": {"success": success, "stopped": result.stopped,
                        "final": final.tolist(), "final_state": result.final_state},
        })
        if recorder is not None:
            if context.snapshots == "failures" and success:
                recorder.discard()
            else:
                recorder.close()
        fields["timings"] = {"setup": setup, "tick": result.tick_seconds,
                             "world": result.world_seconds, "hooks": hook_seconds[0],
                             "record": time.perf_counter() - t_rec}
        return fields
    except BaseException as exc:
        if recorder is not None:
            recorder.close(error=exc)
        raise
    finally:
        world.close()


#: Workers call ``episode_fn.warm_up(context)`` once, if the episode function has one; the
#: runner calls ``episode_fn.preflight(suite, config, workers)`` before anything runs.
default_episode_fn.warm_up = warm_up
default_episode_fn.preflight = preflight
