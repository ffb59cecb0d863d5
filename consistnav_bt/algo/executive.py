"""The Finite-State Executive Controller (FSEC), paper Sec. 3.4: predicates as pure functions.

The seven states live in :mod:`consistnav_bt.algo.states`; in a tree they are ``state:``
branches and ``transition:`` nodes, and the guards of every edge are the condition leaves of
``behaviours/executive.py``, each thin over one function of this module. Here are those
functions, so that each equation is testable with numbers computed by hand.

The guarded commitment chain, eq. (fse_transition)::

    SEARCH --strong_or_persistent--> SUSPECT --reconfirmed | stable_rank--> APPROACH
    APPROACH --approach_to_verify | progress_saturated--> VERIFY
    VERIFY --verified_gate--> FINAL_APPROACH --docked--> SUCCESS

and the failure loop, eqs. (failure_route), (failure_update), with its three routes tried in
the order the failover subtree lists them::

    Q_commit --(invalidated, timed out, stalled, refuted)--> FAILOVER
    FAILOVER --recently_verified_close--> VERIFY      (finish docking)
    FAILOVER --failover budget left & a viable other--> APPROACH   (switch candidate)
    FAILOVER --otherwise--> SEARCH                    (return to frontier search)

and, not in the paper, the last resort at the end of the action budget::

    SEARCH --last_resort_due--> FINAL_APPROACH (best_last_resort) --docked--> SUCCESS

Distances (DESIGN.md, "The executive, from the paper"): a candidate's ``mu`` is the
object's centre, inside the furniture; every distance the agent closes is the *planner*
distance from the agent to the candidate's *docking point* (a navigable point beside it,
chosen by eq. (subgoal) among :meth:`NavQuery.docking_points`). :class:`Pursuit` holds
those distances for the active candidate: ``d_now`` and ``d_best`` (the minimum so far).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from consistnav_bt.algo import states


@dataclass
class Pursuit:
    """The pursuit of the active candidate i*, kept at ``/exec/pursuit``.

    Attributes:
        candidate: the candidate these numbers are for (-1: none).
        d_now: planner distance from the agent to the docking point now (inf if none).
        d_best: d_best_t = min over the pursuit of d_now (eq. verified_gate, stall detection).
        ref: the distance the last improvement was measured against (improvement means
            ``d_now < ref - eps_d``).
        since_improve: steps since d_best last improved by ``eps_d``.
        rank_hold: consecutive steps the candidate has been the top viable one.
        started: step the pursuit of this candidate started.

    The verification views of VERIFY (see :func:`view_done`): VERIFY looks at the candidate
    from up to ``views`` viewpoints around it, the docking point first.
        view: the current view (0: the docking point; k >= 1: ``view_xy``).
        view_xy: the current viewpoint ``(x, y)`` for ``view >= 1``; None at the docking point.
        view_started: the step the current view started.
        looked: steps the agent has held at the current viewpoint, facing the candidate.
        bearings: the bearings (rad, from the candidate's centre) of the views so far.
        verify_entered: the ``/exec/entered_step`` of the VERIFY these views belong to
            (-1: none; a new VERIFY starts again from the docking point).
        d_view: planner distance to the current viewpoint (``d_now`` at the docking point).
        blank: looks in a row at the current viewpoint whose frame had (almost) no valid
            depth (:func:`~consistnav_bt.algo.stability.blank_look`): the view is blocked.
    """

    candidate: int = -1
    d_now: float = math.inf
    d_best: float = math.inf
    ref: float = math.inf
    since_improve: int = 0
    rank_hold: int = 0
    started: int = 0
    view: int = 0
    view_xy: tuple[float, float] | None = None
    view_started: int = 0
    looked: int = 0
    bearings: list[float] = field(default_factory=list)
    verify_entered: int = -1
    d_view: float = math.inf
    blank: int = 0

    def restart(self, candidate: int, t: int) -> None:
        """Start tracking ``candidate`` from scratch at step ``t``."""
        self.candidate = candidate
        self.d_now = self.d_best = self.ref = math.inf
        self.since_improve = 0
        self.rank_hold = 0
        self.started = t
        self.begin_views(t, -1, None)

    def begin_views(self, t: int, entered: int, bearing: float | None) -> None:
        """Start the views of a VERIFY entered at step ``entered``: view 0 is the docking
        point, whose bearing from the candidate's centre is ``bearing`` (None: no point)."""
        self.view, self.view_xy, self.view_started, self.looked, self.blank = 0, None, t, 0, 0
        self.bearings = [] if bearing is None else [float(bearing)]
        self.verify_entered = entered
        self.d_view = self.d_now

    def next_view(self, t: int, xy, bearing: float) -> None:
        """Move on to the next viewpoint ``xy`` (bearing ``bearing`` from the centre) at ``t``."""
        self.view += 1
        self.view_xy = (float(xy[0]), float(xy[1]))
        self.view_started, self.looked, self.blank = t, 0, 0
        self.bearings.append(float(bearing))
        self.d_view = math.inf

    def observe(self, d_now: float, eps_d: float) -> bool:
        """Fold one distance sample; True if d_best improved by at least ``eps_d``."""
        self.d_now = d_now
        if d_now < self.d_best:
            self.d_best = d_now
        if d_now < self.ref - eps_d or (math.isinf(self.ref) and math.isfinite(d_now)):
            self.ref = d_now
            self.since_improve = 0
            return True
        self.since_improve += 1
        return False


# -- SEARCH -> SUSPECT -----------------------------------------------------------------

def strong_or_persistent(c_hat: float, m_plus: float, tau_strong: float, m_persist: int) -> bool:
    """SEARCH -> SUSPECT: the top viable candidate is *strong* (``c_hat >= tau_strong``) or
    *persistent* (seen in at least ``m_persist`` frames)."""
    return c_hat >= tau_strong or m_plus >= m_persist


# -- SUSPECT -> APPROACH ---------------------------------------------------------------

def reconfirmed(last_update: int, since_step: int) -> bool:
    """SUSPECT -> APPROACH by re-confirmation: a target observation after ``since_step``
    (the step SUSPECT was entered)."""
    return last_update > since_step


def stable_rank(rank_hold: int, k_rank: int) -> bool:
    """SUSPECT -> APPROACH by stable rank: top of the viable ranking ``k_rank`` steps running."""
    return rank_hold >= k_rank


# -- APPROACH -> VERIFY ----------------------------------------------------------------

def verify_radius(k_app: int, r_v: float, r_extra: float, n_verify: int) -> float:
    """The radius of eq. (approach_to_verify): ``r_v + I[k_app >= N_verify] r_extra``."""
    return r_v + (r_extra if k_app >= n_verify else 0.0)


def approach_to_verify(d: float, k_app: int, r_v: float, r_extra: float, n_verify: int) -> bool:
    """Eq. (approach_to_verify): ``d(p_t, i*) <= r_v + I[k_app >= N_verify] r_extra``.

    ``d`` is the planner distance to the docking point; ``k_app`` the steps spent in APPROACH.
    After ``N_verify`` steps of approach the radius widens by ``r_extra``, so a pursuit that
    cannot get quite close still gets verified.
    """
    return d <= verify_radius(k_app, r_v, r_extra, n_verify)


def progress_saturated(since_improve: int, patience: int) -> bool:
    """APPROACH -> VERIFY when approach progress saturates: d_best has not improved by
    eps_d for ``patience`` steps."""
    return since_improve >= patience


# -- VERIFY -> FINAL_APPROACH ----------------------------------------------------------

@dataclass(frozen=True)
class GateResult:
    """The verdict of eq. (verified_gate): ``passed``, and the names of the failing terms."""

    passed: bool
    failing: tuple[str, ...]

    def __bool__(self) -> bool:
        return self.passed


def verified_gate(h: int, d_best: float, kappa: float, m_plus: float, m_minus: float,
                  eta_bar: float, r_stop: float, tau_conf: float, m_obs: int, tau_itm: float,
                  min_hits: int = 2, window_minus: float | None = None) -> GateResult:
    """Eq. (verified_gate), the bounded semantic-geometric gate::

        h_t >= 2,  d_best_t <= r_stop,  kappa_t >= tau_conf,
        m+ >= M_obs,  m+ > m-,  eta_bar_t >= tau_itm

    ``h``, ``kappa``, ``eta_bar`` are the target hits, maximum score and mean ITM of the
    verification window (:meth:`CandidateMemory.window`); ``d_best`` the best planner
    distance to the docking point; ``m+``/``m-`` the candidate's counts.

    With ``window_minus`` (the look-alike frames of the window), the dominance term is
    taken over the window instead, ``h > window_minus``: target-dominant *from the side
    being looked from*. A detector whose errors persist per view (the same armchair seen
    from the same side is "sofa" every time) makes the episode's frame counts a vote
    weighted by how long each side was looked at: one side seen long mislabelled outvotes
    every other, and no later view can win it back.
    """
    dominant = h > window_minus if window_minus is not None else m_plus > m_minus
    terms = (
        ("hits", h >= min_hits),
        ("d_best", d_best <= r_stop),
        ("kappa", kappa >= tau_conf),
        ("m_obs", m_plus >= m_obs),
        ("dominance", dominant),
        ("itm", eta_bar >= tau_itm),
    )
    failing = tuple(name for name, ok in terms if not ok)
    return GateResult(not failing, failing)


# -- VERIFY from several viewpoints ----------------------------------------------------

def view_done(looked: int, looks: int, view_steps: int, budget: int) -> bool:
    """The current verification view is over: the agent has held at the viewpoint, facing
    the candidate, for ``looks`` steps, or ``budget`` steps have passed since the view
    started (the viewpoint could not be reached, or reached too late).

    A candidate not confirmed from one viewpoint is looked at from the next
    (:func:`another_view`); one not confirmed from any is failed (``verify_timeout``)."""
    return looked >= looks or view_steps >= budget


def view_blocked(blank: int, blank_looks: int) -> bool:
    """The current verification view is blocked: its last ``blank_looks`` looks in a row,
    facing the candidate, showed (almost) no valid depth - the camera is against something
    nearer than the candidate (:func:`~consistnav_bt.algo.stability.blank_look`). No detector
    sees the candidate from there, so the view ends at once like a finished one (the next
    viewpoint, or the verify timeout). ``blank_looks`` 0 turns the check off."""
    return blank_looks > 0 and blank >= blank_looks


def another_view(view: int, views: int, d_best: float, r_stop: float, iota_bar: float = 1.0,
                 tau_itm: float = 0.0) -> bool:
    """VERIFY may move to one more viewpoint: fewer than ``views`` used so far; the docking
    point has been reached (``d_best <= r_stop``) - otherwise the gate's distance term cannot
    hold whatever the agent sees, and more views would only delay the failure; and the
    candidate's ITM history supports it (``iota_bar >= tau_itm``, the gate's own ITM
    threshold) - another side is worth a look for a target the docking point could not see,
    not for a hypothesis whose image-text evidence is already against it: the longer the
    agent looks at one spot, the more one-frame hallucinations pile up there."""
    return view + 1 < views and d_best <= r_stop and iota_bar >= tau_itm


# -- FINAL_APPROACH -> SUCCESS ---------------------------------------------------------

def docked(d_now: float, r_dock: float) -> bool:
    """FINAL_APPROACH -> SUCCESS: the agent is within ``r_dock`` (planner distance) of the
    docking point now."""
    return d_now <= r_dock


# -- the failure loop ------------------------------------------------------------------

def timed_out(step: int, entered_step: int, budget: int) -> bool:
    """A committed state held for ``budget`` steps without leaving it."""
    return step - entered_step >= budget


def recently_verified_close(verified_step: int, step: int, recent_steps: int,
                            d_now: float, r_close: float) -> bool:
    """Failover route 1, "complete docking for a recently verified close candidate": the
    active candidate passed the verified gate within ``recent_steps`` steps and its docking
    point is within ``r_close`` (planner distance)."""
    return verified_step >= 0 and step - verified_step <= recent_steps and d_now <= r_close


def failover_budget_left(used: int, budget: int) -> bool:
    """Failover route 2 needs budget: fewer than ``budget`` candidate switches so far."""
    return used < budget


# -- the last resort -------------------------------------------------------------------
#
# Not in the paper, which does not say what the executive does when the action budget runs
# out with every hypothesis failed: a timeout. Ending without a STOP is a failure whatever
# the agent was doing, so in the last steps the executive goes back to the best hypothesis
# it has been beside and stops there (docs/executive.md, "A third round": the last resort).

def last_resort_mask(has_dock: np.ndarray, visited: np.ndarray, m_plus: np.ndarray,
                     iota_bar: np.ndarray, m_obs: int, tau_itm: float) -> np.ndarray:
    """Candidates the executive may return to at the end of the budget: it has a docking
    point for them and has been beside them (``visited``: within the memory's visit radius
    of the centre, so the way there is known to work - not a candidate whose approach
    stalled), they were seen as the target in at least ``m_obs`` frames, and their ITM
    history is at least ``tau_itm`` (the gate's own ITM term). Failed ones included: that is
    what a last resort is for."""
    return (np.asarray(has_dock, bool) & np.asarray(visited, bool) & (np.asarray(m_plus) >= m_obs)
            & (np.asarray(iota_bar) >= tau_itm))


def best_last_resort(iota_bar: np.ndarray, mask: np.ndarray) -> int:
    """The candidate of highest ITM history among ``mask`` (ties: lowest id), or -1.

    The ITM history ranks them, not the counts: a candidate that failed verification did so
    on its counts or its window (a detector whose errors persist per view labels a true
    target as a look-alike from where VERIFY looks), while the image-text score is the one
    cue that separates target from look-alike on every failed candidate of val
    (docs/executive.md)."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        return -1
    return int(np.argmax(np.where(mask, np.asarray(iota_bar, float), -np.inf)))


def last_resort_choice(mem, m_obs: int, tau_itm: float) -> int:
    """The candidate of a :class:`~consistnav_bt.algo.memory.CandidateMemory` the last
    resort returns to (:func:`last_resort_mask`, :func:`best_last_resort`), or -1."""
    n = len(mem)
    if n == 0:
        return -1
    mask = last_resort_mask(~np.isnan(mem.dock[:, 0]), mem.last_visit >= 0, mem.m_plus,
                            mem.iota_bar, m_obs, tau_itm)
    return best_last_resort(mem.iota_bar, mask)


def return_steps(d_path: float, step_m: float, turn_factor: float, margin: int) -> float:
    """Steps to budget for going back to a docking point ``d_path`` away (planner metres):
    ``margin + turn_factor * d_path / step_m`` (each forward step of ``step_m`` needs about
    ``turn_factor - 1`` turns besides)."""
    return margin + turn_factor * d_path / step_m


def last_resort_due(steps_left: int, d_path: float, step_m: float, turn_factor: float,
                    margin: int) -> bool:
    """The action budget has only the steps left that going back to the docking point takes
    (:func:`return_steps`); never for an unreachable point."""
    return math.isfinite(d_path) and steps_left <= return_steps(d_path, step_m, turn_factor, margin)


def can_return_to(state: str) -> bool:
    """Eq. (failure_update): FAILOVER may only return to Q_return."""
    return state in states.Q_RETURN
