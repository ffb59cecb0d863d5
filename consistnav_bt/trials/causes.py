"""The six outcome classes of the paper's failure-cause analysis (Sec. 4.3), by rule.

The paper assigns each episode one outcome "after inspecting the trajectory, semantic
detections, stop decision, and target passage". Here the same inspection is a list of
rules over the episode record (:mod:`consistnav_bt.trials.record`), tried in order; the
first that holds gives the cause. The order is the precedence.

=== ====================== ===============================================================
 #  cause                  rule (first match wins)
=== ====================== ===============================================================
 1  success                ``success`` (a STOP within success_distance of a view point)
 2  infeasible             ``feasible`` is false: no view point is reachable from the start
                           (the paper's "infeasible / different floor")
 3  unstable_commitment    the episode *had* the target or *acted* on evidence and lost it:
                           (a) it stopped, and not successfully, unless it stopped far from
                           every object with no frontier left (that is rule 5's give-up);
                           the stop landed on a look-alike, a false positive, or short of
                           the true target; or (b) it pursued a true target instance
                           (``evidence.committed_true``) and then did not succeed: it
                           abandoned the pursuit or never closed it
 4  missing_target         the target was visible for at least ``k_visible`` frames
                           (``evidence.target_visible_frames``) and never pursued: the agent
                           passed the target without verifying it
 5  frontier_exhaustion    no frontier goals remained at the end
                           (``evidence.frontiers_remaining == 0``)
 6  timeout                the budget ran out (``stopped`` is false) while searching or
                           recovering, with none of the above
=== ====================== ===============================================================

Why this order:

- success and infeasibility are facts about the episode, not diagnoses, so they come first;
  an infeasible episode that also stopped on a look-alike is counted infeasible, because no
  behaviour could have succeeded.
- Unstable commitment comes before missing target and timeout: an episode that held the
  true target and let it go, or stopped on a wrong object, failed at commitment, whatever
  it did afterwards (including running out of steps while searching again).
- Missing target comes before frontier exhaustion and timeout: a target that was in view
  for ``k_visible`` frames and never pursued is the more specific explanation of a search
  that then ran out of frontiers or of steps.
- Frontier exhaustion comes before timeout: an agent with nothing left to explore that
  wanders until the budget ends has exhausted its frontiers, not its time.
- Every non-error record gets exactly one cause: a stopped, unsuccessful episode matches
  rule 3, or, as a give-up, rule 5 (or 4 before it); an episode that did not stop falls
  through to rule 6 at the latest. An error record has no cause (see :mod:`consistnav_bt.trials.metrics`).

"Far from every object" means ``evidence.stop_nearest`` is null: no object within the
evidence tracker's ``object_radius`` (1.0 m by default) of the stop position.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

SUCCESS = "success"
INFEASIBLE = "infeasible"
UNSTABLE_COMMITMENT = "unstable_commitment"
FRONTIER_EXHAUSTION = "frontier_exhaustion"
TIMEOUT = "timeout"
MISSING_TARGET = "missing_target"

#: The six causes in the order of DESIGN.md's ``summary.json`` (and the paper's figure).
CAUSES: tuple[str, ...] = (SUCCESS, INFEASIBLE, UNSTABLE_COMMITMENT, FRONTIER_EXHAUSTION,
                           TIMEOUT, MISSING_TARGET)

#: Human-readable labels, as in the paper's figure.
LABELS: dict[str, str] = {
    SUCCESS: "Success",
    INFEASIBLE: "Infeasible / different floor",
    UNSTABLE_COMMITMENT: "Unstable commitment",
    FRONTIER_EXHAUSTION: "Frontier exhaustion",
    TIMEOUT: "Step-limit timeout",
    MISSING_TARGET: "Missing target",
}


@dataclass(frozen=True)
class CauseParams:
    """Thresholds of the rules.

    Attributes:
        k_visible: frames the target must have been visible for an un-pursued target to
            count as missed (rule 4). Five frames is more than one 12-turn scan passing over
            it (each turn is 30 degrees, so a scan sees an object in about 2-3 frames).
    """

    k_visible: int = 5


def _evidence(record: dict) -> dict:
    return record.get("evidence") or {}


def gave_up(record: dict) -> bool:
    """A stop far from every object with no frontier left: the agent ran out of places."""
    ev = _evidence(record)
    return bool(record.get("stopped")) and ev.get("stop_nearest") is None \
        and ev.get("frontiers_remaining") == 0


def is_success(record: dict, p: CauseParams) -> bool:
    """Rule 1."""
    return bool(record.get("success"))


def is_infeasible(record: dict, p: CauseParams) -> bool:
    """Rule 2: flagged infeasible by the episode sampler (``feasible: false``)."""
    return record.get("feasible") is False


def is_unstable_commitment(record: dict, p: CauseParams) -> bool:
    """Rule 3: an unreliable stop (not a give-up), or a true target pursued and lost."""
    if record.get("stopped") and not record.get("success") and not gave_up(record):
        return True
    return bool(_evidence(record).get("committed_true"))


def is_missing_target(record: dict, p: CauseParams) -> bool:
    """Rule 4: visible for at least ``k_visible`` frames, never pursued."""
    ev = _evidence(record)
    return (ev.get("target_visible_frames") or 0) >= p.k_visible and not ev.get("committed_true")


def is_frontier_exhaustion(record: dict, p: CauseParams) -> bool:
    """Rule 5: no frontier goals remained."""
    return _evidence(record).get("frontiers_remaining") == 0


def is_timeout(record: dict, p: CauseParams) -> bool:
    """Rule 6: the action budget ran out."""
    return not record.get("stopped")


#: The rules in precedence order: ``(cause, predicate)``.
RULES: tuple[tuple[str, Callable[[dict, CauseParams], bool]], ...] = (
    (SUCCESS, is_success),
    (INFEASIBLE, is_infeasible),
    (UNSTABLE_COMMITMENT, is_unstable_commitment),
    (MISSING_TARGET, is_missing_target),
    (FRONTIER_EXHAUSTION, is_frontier_exhaustion),
    (TIMEOUT, is_timeout),
)


def assign_cause(record: dict, params: CauseParams | None = None) -> str | None:
    """The cause of a record: the first rule of :data:`RULES` that holds; None for an error.

    Every record matches some rule (a stopped record matches 1, 3 or 5; one that did not
    stop matches 6 at the latest), so the final ``ValueError`` only guards against someone
    editing :data:`RULES` into a partial list.
    """
    if record.get("error") is not None:
        return None
    p = params or CauseParams()
    for cause, rule in RULES:
        if rule(record, p):
            return cause
    raise ValueError(f"episode {record.get('episode_id')!r}: no failure-cause rule matches "
                     f"(stopped={record.get('stopped')}, success={record.get('success')})")
