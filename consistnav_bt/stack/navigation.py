"""The pybullet navigation stack: detector, projection, maps, frontiers and planner as one NavStack.

:class:`NavigationStack` implements :class:`consistnav_bt.interfaces.NavStack` (the paper's
"same stack" under every tree). One instance serves one episode; build it with
:meth:`NavigationStack.for_world` (simulated detector over the world's instance table) or
give it any :class:`~consistnav_bt.interfaces.Detector`.

A step, as the stack's leaves call it:

``perceive(obs, target)``
    sanitises the frame (non-finite and out-of-range depth become NaN), runs the detector
    (an exception is caught, counted and gives no detections), and projects every detection
    to the world from its mask and depth (its ``position`` and ``distance``; None if it has
    too few valid depth pixels).
``update_maps(obs, detections, target)``
    folds the depth into the occupancy/explored grids (incremental, only the frame's
    footprint), marks the cell ahead blocked after a FORWARD that did not move
    (``obs.collided``), fuses the frame's ITM-like score into the value map, and tells the
    planner which window changed.
``nav()``, ``frontiers()``, ``plan_action(goal)``
    planner distance queries from the agent, the frontiers with values and distances,
    and the next discrete action with its path (never STOP; unreachable: turn LEFT in place).

Bad input never raises: an empty or wrongly shaped frame, a frame with no valid depth,
non-finite depth values and detector exceptions are counted in :attr:`NavigationStack.stats`
(``frames``, ``empty_frames``, ``no_depth_frames``, ``nonfinite_depth_frames``,
``nonfinite_depth_pixels``, ``detector_errors``, ``unprojected_detections``,
``collisions_marked``, ``replans``), and the last detector error message is kept in
:attr:`NavigationStack.last_error`.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from consistnav_bt.interfaces import CameraSpec, Detection, Detector, Frontier, Observation
from consistnav_bt.stack.mapping.frontiers import frontiers_in_window
from consistnav_bt.stack.mapping.occupancy import OccupancyMap
from consistnav_bt.stack.mapping.value_map import ValueMap
from consistnav_bt.stack.perception.noise import NoiseModel
from consistnav_bt.stack.perception.projection import project_mask
from consistnav_bt.stack.perception.simulated import SimulatedDetector
from consistnav_bt.stack.planning.actions import blocked_cells_ahead, follow_path
from consistnav_bt.stack.planning.geodesic import GeodesicNav, GeodesicPlanner
from consistnav_bt.task import AGENT_RADIUS_M, LEFT

#: The stack's mapping and planning params and their defaults (documented in docs/stack.md).
DEFAULTS: dict[str, Any] = {
    "resolution": 0.05,
    "map_size_m": 40.0,
    "band_min": 0.12,
    "band_max": 1.7,
    "agent_radius": AGENT_RADIUS_M,
    "clearance_m": 0.07,
    "plan_factor": 2,
    "plan_margin_m": 0.75,
    "frontier_min_size": 8,
    "lookahead_m": 0.35,
    "turn_threshold_deg": 15.0,
}


class NavigationStack:
    """The fixed perception-mapping-planning stack (module docstring).

    Args:
        detector: any :class:`Detector`; its optional ``last_frame_itm`` feeds the value map
            (else the best ITM among this frame's detections of the target, else 0).
        camera: the RGB-D camera's intrinsics and range.
        **params: overrides of :data:`DEFAULTS` (unknown names raise ``ValueError``).
    """

    def __init__(self, detector: Detector, camera: CameraSpec | None = None, **params: Any):
        unknown = set(params) - set(DEFAULTS)
        if unknown:
            raise ValueError(f"NavigationStack: unknown param(s) {', '.join(sorted(unknown))}; "
                             f"known: {', '.join(DEFAULTS)}")
        self.params = {**DEFAULTS, **params}
        p = self.params
        self.detector = detector
        self.camera = camera or CameraSpec()
        f = int(p["plan_factor"])
        n = int(round(p["map_size_m"] / p["resolution"]))
        n += (-n) % f
        self.occupancy = OccupancyMap(resolution=p["resolution"], size_m=n * p["resolution"],
                                      band_min=p["band_min"], band_max=p["band_max"])
        self.values = ValueMap(self.occupancy.shape, self.camera.hfov_deg)
        self.planner = GeodesicPlanner(self.occupancy, agent_radius=p["agent_radius"], factor=f,
                                       margin_m=p["plan_margin_m"], clearance_m=p["clearance_m"])
        self.pose = np.zeros(3)
        self.stats: dict[str, int] = {k: 0 for k in (
            "frames", "empty_frames", "no_depth_frames", "nonfinite_depth_frames",
            "nonfinite_depth_pixels", "detector_errors", "unprojected_detections",
            "collisions_marked")}
        self.last_error: str | None = None
        self._frontiers: list[Frontier] | None = None
        self._frontier_key: tuple | None = None
        self._frame_value: float = 0.0
        self._have_frame = False
        self._clean: tuple[Any, np.ndarray | None] | None = None
        self._buffers: tuple | None = None
        self._flip = 0

    @classmethod
    def for_world(cls, world: Any, noise: NoiseModel | Mapping[str, Any] | None = None,
                  seed: int = 0, **params: Any) -> "NavigationStack":
        """A stack with a :class:`SimulatedDetector` over ``world.instances`` and ``world.camera``.

        ``noise`` is a :class:`NoiseModel` or a suite's ``perception:`` mapping; with
        ``detector: learned`` the stack gets the shipped :class:`LearnedDetector` instead
        (docs/perception.md). The simulated detector also gets the world's
        :class:`~consistnav_bt.stack.perception.consistent.SceneLayout` (instance centres,
        rooms, doors), which its view-consistent errors need (docs/stack.md, "Perception").
        """
        if not isinstance(noise, NoiseModel):
            noise = NoiseModel.from_mapping(noise)
        if noise.detector == "learned":
            from consistnav_bt.stack.perception.learned.detector import LearnedDetector

            return cls(LearnedDetector(), world.camera, **params)
        table = {int(i): o.category for i, o in world.instances.items()}
        from consistnav_bt.stack.perception.consistent import SceneLayout

        layout = SceneLayout.of_world(world)
        return cls(SimulatedDetector(table, noise, seed=seed, layout=layout), world.camera, **params)

    @property
    def replans(self) -> int:
        return self.planner.replans

    # -- bad input ------------------------------------------------------------------------
    def _sanitise(self, obs: Observation) -> np.ndarray | None:
        """The frame's depth with every invalid value as NaN, or None for an unusable frame.

        Written into one of two buffers allocated once per camera (alternating, so the
        previous step's sanitised depth stays intact for one more step); no array of the
        frame's size is allocated per step.
        """
        cam = self.camera
        depth = np.asarray(obs.depth) if obs.depth is not None else np.zeros((0, 0))
        if depth.ndim != 2 or depth.shape != (cam.height, cam.width):
            self.stats["empty_frames"] += 1
            return None
        if self._buffers is None:
            shape = (cam.height, cam.width)
            self._buffers = ([np.empty(shape, np.float32), np.empty(shape, np.float32)],
                             np.empty(shape, bool), np.empty(shape, bool))
        (pair, bad, tmp) = self._buffers
        self._flip ^= 1
        out = pair[self._flip]
        np.copyto(out, depth, casting="unsafe")
        np.isinf(out, out=bad)
        nbad = int(np.count_nonzero(bad))
        if nbad:
            self.stats["nonfinite_depth_frames"] += 1
            self.stats["nonfinite_depth_pixels"] += nbad
        with np.errstate(invalid="ignore"):
            bad |= np.less(out, cam.depth_min, out=tmp)
            bad |= np.greater(out, cam.depth_max, out=tmp)
        np.copyto(out, np.float32(np.nan), where=bad)
        np.isnan(out, out=tmp)
        if tmp.all():
            self.stats["no_depth_frames"] += 1
        return out

    def _pose(self, obs: Observation) -> np.ndarray | None:
        pose = np.asarray(obs.pose, dtype=float).reshape(-1)
        if pose.size < 3 or not np.isfinite(pose[:3]).all():
            return None
        return pose[:3].copy()

    # -- NavStack -------------------------------------------------------------------------
    def perceive(self, obs: Observation, target: str) -> list[Detection]:
        """Detections in ``obs`` with world positions (module docstring)."""
        self.stats["frames"] += 1
        depth = self._sanitise(obs)
        self._clean = (obs.depth, depth)
        pose = self._pose(obs)
        if depth is None or pose is None:
            self._frame_value = float("nan")
            return []
        clean = Observation(rgb=obs.rgb, depth=depth, seg=obs.seg, pose=pose, step=obs.step,
                            collided=obs.collided, info=obs.info)
        seg = np.asarray(obs.seg) if obs.seg is not None else None
        if seg is None or seg.shape != depth.shape:
            seg = np.full(depth.shape, -1, dtype=np.int32)
            clean.seg = seg
        try:
            detections = list(self.detector.detect(clean, self.camera, target))
        except Exception as exc:  # a detector that raises must not end the episode
            self.stats["detector_errors"] += 1
            self.last_error = f"{type(exc).__name__}: {exc}"
            detections = []
        for det in detections:
            mask = det.mask if det.mask is not None else _box_ones(det.box)
            placed = project_mask(depth, mask, self.camera, pose, box=det.box)
            if placed is None:
                det.position, det.distance = None, None
                self.stats["unprojected_detections"] += 1
            else:
                det.position, det.distance = placed
        frame_itm = getattr(self.detector, "last_frame_itm", None)
        if frame_itm is None:
            itms = [d.itm for d in detections if d.category == target]
            frame_itm = max(itms) if itms else 0.0
        self._frame_value = float(frame_itm)
        return detections

    def update_maps(self, obs: Observation, detections: list[Detection], target: str) -> None:
        """Fold this step's depth (and the frame's ITM score) into the maps."""
        depth = self._clean_depth(obs)
        pose = self._pose(obs)
        if pose is None:
            return
        self.pose = pose
        occ = self.occupancy
        occ.ensure_frame(pose)
        self._have_frame = True
        if depth is not None:
            win = occ.update(depth, pose, self.camera)
            self.planner.mark_dirty(win)
            if win is not None and math.isfinite(self._frame_value):
                self.values.update(occ.frame, occ.last_seen, pose, self._frame_value)
        if obs.collided:
            pts = blocked_cells_ahead(pose, self.params["agent_radius"], occ.resolution)
            self.planner.mark_dirty(occ.mark_blocked(pts))
            self.stats["collisions_marked"] += 1
        self._frontiers = None

    def _clean_depth(self, obs: Observation) -> np.ndarray | None:
        """The sanitised depth of ``obs``: perceive's, if it saw this frame, else sanitised now."""
        if self._clean is not None and self._clean[0] is obs.depth:
            return self._clean[1]
        return self._sanitise(obs)

    def nav(self) -> GeodesicNav:
        """Planner distances from the agent's current position on the current map."""
        return GeodesicNav(self.planner, self.pose[:2])

    def frontiers(self) -> list[Frontier]:
        """The current frontiers with waypoints, values and planner distances (cached per step)."""
        if not self._have_frame:
            return []
        if self._frontiers is not None:
            return self._frontiers
        occ, pl = self.occupancy, self.planner
        pl.sync()
        win = occ.explored_window
        if win is None:
            self._frontiers = []
            return self._frontiers
        win = win.grow(2, occ.shape)
        found = frontiers_in_window(occ.explored, occ.occupied_in(win), ~pl.inflated[win.slices], win,
                                    occ.frame, int(self.params["frontier_min_size"]))
        if not found:
            self._frontiers = []
            return self._frontiers
        nav = self.nav()
        found = reachable_waypoints(found, nav)
        waypoints = np.array([wp for _, wp in found])
        dist = nav.distances(waypoints)
        values = self.values.value_at(waypoints)
        self._frontiers = [Frontier(waypoint=wp, size=len(cells), value=float(v), distance=float(d))
                           for (cells, wp), v, d in zip(found, values, dist)]
        return self._frontiers

    def plan_action(self, goal_xy: np.ndarray) -> tuple[str, np.ndarray | None]:
        """The next FORWARD/LEFT/RIGHT towards ``goal_xy`` and the path (LEFT, None if unreachable)."""
        if not self._have_frame or goal_xy is None:
            return LEFT, None
        goal = np.asarray(goal_xy, dtype=float).reshape(-1)[:2]
        if not np.isfinite(goal).all():
            return LEFT, None
        path = self.planner.plan(self.pose[:2], goal)
        if path is None:
            return LEFT, None
        action = follow_path(self.pose, path, self.params["lookahead_m"], self.params["turn_threshold_deg"])
        return action, path


def reachable_waypoints(found: list[tuple[np.ndarray, np.ndarray]], nav: GeodesicNav
                        ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Frontiers ``[(cells_xy, waypoint_xy)]`` with each unreachable waypoint moved to the
    reachable cell of its frontier nearest the frontier's mean (kept if none is reachable).

    The extractor's waypoint is the navigable frontier cell nearest the mean; navigable is
    not reachable: a pocket between a plant and a wall, or a strip of explored floor seen
    through a gap narrower than the agent, is free of inflated obstacles yet cut off from
    the agent. A frontier whose waypoint lies there had an infinite planner distance
    although most of its cells could be driven to, so SEARCH counted the frontiers as
    exhausted and wandered (``apartment-0120-e03`` of val: 180 steps of recovery beside
    four frontiers, each reachable a metre from its waypoint).
    """
    if not found:
        return found
    wps = np.array([wp for _, wp in found], dtype=float)
    ok_wp = nav.reachable(wps)
    if ok_wp.all():
        return found
    out = list(found)
    for k in np.flatnonzero(~ok_wp):
        cells = np.asarray(found[k][0], dtype=float)
        ok = nav.reachable(cells)
        if ok.any():
            c = cells[ok]
            out[k] = (found[k][0], c[np.argmin(((c - cells.mean(axis=0)) ** 2).sum(axis=1))].copy())
    return out


def _box_ones(box: tuple[int, int, int, int]) -> np.ndarray:
    """A box-local all-True mask: a detection without a mask is placed from its whole box."""
    x0, y0, x1, y1 = (int(v) for v in box)
    return np.ones((max(0, y1 - y0), max(0, x1 - x0)), dtype=bool)
