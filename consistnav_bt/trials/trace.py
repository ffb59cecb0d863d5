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

:class:`TraceRecorder` is an ``on_tick`` hook like the evidence tracker. :func:`write_trace`
writes through a temporary name and renames, so a trace is whole or absent;
:func:`read_trace` checks what it reads (:func:`check_trace`): a truncated, corrupt or
misshapen trace is one positioned line, ``traces/<id>.json.gz:1:COL: error[bad-trace]: ...``,
the place being in the decompressed JSON text (one line).
"""

from __future__ import annotations

import gzip
import json
import math
import os
import zlib
from pathlib import Path
from typing import Any, Callable

import numpy as np

from consistnav_bt.errors import InputError
from consistnav_bt.trials.jsonpos import line_col, top_level_offsets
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
    """The trace of ``episode_id`` in a run folder, checked (a one-line error if there is
    none, or if it is truncated, corrupt or of the wrong shape)."""
    path = trace_path(out_dir, episode_id)
    if not path.is_file():
        raise InputError(f"no trace for episode '{episode_id}' in {out_dir} (traces/ holds "
                         f"one per finished, non-error episode)", str(out_dir), code="no-trace")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read the trace: {exc.strerror or exc}", str(path),
                         code="bad-trace") from None
    text = _gunzip_text(data, str(path))
    try:
        trace = json.loads(text)
    except ValueError as exc:
        raise InputError(f"the trace is not valid JSON ({getattr(exc, 'msg', exc)}); "
                         f"{_RERUN}", str(path), getattr(exc, "lineno", 1),
                         getattr(exc, "colno", 1), code="bad-trace") from None
    problem = check_trace(trace)
    if problem is not None:
        key, message = problem
        line, col = line_col(text, top_level_offsets(text).get(key, 0) if key else 0)
        raise InputError(f"bad trace: {message}; {_RERUN}", str(path), line, col,
                         code="bad-trace")
    return trace


_RERUN = "re-run the episode (remove its line from episodes.jsonl, then --resume)"


def _gunzip_text(data: bytes, shown: str) -> str:
    """The text of a gzip file; a file that is not gzip, or is cut short or damaged, is a
    positioned ``bad-trace`` error (the place: where the readable JSON text stops)."""
    if data[:2] != b"\x1f\x8b":
        raise InputError("not a gzip file (a trace is gzip-compressed JSON written by "
                         f"'consistnav-bt trial'); {_RERUN}", shown, 1, 1, code="bad-trace")
    out = bytearray()
    rest = data
    while rest:
        d = zlib.decompressobj(wbits=31)
        try:
            for i in range(0, len(rest), 1 << 16):
                out += d.decompress(rest[i:i + (1 << 16)])
                if d.eof:
                    break
        except zlib.error as exc:
            line, col = _place(out)
            raise InputError(f"the trace's compressed data is damaged ({exc}) after {len(out)} "
                             f"bytes of JSON; {_RERUN}", shown, line, col,
                             code="bad-trace") from None
        if not d.eof:
            out += d.flush()
            line, col = _place(out)
            raise InputError(f"the trace is truncated: it ends after {len(out)} bytes of JSON "
                             f"(was the run killed while writing it?); {_RERUN}", shown,
                             line, col, code="bad-trace")
        rest = d.unused_data
        if rest and rest[:2] != b"\x1f\x8b":
            break  # trailing garbage after the last member: what gzip tools ignore
    try:
        return out.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = _place(out[:exc.start])
        raise InputError(f"the trace is not UTF-8 text; {_RERUN}", shown, line, col,
                         code="bad-trace") from None


def _place(text: bytes) -> tuple[int, int]:
    """``(line, col)`` just past ``text`` (the decompressed bytes read so far)."""
    s = text.decode("utf-8", "replace")
    return line_col(s + " ", len(s))


def _num(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _xy(v: object, n: int = 2) -> bool:
    return isinstance(v, list) and len(v) >= n and all(_num(x) for x in v[:n])


#: The top-level keys of a trace: (key, type, what it must be).
_TOP = (("episode_id", str, "a string"), ("target", str, "a string"), ("scene", dict, "an object"),
        ("steps", list, "a list"), ("frames", list, "a list"))


def check_trace(trace: object) -> tuple[str | None, str] | None:
    """``None`` for a trace that ``render`` can draw, else ``(top-level key, problem)``."""
    if not isinstance(trace, dict):
        return None, f"a trace is a JSON object, not {type(trace).__name__}"
    for key, typ, wanted in _TOP:
        if key not in trace:
            return None, f"the trace lacks '{key}'"
        if not isinstance(trace[key], typ):
            return key, f"'{key}' must be {wanted}"
    scene = trace["scene"]
    bounds = scene.get("bounds")
    if bounds is not None and not _xy(bounds, 4):
        return "scene", "scene.bounds must be [x0, y0, x1, y1] or null"
    for i, wall in enumerate(scene.get("walls") or []):
        if not _xy(wall, 4):
            return "scene", f"scene.walls[{i}] must be [x0, y0, x1, y1]"
    for i, obj in enumerate(scene.get("objects") or []):
        if not (isinstance(obj, dict) and isinstance(obj.get("instance_id"), int)
                and isinstance(obj.get("category"), str) and _xy(obj.get("center"))
                and _xy(obj.get("size")) and _num(obj.get("yaw"))):
            return "scene", (f"scene.objects[{i}] must be {{instance_id, category, center: [x, y], "
                             f"size: [w, d, h], yaw}}")
    for i, vp in enumerate(scene.get("view_points") or []):
        if not _xy(vp):
            return "scene", f"scene.view_points[{i}] must be [x, y]"
    if not isinstance(scene.get("target_ids", []), list):
        return "scene", "scene.target_ids must be a list of instance ids"
    for i, step in enumerate(trace["steps"]):
        if not (_xy(step, 3) and len(step) >= 4
                and (step[3] is None or isinstance(step[3], str))):
            return "steps", f"steps[{i}] must be [x, y, theta, state, ...]"
    for i, frame in enumerate(trace["frames"]):
        if not (isinstance(frame, dict) and isinstance(frame.get("step"), int)
                and all(_xy(f) for f in frame.get("frontiers") or [])
                and all(_xy(c, 3) and len(c) >= 4 for c in frame.get("candidates") or [])
                and (frame.get("subgoal") is None or _xy(frame.get("subgoal")))):
            return "frames", (f"frames[{i}] must be {{step, frontiers: [[x, y]], "
                              f"candidates: [[x, y, confidence, failed]], subgoal: [x, y] or null}}")
    return None
