"""The episode record: one JSON line of ``episodes.jsonl`` per finished episode.

Fields, in the order they are written:

==================== ======================================================================
field                meaning
==================== ======================================================================
episode_id           ``<scene>-e<k>`` (see :mod:`consistnav_bt.trials.plan`)
scene, scene_seed    the scene's label and generator seed (null for a spec file)
target               target category
seed                 the episode's own seed, derived from (suite seed, episode id)
success              STOP within ``success_distance`` of a view point (null on error)
spl                  ``s * l* / max(l, l*)`` for this episode, eq. (exp_metrics)
steps, max_steps     actions taken (STOP included), and the budget
stopped              the tree emitted STOP (false: the budget ran out)
path_length          metres actually driven (sum of position changes)
geodesic             l*, the shortest path to the nearest view point (null if unreachable)
distance_to_goal     distance from the final position to the nearest view point
feasible             the scenes module's feasibility flag for the episode
final_state          the executive state at the end (``/exec/state``)
failure_cause        one of the six causes (:mod:`consistnav_bt.trials.causes`); null on error
error                null, or ``{"message": ..., "traceback": ...}``
candidates           candidate-memory statistics at the end: ``count``, ``true_target``
                     (candidates on a true target instance), ``false`` (the rest),
                     ``failed`` (failure flag set), ``max_confidence``, ``active``
evidence             what the failure-cause rules read (below)
state_steps          steps spent in each executive state
transitions          the executive's transitions: ``{step, from, to, reason, node}``
timings              seconds: ``total``, ``setup`` (compile, world, stack), ``tick``,
                     ``world``, ``record`` (evidence and record building), and ``pid``
==================== ======================================================================

``evidence``:

- ``target_visible_frames``: frames in which a true target instance covered at least the
  tracker's pixel threshold of the segmentation image (ground truth visibility);
- ``target_detected_frames``: frames with a target-category detection on a true instance;
- ``false_detection_frames``: frames with a target-category detection on anything else;
- ``committed_true`` / ``committed_true_steps``: the executive pursued a true target
  instance (active candidate, or an approach/verify/dock subgoal, on it) at some step / for
  how many steps; ``committed_false_steps``: the same on anything else;
- ``abandoned_true``: after pursuing a true instance, the executive pursued something else
  or went back to search;
- ``stop_nearest``: at the final position, the nearest object within the tracker's radius,
  ``{instance_id, category, distance, is_target}``, or null;
- ``frontiers_remaining``: frontiers left when the episode ended (null if unknown).

Everything except ``timings`` is a pure function of (tree, suite, seed, episode id), so
records from any backend and worker count compare equal once ``timings`` is dropped
(:func:`comparable`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

RECORD_FIELDS: tuple[str, ...] = (
    "episode_id", "scene", "scene_seed", "target", "seed", "success", "spl", "steps",
    "max_steps", "stopped", "path_length", "geodesic", "distance_to_goal", "feasible",
    "final_state", "failure_cause", "error", "candidates", "evidence", "state_steps",
    "transitions", "timings",
)

EVIDENCE_FIELDS: tuple[str, ...] = (
    "target_visible_frames", "target_detected_frames", "false_detection_frames",
    "committed_true", "committed_true_steps", "committed_false_steps", "abandoned_true",
    "stop_nearest", "frontiers_remaining",
)


@dataclass
class EpisodeRecord:
    """One episode's outcome; see the module docstring for each field."""

    episode_id: str
    scene: str
    scene_seed: int | None
    target: str
    seed: int
    success: bool | None = None
    spl: float | None = None
    steps: int = 0
    max_steps: int = 0
    stopped: bool = False
    path_length: float = 0.0
    geodesic: float | None = None
    distance_to_goal: float | None = None
    feasible: bool | None = None
    final_state: str | None = None
    failure_cause: str | None = None
    error: dict | None = None
    candidates: dict = field(default_factory=dict)
    evidence: dict = field(default_factory=dict)
    state_steps: dict = field(default_factory=dict)
    transitions: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The JSON-ready dict, fields in :data:`RECORD_FIELDS` order, NaN/inf as null."""
        d = asdict(self)
        return {k: jsonable(d[k]) for k in RECORD_FIELDS}


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python values and NaN/inf as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return jsonable(value.tolist())
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    try:
        f = float(value)
    except (TypeError, ValueError):
        return str(value)
    return f if math.isfinite(f) else None


def error_record(task: Any, message: str, traceback: str | None, max_steps: int = 0,
                 timings: dict | None = None) -> dict:
    """The record of an episode that raised or whose worker died (``error`` set, no cause)."""
    return EpisodeRecord(
        episode_id=task.episode_id, scene=task.scene, scene_seed=task.scene_seed,
        target=task.target, seed=task.seed, max_steps=max_steps,
        error={"message": message, "traceback": traceback}, timings=timings or {},
    ).to_dict()


def is_error(record: dict) -> bool:
    """True for an error record (it counts in ``errors``, not in SR, SPL or the causes)."""
    return record.get("error") is not None


def comparable(record: dict) -> dict:
    """The record without ``timings`` (and without an error's traceback, whose frames name
    the process): what must be identical across backends and worker counts."""
    out = {k: v for k, v in record.items() if k != "timings"}
    if out.get("error"):
        out["error"] = {"message": out["error"].get("message")}
    return out
