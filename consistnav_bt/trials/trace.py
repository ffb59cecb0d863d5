"""The per-episode trace ``DIR/traces/<episode_id>.json.gz`` that ``render`` draws.

A trace is small (a few tens of kB gzipped for 500 steps) and self-contained, so a run
folder can be rendered without the checkout's scenes and without snapshots:

``scene``
    ``bounds`` (x0, y0, x1, y1), ``walls`` as boxes ``[x0, y0, x1, y1]``, ``objects``
    ``[{instance_id, category, center, size, yaw}]``, ``target_ids``, ``view_points``,
    ``start`` (x, y, theta).
``steps``
    one entry per tick: ``[x, y, theta, state, action, subgoal_kind]`` (the true pose).
``frames``
    every ``every`` ticks and at the last one: ``{step, subgoal, frontiers: [[x, y], ...],
    candidates: [[x, y, confidence], ...]}``.
``outcome``
    success, failure_cause, final position.

:class:`TraceRecorder` is an ``on_tick`` hook like the evidence tracker.
"""

from __future__ import annotations

import gzip
import json
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np

from consistnav_bt.errors import InputError
from consistnav_bt.trials.record import jsonable


def _xy_list(points: Any) -> list:
    if points is None:
        return []
    arr = np.asarray(points, dtype=float)
    if arr.size == 0:
        return []
    return np.round(arr.reshape(-1, arr.shape[-1])[:, :2], 3).tolist()


def scene_summary(scene_spec: Any, episode: Any) -> dict:
    """The ``scene`` part of a trace, from the scene spec and the episode spec."""
    walls = []
    for wall in getattr(scene_spec, "wall_segments", lambda: [])():
        walls.append([round(float(v), 3) for v in wall.box().aabb()])
    objects = [{"instance_id": int(o.instance_id), "category": str(o.category),
                "center": [float(o.center[0]), float(o.center[1])],
                "size": [float(v) for v in o.size], "yaw": float(o.yaw)}
               for o in getattr(scene_spec, "objects", [])]
    return {
        "name": str(getattr(scene_spec, "name", "")),
        "bounds": jsonable(getattr(scene_spec, "bounds", None)),
        "walls": walls,
        "objects": objects,
        "target_ids": [int(i) for i in getattr(episode, "target_instances", [])],
        "view_points": _xy_list(getattr(episode, "view_points", None)),
        "start": jsonable(getattr(episode, "start", None)),
    }


class TraceRecorder:
    """Collects a trace tick by tick (see the module docstring).

    Args:
        pose_fn: returns the agent's true pose (x, y, theta) now.
        candidates_fn: ``store -> [[x, y, confidence], ...]`` from the candidate memory.
        frontiers_fn: ``store -> [[x, y], ...]`` frontier waypoints.
        every: ticks between two frames.
    """

    def __init__(self, pose_fn: Callable[[], Any], candidates_fn: Callable[[dict], list],
                 frontiers_fn: Callable[[dict], list], every: int = 5):
        self.pose_fn = pose_fn
        self.candidates_fn = candidates_fn
        self.frontiers_fn = frontiers_fn
        self.every = max(1, every)
        self.steps: list[list] = []
        self.frames: list[dict] = []
        self._last_store: dict | None = None

    def frame(self, step: int, store: dict) -> dict:
        subgoal = store.get("/plan/subgoal")
        return {"step": step,
                "subgoal": None if subgoal is None else _xy_list(subgoal)[0],
                "frontiers": self.frontiers_fn(store),
                "candidates": self.candidates_fn(store)}

    def on_tick(self, step: int, store: dict) -> None:
        x, y, theta = (float(v) for v in np.asarray(self.pose_fn(), dtype=float)[:3])
        self.steps.append([round(x, 3), round(y, 3), round(theta, 3),
                           store.get("/exec/state"), store.get("/act/action"),
                           store.get("/plan/subgoal_kind")])
        if step % self.every == 0:
            self.frames.append(self.frame(step, store))
        self._last_store = store

    def finish(self, store: dict) -> None:
        """Add the last tick's frame if the sampling skipped it."""
        if self.steps and (not self.frames or self.frames[-1]["step"] != len(self.steps) - 1):
            self.frames.append(self.frame(len(self.steps) - 1, store))


def write_trace(path: Path, trace: dict) -> None:
    """Write a trace atomically (temporary file, then ``os.replace``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    with gzip.open(tmp, "wt", encoding="utf-8", compresslevel=5) as fh:
        json.dump(jsonable(trace), fh, separators=(",", ":"))
    os.replace(tmp, path)


def trace_path(out_dir: str | Path, episode_id: str) -> Path:
    return Path(out_dir) / "traces" / f"{episode_id}.json.gz"


def read_trace(out_dir: str | Path, episode_id: str) -> dict:
    """The trace of ``episode_id`` in a run folder (a one-line error if there is none)."""
    path = trace_path(out_dir, episode_id)
    if not path.is_file():
        raise InputError(f"no trace for episode '{episode_id}' in {out_dir} (traces/ holds "
                         f"one per finished, non-error episode)", str(out_dir), code="no-trace")
    with gzip.open(path, "rt", encoding="utf-8") as fh:
        return json.load(fh)
