"""Stability-Aware Action Control (SAAC), paper Sec. 3.5: subgoal choice and the four guards.

Pure functions and small state records; the guard leaves of ``behaviours/guards.py`` are
thin over them and run after ``PlanAction``, in the order the YAML file lists them.

* eq. (subgoal): :func:`subgoal_costs`, :func:`choose_subgoal`, :func:`docking_point`; the
  same failed-region penalty on frontiers after a rejection, :func:`frontier_scores`;
  VERIFY's viewpoints round a candidate, :func:`view_point`;
* anti-spin: :class:`SpinBudget` (b_spin, delta_move), :func:`suppress_turn` (B_spin),
  :func:`translation_escape` (the resampled subgoal with a minimum translation margin);
* stall detection: :class:`StallTracker` (the stall counter s_t), :func:`stalled` (K_s, with
  d_best and eps_d tracked by :class:`consistnav_bt.algo.executive.Pursuit`),
  :func:`stall_response` (verification, recovery or failover by strength and proximity);
* bounded recovery: :class:`RecoveryState` (the escape budget B_r), :func:`escape_subgoal`,
  :func:`keep_recovery_subgoal`;
* verified stop: :func:`stop_outside_success`, :func:`turn_toward` (the heading reset).

Angles: theta is counter-clockwise from +x; LEFT turns counter-clockwise (theta grows).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from consistnav_bt.algo import states
from consistnav_bt.task import FORWARD, FORWARD_STEP_M, LEFT, RIGHT, STOP

TURNS = (LEFT, RIGHT)


# -- eq. (subgoal) -------------------------------------------------------------------------

def in_regions(points: np.ndarray, regions, radius: float) -> np.ndarray:
    """Bool mask of ``points`` (K, 2) lying within ``radius`` of any of ``regions`` (R, 2)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if regions is None or len(regions) == 0 or len(pts) == 0:
        return np.zeros(len(pts), dtype=bool)
    reg = np.asarray(regions, dtype=np.float64).reshape(-1, 2)
    diff = pts[:, None, :] - reg[None, :, :]
    return (np.einsum("krd,krd->kr", diff, diff) <= radius * radius).any(axis=1)


def subgoal_costs(points: np.ndarray, mu: np.ndarray, visited, failed, lambda_v: float,
                  lambda_f: float, region_radius: float, agent_d: np.ndarray | None = None,
                  w_agent: float = 0.0) -> np.ndarray:
    """The objective of eq. (subgoal) for each candidate subgoal gamma in ``points``::

        d(gamma, mu) + lambda_v I[gamma in R_t] + lambda_f I[gamma in F_t]  (+ w_agent d(p, gamma))

    ``d(gamma, mu)`` is Euclidean (mu is inside the furniture, so it has no planner
    distance); ``agent_d``, the planner distance from the agent to each gamma, enters with a
    small weight ``w_agent`` as a tie-break towards the near side of the object, and makes an
    unreachable gamma (inf) never chosen.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    cost = np.linalg.norm(pts - np.asarray(mu, dtype=np.float64)[None, :2], axis=1)
    cost = cost + lambda_v * in_regions(pts, visited, region_radius)
    cost = cost + lambda_f * in_regions(pts, failed, region_radius)
    if agent_d is not None:
        ad = np.asarray(agent_d, dtype=np.float64).reshape(-1)
        finite = np.isfinite(ad)
        cost = np.where(finite, cost + w_agent * np.where(finite, ad, 0.0), np.inf)
    return cost


def choose_subgoal(points: np.ndarray, mu: np.ndarray, visited, failed, lambda_v: float,
                   lambda_f: float, region_radius: float, agent_d: np.ndarray | None = None,
                   w_agent: float = 0.0, extra: np.ndarray | None = None) -> int:
    """gamma_t* of eq. (subgoal): the index of the cheapest point, or -1 (none, or all inf).
    ``extra``: a cost per point added to the objective (e.g. :func:`side_penalty`)."""
    if len(points) == 0:
        return -1
    cost = subgoal_costs(points, mu, visited, failed, lambda_v, lambda_f, region_radius,
                         agent_d, w_agent)
    if extra is not None:
        cost = cost + extra
    k = int(np.argmin(cost))
    return k if math.isfinite(cost[k]) else -1


def docking_point(nav, mu: np.ndarray, r_min: float, r_max: float, visited, failed,
                  lambda_v: float, lambda_f: float, region_radius: float,
                  w_agent: float = 0.1, widen: tuple[float, ...] = (1.0, 1.5, 2.0, 3.0),
                  seen_dir: np.ndarray | None = None, lambda_side: float = 0.0):
    """The docking point of a candidate: eq. (subgoal) over ``nav.docking_points``.

    Tries the ring ``r_min..r_max`` around ``mu`` first (ApexNav approaches to 0.5-0.85 m of
    the object), then rings widened by the factors in ``widen`` (a large object's centre can
    be farther than ``r_max`` from any free cell). With ``seen_dir`` (the unit direction the
    candidate was seen from, :meth:`CandidateMemory.seen_from`), a point on the other side
    of ``mu`` costs ``lambda_side`` more (:func:`side_penalty`). Returns ``(x, y)`` or None.
    """
    for factor in widen:
        pts = np.asarray(nav.docking_points(np.asarray(mu, dtype=np.float64), r_min,
                                            r_max * factor)).reshape(-1, 2)
        if len(pts) == 0:
            continue
        agent_d = np.asarray(nav.distances(pts), dtype=np.float64)
        extra = side_penalty(pts, mu, seen_dir, lambda_side) \
            if seen_dir is not None and lambda_side > 0.0 else None
        k = choose_subgoal(pts, mu, visited, failed, lambda_v, lambda_f, region_radius,
                           agent_d, w_agent, extra)
        if k >= 0:
            return pts[k].copy()
    return None


def side_penalty(points: np.ndarray, mu: np.ndarray, seen_dir: np.ndarray, lambda_side: float) -> np.ndarray:
    """``lambda_side`` for each point on the far side of ``mu`` from where the candidate was
    seen (``(p - mu) . seen_dir < 0``), else 0.

    The planner's docking ring round ``mu`` is navigable on both sides of a thin wall: a TV
    against a wall seen from one room has free points in the next room 0.5 m from its
    centre, which see only the wall (on val, ``apartment-0106-e01``: STOP 0.42 m from the TV,
    0.89 m from its nearest view point). A detection is a line of sight, so the side it was
    made from is a side the object can be seen from.
    """
    rel = np.asarray(points, dtype=np.float64).reshape(-1, 2) - np.asarray(mu, dtype=np.float64)[None, :2]
    behind = rel @ np.asarray(seen_dir, dtype=np.float64)[:2] < 0.0
    return lambda_side * behind.astype(np.float64)


# -- SEARCH after a rejection ------------------------------------------------------------

def frontier_scores(values, distances, waypoints, failed, distance_weight: float,
                    lambda_r: float, reject_radius: float) -> np.ndarray:
    """The score of each frontier for SEARCH: somewhere new after a rejection::

        value - distance_weight * distance - lambda_r * I[waypoint within reject_radius of F_t]

    The first two terms are the stack's frontier score (``FrontierSubgoal``: the value map,
    VLFM-style, and the planner distance); the last is eq. (subgoal)'s failed-region penalty
    applied to frontiers. A rejected look-alike leaves the value map high around it (its ITM
    is a look-alike's, higher than a wall's), so without it the next frontier is the one by
    the candidate just rejected, and the agent goes back to the same spot.
    """
    score = np.asarray(values, dtype=np.float64) - distance_weight * np.asarray(distances, dtype=np.float64)
    return score - lambda_r * in_regions(waypoints, failed, reject_radius)


def keep_frontier(waypoints, score, current, pose_xy, keep_radius: float, reach_radius: float,
                  hysteresis: float) -> int:
    """The index of the frontier to pursue: the best-scored one, unless the current one holds.

    The current frontier subgoal ``current`` (None: there is none) is kept while a frontier
    still lies within ``keep_radius`` of it, the agent at ``pose_xy`` is farther than
    ``reach_radius`` from it, and the best frontier beats it by no more than ``hysteresis``:
    without it the agent dithers between two frontiers of nearly equal score, a step
    towards each in turn. Shared by the stack's ``FrontierSubgoal`` and SEARCH's
    ``SearchFrontierSubgoal``.

    >>> import numpy as np
    >>> wps, score = np.array([[0.0, 0.0], [4.0, 0.0]]), np.array([0.50, 0.52])
    >>> keep_frontier(wps, score, None, np.array([2.0, 2.0]), 0.75, 0.5, 0.05)
    1
    >>> keep_frontier(wps, score, np.array([0.1, 0.0]), np.array([2.0, 2.0]), 0.75, 0.5, 0.05)
    0
    """
    score = np.asarray(score, dtype=np.float64)
    best = int(np.argmax(score))
    if current is None:
        return best
    current = np.asarray(current, dtype=np.float64)
    near = np.linalg.norm(np.asarray(waypoints, dtype=np.float64) - current, axis=1)
    k = int(np.argmin(near))
    if near[k] <= keep_radius and np.linalg.norm(np.asarray(pose_xy, dtype=np.float64) - current) > reach_radius \
            and score[best] <= score[k] + hysteresis:
        return k
    return best


# -- verification viewpoints ------------------------------------------------------------

def bearing_from(center, xy) -> float:
    """The bearing (rad, counter-clockwise from +x) of ``xy`` seen from ``center``."""
    return math.atan2(float(xy[1]) - float(center[1]), float(xy[0]) - float(center[0]))


def view_point(nav, mu: np.ndarray, r_min: float, r_max: float, bearings, min_sep: float,
               failed, lambda_f: float, region_radius: float,
               widen: tuple[float, ...] = (1.0, 1.5, 2.0, 3.0), max_path: float = math.inf):
    """The next viewpoint of VERIFY: a free, reachable point ``r_min..r_max`` from ``mu``
    whose bearing from ``mu`` differs from every bearing in ``bearings`` by at least
    ``min_sep`` (rad) - the candidate seen from another side.

    Among those, the nearest to the agent (planner distance), plus ``lambda_f`` for a point
    in a failed region. The ring is widened like the docking ring (a bed's centre is far from
    any free cell). A point whose planner distance from the agent exceeds ``max_path`` is
    not another side of the candidate but the far side of a wall (the ring round a sofa
    against a wall reaches into the next room, a 4-6 m drive away): it is never chosen.
    Returns ``((x, y), bearing)``, or None when no side is left.
    """
    mu = np.asarray(mu, dtype=np.float64)[:2]
    for factor in widen:
        pts = np.asarray(nav.docking_points(mu, r_min, r_max * factor)).reshape(-1, 2)
        if len(pts) == 0:
            continue
        angles = np.arctan2(pts[:, 1] - mu[1], pts[:, 0] - mu[0])
        ok = np.ones(len(pts), dtype=bool)
        for b in bearings:
            ok &= np.abs((angles - b + math.pi) % (2.0 * math.pi) - math.pi) >= min_sep - 1e-9
        if not ok.any():
            continue
        path = np.asarray(nav.distances(pts), dtype=np.float64)
        cost = path + lambda_f * in_regions(pts, failed, region_radius)
        cost = np.where(ok & np.isfinite(cost) & (path <= max_path), cost, np.inf)
        k = int(np.argmin(cost))
        if math.isfinite(cost[k]):
            return pts[k].copy(), float(angles[k])
    return None


def moved_view_point(nav, xy, radius: float = 0.5):
    """A viewpoint that stopped being free or reachable (the map filled in round it as the
    agent drove there), moved to the free, reachable point within ``radius`` of it nearest
    to it; None if there is none. Without the move the distance to the viewpoint turned
    inf, the stall detector saw no progress, and a true target was failed on the way to
    its third view (val's apartment-0111-e00)."""
    xy = np.asarray(xy, dtype=np.float64)[:2]
    pts = np.asarray(nav.docking_points(xy, 0.05, radius)).reshape(-1, 2)
    if len(pts) == 0:
        return None
    return pts[int(np.argmin(np.linalg.norm(pts - xy, axis=1)))].copy()


# -- anti-spin ---------------------------------------------------------------------------

def angle_diff(a: float, b: float) -> float:
    """The signed difference ``a - b`` wrapped to (-pi, pi]."""
    d = (a - b + math.pi) % (2.0 * math.pi) - math.pi
    return math.pi if d == -math.pi else d


def spin_step(b_spin: int, dp: float, dtheta: float, delta_move: float) -> int:
    """One update of the spin budget b_spin (Sec. 3.5, anti-spin control).

    Grows by one when ``dtheta > 0`` but ``dp < delta_move`` (a pure turn), resets to 0
    after a translation of at least ``delta_move``, and is unchanged otherwise (a blocked
    FORWARD moves neither).
    """
    if dp >= delta_move:
        return 0
    if dtheta > 1e-6:
        return b_spin + 1
    return b_spin


@dataclass
class SpinBudget:
    """Anti-spin state at ``/guard/spin``: b_spin and the pose it was last updated from.

    ``exempt`` says that the action emitted last step was a turn that is *not* spinning - a
    turn facing the candidate at a verification viewpoint, bounded by VERIFY's own budget
    of looks - so the motion it made neither grows nor resets b_spin.
    """

    b_spin: int = 0
    prev: np.ndarray | None = None
    suppressed: int = 0
    exempt: bool = False

    def update(self, pose: np.ndarray, delta_move: float) -> int:
        """Fold the motion from the previous pose to ``pose``; returns b_spin."""
        pose = np.asarray(pose, dtype=np.float64)
        if self.prev is not None:
            dp = float(math.hypot(pose[0] - self.prev[0], pose[1] - self.prev[1]))
            dtheta = abs(angle_diff(float(pose[2]), float(self.prev[2])))
            if not (self.exempt and dp < delta_move):
                self.b_spin = spin_step(self.b_spin, dp, dtheta, delta_move)
        self.prev = pose.copy()
        return self.b_spin


def suppress_turn(b_spin: int, action: str | None, b_max: int) -> bool:
    """True if ``action`` is a pure turn that the spin budget forbids (``b_spin >= B_spin``)."""
    return action in TURNS and b_spin >= b_max


def translation_escape(pose: np.ndarray, nav, margin: float, n_dirs: int = 12):
    """The resampled subgoal of anti-spin control: a translation of at least ``margin``.

    Looks at points ``margin`` away in ``n_dirs`` directions, nearest to the heading first,
    and takes the first whose path start (one FORWARD step) and end are free. Returns
    ``(action, subgoal)``: FORWARD if that direction is straight ahead, else the turn towards
    it; ``(None, None)`` if no direction is free.
    """
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    step = 2.0 * math.pi / n_dirs
    offsets = sorted((k * step for k in range(-(n_dirs // 2) + 1, n_dirs // 2 + 1)), key=abs)
    for off in offsets:
        a = th + off
        c, s = math.cos(a), math.sin(a)
        first = np.array([x + FORWARD_STEP_M * c, y + FORWARD_STEP_M * s])
        goal = np.array([x + margin * c, y + margin * s])
        if nav.is_free(first) and nav.is_free(goal):
            if abs(off) < 1e-9:
                return FORWARD, goal
            return (LEFT if off > 0 else RIGHT), goal
    return None, None


# -- stall detection -----------------------------------------------------------------------

@dataclass
class StallTracker:
    """Stall-detection state at ``/guard/stall``: the stall counter s_t.

    Two counts, both restarted when the candidate or the state changes: ``no_move``, the
    consecutive steps with ``dp < delta_move`` (physical progress), and ``no_improve``, the
    steps since the planner distance to the docking point last fell by ``eps_d`` below the
    best so far (semantic progress; d_best of Sec. 3.5).
    """

    no_move: int = 0
    no_improve: int = 0
    ref: float = math.inf
    prev: np.ndarray | None = None
    candidate: int = -1
    state: str = ""
    triggers: int = 0

    def restart(self) -> None:
        self.no_move = 0
        self.no_improve = 0
        self.ref = math.inf

    def update(self, pose: np.ndarray, d_now: float, delta_move: float, eps_d: float,
               candidate: int, state: str) -> tuple[int, int]:
        """Fold one step; returns ``(no_move, no_improve)``."""
        pose = np.asarray(pose, dtype=np.float64)
        if candidate != self.candidate or state != self.state:
            self.restart()
            self.candidate, self.state = candidate, state
        elif self.prev is not None:
            dp = float(math.hypot(pose[0] - self.prev[0], pose[1] - self.prev[1]))
            self.no_move = self.no_move + 1 if dp < delta_move else 0
        if d_now < self.ref - eps_d or (math.isinf(self.ref) and math.isfinite(d_now)):
            self.ref = d_now
            self.no_improve = 0
        else:
            self.no_improve += 1
        self.prev = pose.copy()
        return self.no_move, self.no_improve


def stalled(no_move: int, no_improve: int, k_s: int) -> bool:
    """Stall (Sec. 3.5): ``dp < delta_move`` for K_s steps, or d_best not improved by eps_d
    for K_s steps."""
    return no_move >= k_s or no_improve >= k_s


def log_event(events: list, step: int, guard: str, event: str, **detail) -> None:
    """Append one guard intervention to the ``/guard/events`` log."""
    events.append({"step": int(step), "guard": guard, "event": event, **detail})


def stall_response(state: str, d_now: float, close_radius: float, strong: bool,
                   recovery_available: bool) -> str:
    """What a stall triggers, "according to candidate strength and proximity".

    * ``"verify"``: stalled in APPROACH close to the candidate (within ``close_radius``):
      verify it from here;
    * ``"recovery"``: a strong candidate that is not close: try a bounded escape;
    * ``"failover"``: a weak candidate, or no recovery left: give the commitment up.
    """
    if state == states.APPROACH and d_now <= close_radius:
        return "verify"
    if strong and recovery_available:
        return "recovery"
    return "failover"


# -- bounded recovery ----------------------------------------------------------------------

@dataclass
class RecoveryState:
    """Bounded-recovery state at ``/guard/recovery``.

    Attributes:
        active: an escape is under way.
        started: step it started.
        subgoal: the escape subgoal.
        candidate: the candidate whose pursuit stalled.
        start_best: d_best when it started (progress = improving on it by eps_d).
        requested: a guard asked for a recovery this step (StallDetector, VerifiedStop).
        count: recoveries started for ``candidate``.
        used: steps spent in the current escape.
    """

    active: bool = False
    started: int = -1
    subgoal: np.ndarray | None = None
    candidate: int = -1
    start_best: float = math.inf
    requested: str = ""
    count: int = 0
    used: int = 0
    episodes: list = field(default_factory=list)

    def start(self, step: int, subgoal: np.ndarray | None, candidate: int, d_best: float) -> None:
        if candidate != self.candidate:
            self.count = 0
        self.active = True
        self.started = step
        self.subgoal = subgoal
        self.candidate = candidate
        self.start_best = d_best
        self.count += 1
        self.used = 0
        self.requested = ""

    def finish(self, outcome: str, step: int) -> None:
        self.episodes.append({"start": self.started, "end": step, "steps": self.used,
                              "outcome": outcome, "candidate": self.candidate})
        self.active = False
        self.subgoal = None


def escape_subgoal(pose: np.ndarray, nav, failed, radius: float, region_radius: float,
                   n_dirs: int = 12) -> np.ndarray | None:
    """An escape subgoal for bounded recovery: a free, reachable point ``radius`` away.

    Prefers directions away from the heading the agent was stuck along (cost
    ``cos(angle off heading)``), and avoids failed regions F_t (cost +2). None if nothing
    around is free and reachable.
    """
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    angles = th + np.arange(n_dirs) * (2.0 * math.pi / n_dirs)
    pts = np.stack([x + radius * np.cos(angles), y + radius * np.sin(angles)], axis=1)
    free = np.array([bool(nav.is_free(p)) for p in pts])
    if not free.any():
        return None
    dist = np.asarray(nav.distances(pts), dtype=np.float64)
    cost = np.cos(angles - th) + 2.0 * in_regions(pts, failed, region_radius)
    cost = np.where(free & np.isfinite(dist), cost, np.inf)
    k = int(np.argmin(cost))
    return pts[k].copy() if math.isfinite(cost[k]) else None


def keep_recovery_subgoal(held: dict, pose, step: int, nav, reach_radius: float, hold_steps: int) -> bool:
    """Whether a held recovery subgoal is kept (``RecoverySubgoal``; ``held``: ``xy``, the
    step it was chosen ``since`` and the last ``step`` it was written): only if it was
    written on the previous step, is younger than ``hold_steps``, is not reached (farther
    than ``reach_radius``) and is still free and reachable. Chosen afresh every step, an
    escape "away from the heading" is always straight behind the agent, which then turns on
    the spot."""
    if held.get("step") != step - 1 or step - held.get("since", step) >= hold_steps:
        return False
    xy = np.asarray(held["xy"], dtype=float)
    if math.hypot(xy[0] - float(pose[0]), xy[1] - float(pose[1])) <= reach_radius:
        return False
    return bool(nav.is_free(xy)) and math.isfinite(float(nav.distance(xy)))


# -- verified stop -------------------------------------------------------------------------

def stop_outside_success(action: str | None, state: str) -> bool:
    """The verified stop check: a STOP proposed in any state but SUCCESS must be intercepted."""
    return action == STOP and state != states.SUCCESS


def heading_error(pose: np.ndarray, xy: np.ndarray) -> float:
    """Signed angle from the agent's heading to ``xy`` (positive: ``xy`` is to the left)."""
    bearing = math.atan2(float(xy[1]) - float(pose[1]), float(xy[0]) - float(pose[0]))
    return angle_diff(bearing, float(pose[2]))


def facing(pose: np.ndarray, xy: np.ndarray, tolerance_deg: float) -> bool:
    """True if ``xy`` lies within ``tolerance_deg`` of the agent's heading."""
    return abs(math.degrees(heading_error(pose, xy))) <= tolerance_deg


def blank_look(depth, camera, min_valid: float) -> bool:
    """A look that shows nothing: less than ``min_valid`` of the frame has valid depth.

    The camera's depth is valid from ``camera.depth_min`` to ``depth_max`` (0.5-5 m); a
    detector measures an object's distance from its valid pixels and reports nothing without
    them. Over open floor the lower third of any frame is valid floor (1.4-5 m away), so a
    frame almost without valid depth is the camera against a surface nearer than 0.5 m: at
    a VERIFY viewpoint facing the candidate, a wall between the two (the viewpoint ring round
    a sofa against a wall reaches past the wall's end into the next room, a short drive
    through the door: test2's ``apartment-3069-e00`` spent its second view's 8 looks facing
    a wall 0.3 m away, 0-7% of each frame valid). The whole frame, not the columns where mu
    appears: on val those columns were blank in 4 views of true targets, and in 2 of them
    the target was in the image and detected beside the blank band (a large object's near
    part under 0.5 m). No look of val's was blank over the whole frame.

    >>> import numpy as np
    >>> from consistnav_bt.interfaces import CameraSpec
    >>> blank_look(np.full((24, 32), 0.3, np.float32), CameraSpec(width=32, height=24), 0.1)
    True
    >>> blank_look(np.full((24, 32), 1.2, np.float32), CameraSpec(width=32, height=24), 0.1)
    False
    """
    d = np.asarray(depth)
    if d.size == 0:
        return False
    with np.errstate(invalid="ignore"):
        valid = np.count_nonzero((d >= camera.depth_min) & (d <= camera.depth_max))   # NaN: False
    return bool(valid < min_valid * d.size)


def turn_toward(pose: np.ndarray, xy: np.ndarray) -> str:
    """The heading-reset turn: LEFT if ``xy`` is to the left of the heading, else RIGHT."""
    return LEFT if heading_error(pose, xy) > 0 else RIGHT
