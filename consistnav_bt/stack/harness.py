"""The world-free harness: a scripted world and stack that drive a compiled tree.

The executive is a function of what the stack tells it: detections with world positions and
scores, the pose, planner distances, what the planner proposes, whether a FORWARD moved.
The harness scripts exactly those, so a tree can be tested - scenario by scenario, or over
random streams - without the simulator. One :class:`Harness` implements both protocols:

- :class:`consistnav_bt.interfaces.World` (``camera``, ``reset``, ``step``): a point agent
  with Habitat's actions (FORWARD 0.25 m, LEFT/RIGHT 30 degrees, LEFT counter-clockwise),
  blocked by ``walls`` (known to the planner) and ``hidden`` obstacles (not known: the
  planner thinks the way is free, which is how a blocked approach looks);
- :class:`consistnav_bt.interfaces.NavStack`: ``perceive`` returns this step's scripted
  detections, ``nav`` a :class:`EuclideanNav` (Euclidean planner distances; a point inside
  a wall is not free and is at distance inf), ``frontiers`` the scripted frontier waypoints
  not yet explored, ``plan_action`` a straight-line planner (turn when the heading error
  exceeds 15 degrees, else FORWARD) unless the script's ``planner`` overrides it.

Detections come from :class:`ScriptedObject` s (seen within ``detect_range``, with
probability ``p_detect`` per step - a flickering target - optionally only in a window of
steps, optionally with another label when the agent is close - a look-alike that verification
exposes) and from ``Script.detections`` (explicit per-step detections - a single-frame false
positive). Everything random draws from one seeded generator: same script, same run.

The depth image is the simplest one that tells walls apart: every pixel is one valid far
reading (just inside the camera's range, so nothing stands in front of anything) unless a
wall or hidden obstacle lies less than the camera's minimum range (0.5 m) straight ahead;
then every pixel is invalid (NaN), as a real depth camera against a wall is.

Example (the trees' leaf names are the real ones; the harness is only the world)::

    from consistnav_bt.stack.harness import Harness, Script, ScriptedObject
    from consistnav_bt.tree import compile_file
    h = Harness(Script(target="chair", objects=[ScriptedObject((3.0, 0.0), "chair")],
                       frontiers=[(6.0, 0.0)]))
    result = h.run(compile_file("trees/consistnav.yaml"))
    result.final_state          # 'SUCCESS'
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from consistnav_bt.engine.loop import LoopResult, run_episode
from consistnav_bt.interfaces import CameraSpec, Detection, Frontier, Observation
from consistnav_bt.task import (ACTIONS, AGENT_RADIUS_M, FORWARD, FORWARD_STEP_M, LEFT, RIGHT, STOP,
                                TURN_ANGLE_RAD)

Rect = tuple[float, float, float, float]


@dataclass
class ScriptedObject:
    """An object of the scripted world that the scripted detector reports.

    Attributes:
        position: the object's centre ``(x, y)`` (what a detection projects to).
        category: the label the detector gives it.
        score: detector score of its detections.
        itm: ITM score of its detections.
        p_detect: probability of a detection on a step it is in range (flicker: < 1).
        detect_range: detected only within this distance of the agent (m).
        steps: ``(first, end)``: detected only on steps ``first <= t < end`` (None: always).
        near_category: if set, the label it gets when the agent is within ``near_range`` -
            a look-alike that looks like the target from afar and is recognised up close.
        near_range: see ``near_category``.
        near_score, near_itm: score and ITM of the close-range detections (default: same).
        noise: standard deviation of the projected position (m).
        fov_only: detected only inside the camera's horizontal field of view.
        min_range: not detected nearer than this (m): the depth camera's 0.5 m minimum,
            which hides a small object from an agent right beside it (default 0: always).
    """

    position: tuple[float, float]
    category: str
    score: float = 0.8
    itm: float = 0.4
    p_detect: float = 1.0
    detect_range: float = 5.0
    steps: tuple[int, int] | None = None
    near_category: str | None = None
    near_range: float = 1.5
    near_score: float | None = None
    near_itm: float | None = None
    noise: float = 0.0
    fov_only: bool = False
    min_range: float = 0.0


@dataclass
class Script:
    """Everything a harness episode is made of.

    Attributes:
        target: the target category.
        start: the start pose ``(x, y, theta)``.
        objects: :class:`ScriptedObject` s.
        detections: ``{step: [(category, (x, y), score, itm), ...]}`` extra detections,
            exactly on that step (e.g. a single-frame false positive).
        frontiers: frontier waypoints; one counts as explored once the agent has been within
            ``explore_radius`` of it.
        walls: rectangles ``(x0, y0, x1, y1)`` that block motion and that the planner knows.
        hidden: rectangles that block motion but that the planner does not know.
        planner: ``planner(step, pose, goal) -> action or None``; a non-None answer replaces
            the straight-line planner's (it may even be STOP: a faulty planner, to test the
            verified stop check).
        max_steps: the step budget.
        seed: seed of the detector's randomness.
    """

    target: str = "chair"
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    objects: list[ScriptedObject] = field(default_factory=list)
    detections: dict[int, list[tuple]] = field(default_factory=dict)
    frontiers: list[tuple[float, float]] = field(default_factory=list)
    walls: list[Rect] = field(default_factory=list)
    hidden: list[Rect] = field(default_factory=list)
    planner: Callable[[int, np.ndarray, np.ndarray | None], str | None] | None = None
    explore_radius: float = 0.75
    bounds: Rect = (-50.0, -50.0, 50.0, 50.0)
    max_steps: int = 300
    seed: int = 0


def _inside(xy, rects: Sequence[Rect], pad: float) -> bool:
    x, y = float(xy[0]), float(xy[1])
    for x0, y0, x1, y1 in rects:
        if x0 - pad <= x <= x1 + pad and y0 - pad <= y <= y1 + pad:
            return True
    return False


_RING = np.arange(16) * (2.0 * math.pi / 16)


class EuclideanNav:
    """The harness's :class:`~consistnav_bt.interfaces.NavQuery`: Euclidean distances.

    A point inside a known wall (inflated by the agent radius) or outside the bounds is not
    free, and its distance is inf; hidden obstacles are invisible here (by design).
    """

    def __init__(self, agent_xy: np.ndarray, walls: Sequence[Rect], bounds: Rect):
        self._xy = np.asarray(agent_xy, dtype=np.float64)[:2].copy()
        self._walls = list(walls)
        self._bounds = bounds

    def agent_xy(self) -> np.ndarray:
        return self._xy.copy()

    def is_free(self, xy) -> bool:
        x0, y0, x1, y1 = self._bounds
        if not (x0 <= float(xy[0]) <= x1 and y0 <= float(xy[1]) <= y1):
            return False
        return not _inside(xy, self._walls, AGENT_RADIUS_M)

    def distance(self, goal_xy) -> float:
        if goal_xy is None or not self.is_free(goal_xy):
            return math.inf
        return float(math.hypot(float(goal_xy[0]) - self._xy[0], float(goal_xy[1]) - self._xy[1]))

    def free_mask(self, pts: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`is_free` for points ``(K, 2)``."""
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        x, y = pts[:, 0], pts[:, 1]
        bx0, by0, bx1, by1 = self._bounds
        ok = (x >= bx0) & (x <= bx1) & (y >= by0) & (y <= by1)
        pad = AGENT_RADIUS_M
        for x0, y0, x1, y1 in self._walls:
            ok &= ~((x >= x0 - pad) & (x <= x1 + pad) & (y >= y0 - pad) & (y <= y1 + pad))
        return ok

    def distances(self, goals_xy) -> np.ndarray:
        pts = np.asarray(goals_xy, dtype=np.float64).reshape(-1, 2)
        d = np.linalg.norm(pts - self._xy[None, :], axis=1)
        return np.where(self.free_mask(pts), d, np.inf)

    def docking_points(self, center_xy, r_min: float, r_max: float) -> np.ndarray:
        c = np.asarray(center_xy, dtype=np.float64)[:2]
        radii = np.unique(np.linspace(r_min, r_max, 3))
        rr, aa = np.meshgrid(radii, _RING, indexing="ij")
        pts = np.stack([c[0] + (rr * np.cos(aa)).ravel(), c[1] + (rr * np.sin(aa)).ravel()], axis=1)
        pts = pts[self.free_mask(pts)]
        if len(pts) == 0:
            return np.zeros((0, 2))
        order = np.argsort(np.linalg.norm(pts - self._xy[None, :], axis=1), kind="stable")
        return pts[order]


class Harness:
    """A scripted world and stack in one object (see the module docstring).

    Attributes after a run: ``poses`` (every pose), ``actions``, ``collisions`` (steps whose
    FORWARD was blocked), ``emitted`` (the detections of every step).
    """

    camera = CameraSpec(width=4, height=3)

    def __init__(self, script: Script):
        self.script = script
        self.rng = np.random.default_rng(script.seed)
        self.pose = np.asarray(script.start, dtype=np.float64).copy()
        self.step_index = 0
        self.collided = False
        self._explored = [False] * len(script.frontiers)
        self._detections: list[Detection] = []
        self.poses: list[np.ndarray] = []
        self.actions: list[str] = []
        self.collisions: list[int] = []
        self.emitted: list[list[Detection]] = []
        self._nav: EuclideanNav | None = None
        self._nav_key: tuple | None = None

    # -- World ----------------------------------------------------------------------------
    def reset(self) -> Observation:
        self.rng = np.random.default_rng(self.script.seed)
        self.pose = np.asarray(self.script.start, dtype=np.float64).copy()
        self.step_index = 0
        self.collided = False
        self._explored = [False] * len(self.script.frontiers)
        self.poses, self.actions, self.collisions, self.emitted = [], [], [], []
        return self._observe()

    def step(self, action: str) -> Observation:
        if action not in ACTIONS:
            raise ValueError(f"unknown action {action!r}")
        self.actions.append(action)
        self.collided = False
        x, y, th = self.pose
        if action == FORWARD:
            nxt = np.array([x + FORWARD_STEP_M * math.cos(th), y + FORWARD_STEP_M * math.sin(th)])
            if self._blocked(nxt):
                self.collided = True
                self.collisions.append(self.step_index)
            else:
                self.pose[:2] = nxt
        elif action == LEFT:
            self.pose[2] = _wrap(th + TURN_ANGLE_RAD)
        elif action == RIGHT:
            self.pose[2] = _wrap(th - TURN_ANGLE_RAD)
        self.step_index += 1
        return self._observe()

    def _blocked(self, xy) -> bool:
        s = self.script
        x0, y0, x1, y1 = s.bounds
        if not (x0 <= xy[0] <= x1 and y0 <= xy[1] <= y1):
            return True
        return _inside(xy, s.walls, AGENT_RADIUS_M) or _inside(xy, s.hidden, AGENT_RADIUS_M)

    def _observe(self) -> Observation:
        self.poses.append(self.pose.copy())
        self._detections = self._detect()
        self.emitted.append(self._detections)
        h, w = self.camera.height, self.camera.width
        depth = np.full((h, w), self._depth_ahead(), np.float32)
        return Observation(rgb=np.zeros((h, w, 3), np.uint8), depth=depth,
                           seg=np.full((h, w), -1, np.int32), pose=self.pose.copy(),
                           step=self.step_index, collided=self.collided)

    def _depth_ahead(self) -> float:
        """The harness's one depth reading: NaN with a wall nearer than ``depth_min`` straight
        ahead (the camera against it), else a valid reading just inside ``depth_max``."""
        cam, s = self.camera, self.script
        x, y, th = self.pose
        c, si = math.cos(th), math.sin(th)
        for k in range(1, 11):
            d = cam.depth_min * k / 10.0
            p = (x + d * c, y + d * si)
            if _inside(p, s.walls, 0.0) or _inside(p, s.hidden, 0.0):
                return float("nan")
        return 0.99 * cam.depth_max

    def _detect(self) -> list[Detection]:
        out: list[Detection] = []
        t = self.step_index
        p = self.pose
        half_fov = math.radians(self.camera.hfov_deg) / 2.0
        for k, obj in enumerate(self.script.objects):
            draw = self.rng.random()           # one draw per object per step: reproducible
            noise = self.rng.normal(0.0, 1.0, 2)
            if obj.steps is not None and not obj.steps[0] <= t < obj.steps[1]:
                continue
            dx, dy = obj.position[0] - p[0], obj.position[1] - p[1]
            dist = math.hypot(dx, dy)
            if dist > obj.detect_range or dist < obj.min_range or draw >= obj.p_detect:
                continue
            if obj.fov_only and abs(_wrap(math.atan2(dy, dx) - p[2])) > half_fov:
                continue
            near = obj.near_category is not None and dist <= obj.near_range
            cat = obj.near_category if near else obj.category
            score = obj.near_score if near and obj.near_score is not None else obj.score
            itm = obj.near_itm if near and obj.near_itm is not None else obj.itm
            pos = np.asarray(obj.position, dtype=np.float64) + obj.noise * noise
            out.append(Detection(category=cat, score=float(score), box=(0, 0, 1, 1), itm=float(itm),
                                 position=pos, distance=dist, instance_id=k))
        for cat, xy, score, itm in self.script.detections.get(t, ()):
            pos = np.asarray(xy, dtype=np.float64)
            out.append(Detection(category=cat, score=float(score), box=(0, 0, 1, 1), itm=float(itm),
                                 position=pos, distance=float(np.hypot(*(pos - p[:2]))),
                                 instance_id=-1))
        return out

    # -- NavStack -------------------------------------------------------------------------
    def perceive(self, obs: Observation, target: str) -> list[Detection]:
        return list(self._detections)

    def update_maps(self, obs: Observation, detections: list[Detection], target: str) -> None:
        for k, wp in enumerate(self.script.frontiers):
            if not self._explored[k] and math.hypot(wp[0] - self.pose[0], wp[1] - self.pose[1]) \
                    <= self.script.explore_radius:
                self._explored[k] = True

    def nav(self) -> EuclideanNav:
        key = (self.step_index, float(self.pose[0]), float(self.pose[1]))
        if self._nav_key != key:
            self._nav = EuclideanNav(self.pose[:2], self.script.walls, self.script.bounds)
            self._nav_key = key
        return self._nav

    def frontiers(self) -> list[Frontier]:
        nav = self.nav()
        out = []
        for k, wp in enumerate(self.script.frontiers):
            if not self._explored[k]:
                w = np.asarray(wp, dtype=np.float64)
                out.append(Frontier(waypoint=w, size=20, value=0.5, distance=nav.distance(w)))
        return out

    def plan_action(self, goal_xy) -> tuple[str, np.ndarray | None]:
        goal = None if goal_xy is None else np.asarray(goal_xy, dtype=np.float64)
        if self.script.planner is not None:
            forced = self.script.planner(self.step_index, self.pose.copy(), goal)
            if forced is not None:
                return forced, None if goal is None else np.stack([self.pose[:2], goal])
        if goal is None or not math.isfinite(self.nav().distance(goal)):
            return LEFT, None
        return straight_line_action(self.pose, goal), np.stack([self.pose[:2].copy(), goal])

    # -- running ----------------------------------------------------------------------------
    def run(self, compiled, max_steps: int | None = None, on_tick=None) -> LoopResult:
        """Run one episode of a compiled tree (a ``CompiledTree`` or a py_trees tree)."""
        tree = getattr(compiled, "tree", compiled)
        if not getattr(tree, "_consistnav_setup", False):
            tree.setup()
            tree._consistnav_setup = True
        return run_episode(tree, self, self, self.script.target,
                           max_steps=max_steps or self.script.max_steps, on_tick=on_tick)


def crowded_script(n: int = 200, seed: int = 0) -> Script:
    """A script whose memory holds about ``n`` candidates for the whole episode.

    ``n`` chair-like objects seen once at step 0 (each founds a candidate), 10 weak,
    flickering chairs (ITM 0.2, above the executive's commit threshold of 0.12, so it
    commits to them; score 0.25, below the verified gate's tau_conf of 0.30, so VERIFY never
    confirms them and the episode does not end in SUCCESS) and 10 sofas
    detected all episode long (so the memory keeps changing),
    and two far frontiers: the agent pursues, verifies and fails over candidates for the
    whole run. The tick benchmarks and the tick-budget test use it (issue: one tick of
    ``trees/consistnav.yaml`` with 200 candidates at most 1 ms).
    """
    rng = np.random.default_rng(seed)
    objs = [ScriptedObject(tuple(rng.uniform(-20, 20, 2)), "chair", score=0.6, detect_range=80,
                           steps=(0, 1)) for _ in range(n)]
    objs += [ScriptedObject(tuple(rng.uniform(-20, 20, 2)), "chair", score=0.25, itm=0.2,
                            p_detect=0.2, detect_range=80) for _ in range(10)]
    objs += [ScriptedObject(tuple(rng.uniform(-20, 20, 2)), "sofa", p_detect=0.2, detect_range=80)
             for _ in range(10)]
    return Script(target="chair", objects=objs, frontiers=[(30.0, 0.0), (-30.0, 0.0)], seed=1)


def straight_line_action(pose: np.ndarray, goal: np.ndarray, tolerance_deg: float = 15.0) -> str:
    """The harness planner: turn towards ``goal`` if the heading error exceeds the tolerance,
    else FORWARD (PlanAction's rule of the real stack, without obstacles)."""
    err = _wrap(math.atan2(goal[1] - pose[1], goal[0] - pose[0]) - pose[2])
    if abs(math.degrees(err)) > tolerance_deg:
        return LEFT if err > 0 else RIGHT
    return FORWARD


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


__all__ = ["EuclideanNav", "Harness", "Script", "ScriptedObject", "straight_line_action", "STOP"]
