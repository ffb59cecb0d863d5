"""The blackboard: one shared store, split into namespaces, that every leaf reads and writes.

ConsistNav-BT uses py_trees' blackboard (:mod:`py_trees.blackboard`) as it is: keys are
absolute paths such as ``/memory/pcm``. Each leaf registers exactly the keys it declares in
its ``READS`` and ``WRITES`` class attributes (see :class:`consistnav_bt.engine.behaviour.Leaf`), so
touching any other key fails at once with the leaf's name, and the compiler can tell which
leaves touch which keys.

Namespaces (DESIGN.md, "One step, as data"):

========== =================================================================================
namespace  holds
========== =================================================================================
/obs       the world's observation this step: rgb, depth, seg, pose, step, collided
/perception detections of this step (:class:`consistnav_bt.interfaces.Detection`)
/map       occupancy and explored grids, frontiers, value map
/memory    the Persistent Candidate Memory (``/memory/pcm``)
/exec      executive state, entered step, active candidate, counters, visited/failed regions
/guard     the stability guards' own state (spin budget, stall counter, recovery budget)
/plan      subgoal, path, the planner's proposed action
/act       the action emitted this step
/episode   target category, step budget, episode id, the world handle
========== =================================================================================

The keys listed in :data:`KEYS` are the core ones; a module or a user's leaf may use other
keys under these namespaces (call :func:`define` to document them so snapshots and
``consistnav-bt schema`` can describe them).
"""

from __future__ import annotations

from dataclasses import dataclass

import py_trees

from consistnav_bt.algo import states

NAMESPACES: tuple[str, ...] = (
    "/obs", "/perception", "/map", "/memory", "/exec", "/guard", "/plan", "/act", "/episode",
)


@dataclass(frozen=True)
class KeySpec:
    """What a blackboard key holds: a type description and one line of documentation."""

    key: str
    type: str
    doc: str


KEYS: dict[str, KeySpec] = {}


def define(key: str, type: str, doc: str) -> KeySpec:
    """Document a blackboard key. The key must live under one of :data:`NAMESPACES`."""
    if namespace_of(key) is None:
        raise ValueError(f"blackboard key '{key}' is not under one of {', '.join(NAMESPACES)}")
    spec = KeySpec(key, type, doc)
    KEYS[key] = spec
    return spec


def namespace_of(key: str) -> str | None:
    """The namespace of an absolute key (``/memory/pcm`` -> ``/memory``), or None."""
    for ns in NAMESPACES:
        if key.startswith(ns + "/") and len(key) > len(ns) + 1:
            return ns
    return None


for _k, _t, _d in (
    ("/obs/rgb", "ndarray[H,W,3] uint8", "RGB image of this step"),
    ("/obs/depth", "ndarray[H,W] float32", "linear depth in metres; NaN where invalid or out of range"),
    ("/obs/seg", "ndarray[H,W] int32", "segmentation (instance ids, -1 background); only the simulated detector reads it"),
    ("/obs/pose", "ndarray[3] float", "agent pose (x, y, theta) in metres and radians"),
    ("/obs/step", "int", "index of this step in the episode, from 0"),
    ("/obs/collided", "bool", "the last FORWARD did not move the agent"),
    ("/obs/camera", "CameraSpec", "intrinsics and mounting of the RGB-D camera"),
    ("/perception/detections", "list[Detection]", "detections of this step, with world positions when projected"),
    ("/map/occupancy", "OccupancyMap", "occupancy and explored grids"),
    ("/map/frontiers", "list[Frontier]", "frontiers with their waypoints and values"),
    ("/map/value", "ValueMap", "VLFM-style semantic value map"),
    ("/map/nav", "NavQuery", "planner distance queries from the agent's current position"),
    ("/memory/pcm", "CandidateMemory", "the Persistent Candidate Memory, eq. (candidate)"),
    ("/memory/objects", "ObjectMap",
     "the non-executive baseline's fused target objects (position, confidence, frames)"),
    ("/memory/careful", "TrackStore",
     "the careful peer's fused tracks (position, decaying confidence, target and look-alike "
     "frames, mean ITM, rejected), its committed goal, approach point and arrival look"),
    ("/exec/pursuit", "Pursuit", "the active candidate's pursuit: docking-point planner distances "
     "d_now, d_best, steps since d_best improved, rank persistence"),
    ("/guard/spin", "SpinBudget", "anti-spin: spin budget b_spin and the previous pose"),
    ("/guard/stall", "StallTracker", "stall detection: stall counter s_t and the previous pose"),
    ("/guard/recovery", "RecoveryState", "bounded recovery: active escape, its budget use, its subgoal"),
    ("/guard/events", "list[dict]", "guard interventions this episode: step, guard, event, detail"),
    ("/exec/state", "str", "executive state q_t, one of the seven"),
    ("/exec/entered_step", "int", "step at which the current state was entered"),
    ("/exec/active", "int", "id of the active candidate i*, or -1"),
    ("/exec/counters", "dict[str,int]", "executive counters (k_app, failovers, ...)"),
    ("/exec/visited", "list[(x,y)]", "visited regions R_t"),
    ("/exec/failed_regions", "list[(x,y)]", "failed regions F_t"),
    ("/exec/last_resort", "int", "the candidate the executive returned to when the action budget "
     "ran low (LastResortDue / SelectLastResort), or -1"),
    ("/exec/transitions", "list[dict]", "transitions taken this episode: step, from, to, reason, node"),
    ("/plan/subgoal", "ndarray[2] | None", "the subgoal gamma_t* the planner drives to"),
    ("/plan/subgoal_kind", "str", "frontier, approach, verify, dock, recovery, face (turning to "
     "look at the object at its docking/approach point) or none"),
    ("/plan/goal_object", "int", "the careful peer's goal: the id of the track in /memory/careful "
     "it heads for, or -1"),
    ("/plan/path", "ndarray[N,2] | None", "the planned path to the subgoal"),
    ("/plan/proposed_action", "str", "the action the planner proposes before the guards"),
    ("/act/action", "str", "the action emitted this step: FORWARD, LEFT, RIGHT or STOP"),
    ("/episode/target", "str", "target category g"),
    ("/episode/max_steps", "int", "action budget"),
    ("/episode/id", "str", "episode id"),
    ("/episode/stack", "NavStack", "the fixed perception-mapping-planning stack (consistnav_bt.interfaces)"),
):
    define(_k, _t, _d)


class BlackboardAccessError(RuntimeError):
    """A leaf touched a blackboard key it did not declare, or read one not yet written."""


def storage() -> dict:
    """The raw py_trees storage dict (for the recorder and tests; leaves use their client)."""
    return py_trees.blackboard.Blackboard.storage


def reset(initial: dict[str, object] | None = None) -> None:
    """Clear the whole blackboard and write the executive's initial keys, then ``initial``.

    Call once per episode before the first tick. The executive starts in SEARCH, with no
    active candidate, empty counters, regions and transition log.
    """
    py_trees.blackboard.Blackboard.clear()
    store = py_trees.blackboard.Blackboard.storage
    store["/exec/state"] = states.INITIAL
    store["/exec/entered_step"] = 0
    store["/exec/active"] = -1
    store["/exec/counters"] = {}
    store["/exec/visited"] = []
    store["/exec/failed_regions"] = []
    store["/exec/last_resort"] = -1
    store["/exec/transitions"] = []
    store["/obs/step"] = 0
    store["/plan/subgoal"] = None
    store["/plan/subgoal_kind"] = "none"
    store["/plan/path"] = None
    store["/plan/proposed_action"] = None
    store["/act/action"] = None
    for key, value in (initial or {}).items():
        store[key] = value


TRANSITION_KEYS_WRITE: tuple[str, ...] = ("/exec/state", "/exec/entered_step", "/exec/transitions")
TRANSITION_KEYS_READ: tuple[str, ...] = ("/obs/step",)


def record_transition(get, put, to: str, reason: str, node: str) -> bool:
    """Set the executive state to ``to`` and log the transition; True if the state changed.

    ``get(key)`` and ``put(key, value)`` access the blackboard (a leaf passes its client's
    methods, so access checks apply). Writes ``/exec/state``, ``/exec/entered_step`` and
    appends ``{step, from, to, reason, node}`` to ``/exec/transitions``. A transition to the
    current state is not logged and does not reset ``entered_step``.
    """
    current = get("/exec/state")
    if current == to:
        return False
    step = get("/obs/step")
    put("/exec/state", to)
    put("/exec/entered_step", step)
    log = get("/exec/transitions")
    log.append({"step": step, "from": current, "to": to, "reason": reason, "node": node})
    return True
