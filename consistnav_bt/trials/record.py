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
error                null, or ``{"message": ..., "traceback": ..., "kind": ...}`` (below)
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
- ``target_detected_frames``: frames with a target-category detection on a true instance
  (its ``instance_id``, or the segmentation under its mask when the detector sets none);
- ``false_detection_frames``: frames with a target-category detection on anything else;
- ``committed_true`` / ``committed_true_steps``: the executive pursued a true target
  instance (active candidate, or an approach/verify/dock subgoal, on it) at some step / for
  how many steps; ``committed_false_steps``: the same on anything else;
- ``abandoned_true``: after pursuing a true instance, the executive pursued something else
  or went back to search;
- ``true_rejections``: each time a committed state went to FAILOVER while the step before
  pursued a true instance, ``{step, from, reason, m_plus, m_minus, c_hat, iota_bar}``: the
  transition's reason and the candidate's evidence then (why the executive gave up a true
  target: its counts against it, its ITM history below tau_itm, ...); empty without the
  memory, or when it never gave one up;
- ``stop_nearest``: at the final position, the nearest object within the tracker's radius,
  ``{instance_id, category, distance, is_target}``, or null;
- ``frontiers_remaining``: frontiers left when the episode ended (null if unknown).

``error.kind`` says what went wrong (:data:`ERROR_KINDS`):

- ``exception``: the episode function raised; ``traceback`` is Python's;
- ``worker-died``: the worker process ended mid-episode (``os._exit``, a native crash, a
  kill); ``traceback`` says how it ended (exit code or signal);
- ``episode-timeout``: the episode ran past ``--episode-timeout``; its worker was killed
  and replaced. The message starts with ``episode-timeout:``;
- ``inputs-changed``: a tree file changed on disk after the run started; such a record is
  never written (the runner stops the run with ``error[inputs-changed]`` and keeps the
  episodes finished before; ``--resume`` after restoring the file runs the rest).

Whatever the kind, an error record is a fault of the software, not an outcome of the
navigation: it counts in ``errors`` and is left out of SR, SPL and the causes (the
navigation's own ``timeout`` cause is the step budget running out, something else).

:func:`check_record` is what readers (``report``, ``render``, ``--resume``) apply to each
line: a record of the wrong shape (a missing field, ``"success": "yes"``) is refused with
the field's name, rather than counted wrongly.

Everything except ``timings`` is a pure function of (tree, suite, seed, episode id), so
records from any backend and worker count compare equal once ``timings`` is dropped
(:func:`comparable`).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

from consistnav_bt.trials.causes import CAUSES

RECORD_FIELDS: tuple[str, ...] = (
    "episode_id", "scene", "scene_seed", "target", "seed", "success", "spl", "steps",
    "max_steps", "stopped", "path_length", "geodesic", "distance_to_goal", "feasible",
    "final_state", "failure_cause", "error", "candidates", "evidence", "state_steps",
    "transitions", "timings",
)

EVIDENCE_FIELDS: tuple[str, ...] = (
    "target_visible_frames", "target_detected_frames", "false_detection_frames",
    "committed_true", "committed_true_steps", "committed_false_steps", "abandoned_true",
    "true_rejections", "stop_nearest", "frontiers_remaining",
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


#: The kinds of error record (``error.kind``; see the module docstring).
EXCEPTION, WORKER_DIED, EPISODE_TIMEOUT = "exception", "worker-died", "episode-timeout"
#: An episode that found its tree files changed since the run started: never written to
#: ``episodes.jsonl`` (the runner stops the run instead; ``--resume`` re-runs it).
INPUTS_CHANGED = "inputs-changed"
ERROR_KINDS: tuple[str, ...] = (EXCEPTION, WORKER_DIED, EPISODE_TIMEOUT, INPUTS_CHANGED)


def error_record(task: Any, message: str, traceback: str | None, max_steps: int = 0,
                 timings: dict | None = None, kind: str = EXCEPTION) -> dict:
    """The record of an episode that raised, whose worker died or that timed out
    (``error`` set, no cause)."""
    if kind not in ERROR_KINDS:
        raise ValueError(f"unknown error kind {kind!r}; expected one of {ERROR_KINDS}")
    return EpisodeRecord(
        episode_id=task.episode_id, scene=task.scene, scene_seed=task.scene_seed,
        target=task.target, seed=task.seed, max_steps=max_steps,
        error={"message": message, "traceback": traceback, "kind": kind},
        timings=timings or {},
    ).to_dict()


def is_error(record: dict) -> bool:
    """True for an error record (it counts in ``errors``, not in SR, SPL or the causes)."""
    return record.get("error") is not None


def error_kind(record: dict) -> str | None:
    """The record's ``error.kind`` (None for a non-error record; ``exception`` for an error
    record written before kinds existed)."""
    error = record.get("error")
    if error is None:
        return None
    return error.get("kind") or EXCEPTION


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _nonneg(v: Any) -> bool:
    return _is_num(v) and v >= 0


#: Per field: (accepts the value?, what it must be). ``None`` is accepted where "or null".
_FIELD_RULES: dict[str, tuple[Any, str]] = {
    "episode_id": (lambda v: isinstance(v, str) and v != "", "a non-empty string"),
    "scene": (lambda v: isinstance(v, str), "a string"),
    "scene_seed": (lambda v: v is None or _is_int(v), "an integer or null"),
    "target": (lambda v: isinstance(v, str), "a string"),
    "seed": (_is_int, "an integer"),
    "success": (lambda v: v is None or isinstance(v, bool), "true, false or null"),
    "spl": (lambda v: v is None or (_is_num(v) and 0.0 <= v <= 1.0), "a number in [0, 1] or null"),
    "steps": (lambda v: _is_int(v) and v >= 0, "a non-negative integer"),
    "max_steps": (lambda v: _is_int(v) and v >= 0, "a non-negative integer"),
    "stopped": (lambda v: isinstance(v, bool), "true or false"),
    "path_length": (lambda v: v is None or _nonneg(v), "a non-negative number or null"),
    "geodesic": (lambda v: v is None or _nonneg(v), "a non-negative number or null"),
    "distance_to_goal": (lambda v: v is None or _nonneg(v), "a non-negative number or null"),
    "feasible": (lambda v: v is None or isinstance(v, bool), "true, false or null"),
    "final_state": (lambda v: v is None or isinstance(v, str), "a string or null"),
    "failure_cause": (lambda v: v is None or v in CAUSES,
                      f"one of {', '.join(CAUSES)}, or null"),
    "error": (lambda v: v is None or (
        isinstance(v, dict) and isinstance(v.get("message"), str)
        and (v.get("traceback") is None or isinstance(v.get("traceback"), str))
        and v.get("kind", EXCEPTION) in ERROR_KINDS),
        f"null or {{\"message\": text, \"traceback\": text or null, \"kind\": "
        f"{' | '.join(ERROR_KINDS)}}}"),
    "candidates": (lambda v: isinstance(v, dict), "an object"),
    "evidence": (lambda v: isinstance(v, dict) and (
        v.get("stop_nearest") is None or isinstance(v.get("stop_nearest"), dict)),
        "an object (its stop_nearest an object or null)"),
    "state_steps": (lambda v: isinstance(v, dict), "an object"),
    "transitions": (lambda v: isinstance(v, list), "a list"),
    "timings": (lambda v: isinstance(v, dict), "an object"),
}


def check_record(record: Any) -> tuple[str | None, str] | None:
    """``None`` for a well-formed record, else ``(field, problem)`` for its first problem.

    ``field`` is None when the problem is the record as a whole (not an object). Checks:
    every field of :data:`RECORD_FIELDS` is present with its type (``success`` is a JSON
    boolean, not ``"yes"``), and a non-error record has a ``success`` and a
    ``failure_cause`` that agree (``success`` true exactly when the cause is ``success``).
    """
    if not isinstance(record, dict):
        return None, f"an episode record is a JSON object, not {type(record).__name__}"
    missing = [name for name in RECORD_FIELDS if name not in record]
    if missing:
        shown = ", ".join(missing[:4]) + (", ..." if len(missing) > 4 else "")
        return None, (f"the record lacks {len(missing)} of the {len(RECORD_FIELDS)} fields "
                      f"({shown}); episode records are written by 'consistnav-bt trial'")
    for name in RECORD_FIELDS:
        accepts, wanted = _FIELD_RULES[name]
        value = record[name]
        if not accepts(value):
            return name, f"{name} must be {wanted}, not {_shown(value)}"
    if record["error"] is None:
        if record["success"] is None:
            return "success", "success is null but error is null too: a finished episode has true or false"
        if record["failure_cause"] is None:
            return "failure_cause", ("failure_cause is null but error is null too: a finished "
                                     "episode has one of the six causes")
        if record["success"] != (record["failure_cause"] == "success"):
            return "failure_cause", (f"failure_cause {record['failure_cause']!r} disagrees with "
                                     f"success {str(record['success']).lower()}")
    return None


def _shown(value: Any) -> str:
    text = json.dumps(value) if not isinstance(value, float) or math.isfinite(value) else str(value)
    return text if len(text) <= 40 else text[:37] + "..."


def comparable(record: dict) -> dict:
    """The record without ``timings`` (and without an error's traceback, whose frames name
    the process): what must be identical across backends and worker counts."""
    out = {k: v for k, v in record.items() if k != "timings"}
    if out.get("error"):
        out["error"] = {"message": out["error"].get("message"), "kind": error_kind(record)}
    return out
