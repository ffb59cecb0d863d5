"""The pybullet world: a scene spec made solid, an agent that moves in it, an RGB-D camera.

:class:`PyBulletWorld` implements the :class:`~consistnav_bt.interfaces.World` protocol in
pybullet's DIRECT mode (no GUI, no physics stepping: everything is static and the agent is
kinematic).

Bodies. One pybullet body per object instance (its primitives are fixed links of that
body), so the segmentation mask names the instance; walls, floors and the ceiling are
structure and read as -1. A lookup table maps body uid -> instance id.

Motion. The agent is a disc of radius 0.18 m (a collision-only cylinder body in pybullet
mirrors it). FORWARD sweeps the disc 0.25 m along the heading; if the swept disc would
touch any wall, object footprint or the scene's edge — checked exactly in 2D by
:func:`~consistnav_bt.sim.geometry.segment_boxes_distance`, so no angle or speed can tunnel
through a thin wall — the agent does not move at all (no sliding) and the next
observation has ``collided=True``. LEFT/RIGHT turn 30 degrees in place; STOP does nothing.

Camera. Mounted at 0.88 m looking along the heading, HFOV 79 degrees, 320x240 by default
(:class:`~consistnav_bt.interfaces.CameraSpec`). ``getCameraImage`` with ER_TINY_RENDERER
(``renderer="tiny"``, the default: the same frames on every machine) or, with
``renderer="egl"``, ER_BULLET_HARDWARE_OPENGL through pybullet's eglRenderer plugin
(:mod:`consistnav_bt.sim.egl`: loaded right after ``connect``, before any body, the client
kept for the next EGL world when this one closes; the first frame is a self-check, its
segmentation must show a body; its projection is moved half a pixel to TinyRenderer's
sampling grid). Segmentation and depth agree between the two (more than 99.9% of pixels,
depth to about 1e-4 of the range); RGB does not (EGL has its own lighting model, the
:class:`Light` is TinyRenderer's). Linear depth
``near * far / (far - (far - near) * z)`` from the z-buffer, NaN outside
``[depth_min, depth_max]`` and on the background. A render is cached per pose, so a
blocked FORWARD or a STOP costs no render.

Odometry. With ``odometry_noise = s > 0`` the reported ``obs.pose`` is dead-reckoned: each
executed FORWARD adds Gaussian noise of std ``s * 0.25 m`` along and across the heading
and ``s * 0.1 rad`` of heading, each turn ``s * 30 deg`` of heading noise; seeded by
``seed``. ``obs.info["true_pose"]`` and :attr:`PyBulletWorld.pose` are always the truth.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass

import numpy as np

from consistnav_bt.errors import InputError
from consistnav_bt.interfaces import CameraSpec, Observation
from consistnav_bt.sim import egl
from consistnav_bt.sim import objects as objlib
from consistnav_bt.sim.geometry import BoxSet, points_boxes_distance, segment_boxes_distance
from consistnav_bt.sim.spec import ObjectSpec, SceneSpec
from consistnav_bt.task import (AGENT_RADIUS_M, FORWARD, FORWARD_STEP_M, LEFT, RIGHT, STOP,
                                TURN_ANGLE_RAD)


def _import_pybullet():
    """Import pybullet without its "pybullet build time" line on stderr.

    The C module prints that line when it loads; every command's stderr is for one-line
    errors, so the import runs with file descriptor 2 pointed at /dev/null.
    """
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet


pb = _import_pybullet()

#: z-buffer near/far planes (metres); depth outside the camera's range is NaN anyway.
NEAR_M = 0.1
FAR_M = 12.0

WALL_RGB = (0.88, 0.86, 0.8)
CEILING_RGB = (0.95, 0.95, 0.95)
FLOOR_RGB = {
    "living_room": (0.62, 0.5, 0.38), "bedroom": (0.55, 0.5, 0.55), "kitchen": (0.7, 0.7, 0.66),
    "bathroom": (0.72, 0.8, 0.82), "hallway": (0.6, 0.56, 0.5),
}
_DEFAULT_FLOOR = (0.6, 0.58, 0.55)


@dataclass(frozen=True)
class Light:
    """The TinyRenderer's directional light: where it comes from and how strong it is.

    The defaults are the light every trial renders with (changing them changes every frame,
    so the golden records); the perception dataset (:mod:`consistnav_bt.sim.dataset`) draws
    other lights to teach the learned detector what a real camera's lighting varies.
    """

    direction: tuple[float, float, float] = (0.4, 0.3, 1.0)
    ambient: float = 0.6
    diffuse: float = 0.45
    specular: float = 0.05


def wrap_angle(theta: float) -> float:
    """``theta`` wrapped to ``(-pi, pi]``."""
    t = math.fmod(theta + math.pi, 2 * math.pi)
    if t <= 0:
        t += 2 * math.pi
    return t - math.pi


def linear_depth(zbuf: np.ndarray, near: float = NEAR_M, far: float = FAR_M) -> np.ndarray:
    """OpenGL z-buffer values in [0, 1] -> metres along the optical axis."""
    return (far * near / (far - (far - near) * zbuf)).astype(np.float32)


class PyBulletWorld:
    """A :class:`SceneSpec` in pybullet DIRECT mode; see the module docstring.

    Args:
        spec: the scene.
        camera: image size and intrinsics (default 320x240, HFOV 79 deg, at 0.88 m).
        odometry_noise: relative std of the dead-reckoned pose (0 = exact pose).
        seed: seeds the odometry noise.
        agent_radius: the agent disc (default 0.18 m).
        light: the renderer's light (default :class:`Light`, what every trial uses); the
            attribute :attr:`light` may be changed between renders (the render cache is
            keyed on it too). TinyRenderer's only: EGL lights the scene its own way.
        renderer: ``"tiny"`` (default) or ``"egl"`` (see the module docstring); ``"egl"``
            raises :class:`~consistnav_bt.sim.egl.RendererError` (one line) here where the
            plugin or Mesa is missing, and at the first frame if that frame is empty.

    Use ``set_start(pose)`` before ``reset()``; without it the agent starts at the spec's
    ``start`` or at the free spot nearest the middle of the largest room.
    """

    def __init__(self, spec: SceneSpec, camera: CameraSpec = CameraSpec(), odometry_noise: float = 0.0,
                 seed: int = 0, agent_radius: float = AGENT_RADIUS_M, light: Light | None = None,
                 renderer: str = egl.DEFAULT_RENDERER):
        self.renderer = egl.check_renderer(renderer)
        self.spec = spec
        self.light = light if light is not None else Light()
        self.camera = camera
        self.odometry_noise = float(odometry_noise)
        self.agent_radius = float(agent_radius)
        self._seed = int(seed)
        self._rng = np.random.default_rng(self._seed)
        self._obstacles = BoxSet(spec.obstacle_boxes())
        self.instances: dict[int, ObjectSpec] = {o.instance_id: o for o in spec.objects}
        # EGL: a client whose plugin was loaded before any body (loaded after them it draws
        # nothing), kept from an earlier EGL world of this process if there is one
        self._client = egl.acquire_client(pb) if self.renderer == "egl" else pb.connect(pb.DIRECT)
        self._unchecked = self.renderer == "egl"
        self._uid_to_instance: dict[int, int] = {}
        self._build()
        self._proj = pb.computeProjectionMatrixFOV(
            fov=math.degrees(camera.vfov_rad), aspect=camera.width / camera.height,
            nearVal=NEAR_M, farVal=FAR_M, physicsClientId=self._client)
        if self.renderer == "egl":
            self._proj = egl.tiny_pixel_grid(self._proj, camera.width, camera.height)
        self._start: np.ndarray | None = None
        self._pose = np.zeros(3)
        self._est = np.zeros(3)
        self._steps = 0
        self._cache_key: tuple | None = None
        self._cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.render_count = 0

    # --- building ---------------------------------------------------------------------

    def _box_body(self, center, half, rgb, yaw: float = 0.0, collide: bool = True) -> int:
        c = self._client
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=list(rgb) + [1.0], physicsClientId=c)
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c) if collide else -1
        orn = pb.getQuaternionFromEuler((0, 0, yaw))
        return pb.createMultiBody(0, col, vis, center, orn, physicsClientId=c)

    def _build(self) -> None:
        spec, c = self.spec, self._client
        x0, y0, x1, y1 = spec.bounds
        if spec.rooms:
            for r in spec.rooms:
                rx0, ry0, rx1, ry1 = r.rect
                self._box_body(((rx0 + rx1) / 2, (ry0 + ry1) / 2, -0.05), ((rx1 - rx0) / 2, (ry1 - ry0) / 2, 0.05),
                               FLOOR_RGB.get(r.type, _DEFAULT_FLOOR), collide=False)
        else:
            self._box_body(((x0 + x1) / 2, (y0 + y1) / 2, -0.05), ((x1 - x0) / 2, (y1 - y0) / 2, 0.05),
                           _DEFAULT_FLOOR, collide=False)
        self._box_body(((x0 + x1) / 2, (y0 + y1) / 2, spec.wall_height + 0.05),
                       ((x1 - x0) / 2 + 0.2, (y1 - y0) / 2 + 0.2, 0.05), CEILING_RGB, collide=False)
        for box in spec.wall_boxes():
            hx, hy = box.half
            self._box_body((box.center[0], box.center[1], spec.wall_height / 2),
                           (hx, hy, spec.wall_height / 2), WALL_RGB)
        for obj in spec.objects:
            uid = self._object_body(obj)
            self._uid_to_instance[uid] = obj.instance_id
        col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=self.agent_radius, height=1.2, physicsClientId=c)
        self.agent_uid = pb.createMultiBody(0, col, -1, (0, 0, -10), physicsClientId=c)
        n = pb.getNumBodies(physicsClientId=c)
        lut = np.full(n + 2, -1, dtype=np.int32)  # index raw+1, so the background (-1) maps to lut[0]
        for uid, iid in self._uid_to_instance.items():
            lut[uid + 1] = iid
        self._lut = lut

    def _visual(self, part: objlib.Part, frame_pos=(0.0, 0.0, 0.0)) -> int:
        c, rgba = self._client, list(part.rgb) + [1.0]
        if part.shape == "box":
            return pb.createVisualShape(pb.GEOM_BOX, halfExtents=[d / 2 for d in part.dims], rgbaColor=rgba,
                                        visualFramePosition=frame_pos, physicsClientId=c)
        if part.shape == "cylinder":
            return pb.createVisualShape(pb.GEOM_CYLINDER, radius=part.dims[0], length=part.dims[1], rgbaColor=rgba,
                                        visualFramePosition=frame_pos, physicsClientId=c)
        return pb.createVisualShape(pb.GEOM_SPHERE, radius=part.dims[0], rgbaColor=rgba,
                                    visualFramePosition=frame_pos, physicsClientId=c)

    def _object_body(self, obj: ObjectSpec) -> int:
        """One body per instance: the first part is the base, the others fixed links."""
        c = self._client
        w, d, h = obj.size
        ps = objlib.parts(obj.category, obj.size, obj.color)
        base_vis = self._visual(ps[0], ps[0].pos)
        base_col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=(d / 2, w / 2, h / 2),
                                           collisionFramePosition=(0, 0, h / 2), physicsClientId=c)
        links = ps[1:]
        n = len(links)
        return pb.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=base_col, baseVisualShapeIndex=base_vis,
            basePosition=(obj.center[0], obj.center[1], obj.z),
            baseOrientation=pb.getQuaternionFromEuler((0, 0, obj.yaw)),
            linkMasses=[0] * n, linkCollisionShapeIndices=[-1] * n,
            linkVisualShapeIndices=[self._visual(p) for p in links],
            linkPositions=[p.pos for p in links], linkOrientations=[(0, 0, 0, 1)] * n,
            linkInertialFramePositions=[(0, 0, 0)] * n, linkInertialFrameOrientations=[(0, 0, 0, 1)] * n,
            linkParentIndices=[0] * n, linkJointTypes=[pb.JOINT_FIXED] * n, linkJointAxis=[(0, 0, 1)] * n,
            physicsClientId=c)

    # --- the agent --------------------------------------------------------------------

    def clearance(self, xy) -> float:
        """Distance from ``xy`` to the nearest obstacle (0 inside one)."""
        return float(points_boxes_distance(np.asarray(xy, dtype=float), self._obstacles))

    def is_valid_position(self, xy) -> bool:
        """True if the agent disc fits at ``xy`` without touching anything."""
        return self.clearance(xy) > self.agent_radius

    def forward_blocked(self, pose, step: float = FORWARD_STEP_M) -> bool:
        """True if a FORWARD of ``step`` from ``pose`` would sweep the agent into an obstacle."""
        x, y, th = pose
        p1 = (x + step * math.cos(th), y + step * math.sin(th))
        return segment_boxes_distance((x, y), p1, self._obstacles) <= self.agent_radius + 1e-6

    def default_start(self) -> np.ndarray:
        """The spec's ``start``, else the free spot nearest the middle of the largest room."""
        if self.spec.start is not None:
            return np.array(self.spec.start, dtype=float)
        from consistnav_bt.sim.grid import NavGrid

        grid = NavGrid.from_spec(self.spec, self.agent_radius)
        if self.spec.rooms:
            r = max(self.spec.rooms, key=lambda r: r.area)
            mid = ((r.rect[0] + r.rect[2]) / 2, (r.rect[1] + r.rect[3]) / 2)
        else:
            b = self.spec.bounds
            mid = ((b[0] + b[2]) / 2, (b[1] + b[3]) / 2)
        xy = grid.nearest_free(mid)
        if xy is None:
            raise InputError(f"scene '{self.spec.name}' has no free space for the agent", self.spec.source,
                             code="no-free-space")
        return np.array([xy[0], xy[1], 0.0])

    def set_start(self, pose) -> None:
        """Where the next :meth:`reset` puts the agent: ``(x, y, theta)``; must be collision-free."""
        pose = np.asarray(pose, dtype=float).reshape(3)
        if not self.is_valid_position(pose[:2]):
            raise InputError(f"start pose ({pose[0]:.2f}, {pose[1]:.2f}) is {self.clearance(pose[:2]):.2f} m from an "
                             f"obstacle; the agent needs {self.agent_radius} m", self.spec.source, code="bad-start")
        self._start = pose

    @property
    def pose(self) -> np.ndarray:
        """The true pose ``(x, y, theta)``."""
        return self._pose.copy()

    @property
    def estimated_pose(self) -> np.ndarray:
        """The pose the agent reports (dead-reckoned when ``odometry_noise > 0``)."""
        return self._est.copy()

    def reset(self) -> Observation:
        start = self._start if self._start is not None else self.default_start()
        self._pose = np.array([start[0], start[1], wrap_angle(float(start[2]))])
        self._est = self._pose.copy()
        self._rng = np.random.default_rng(self._seed)
        self._steps = 0
        self._sync_agent()
        return self._observe(collided=False)

    def step(self, action: str) -> Observation:
        x, y, th = self._pose
        collided = False
        s = self.odometry_noise
        if action == FORWARD:
            if self.forward_blocked(self._pose):
                collided = True
            else:
                self._pose = np.array([x + FORWARD_STEP_M * math.cos(th), y + FORWARD_STEP_M * math.sin(th), th])
                if s > 0:
                    along, across, dth = self._rng.normal(0.0, [s * FORWARD_STEP_M, s * FORWARD_STEP_M, s * 0.1])
                else:
                    along = across = dth = 0.0
                e = self._est
                step = FORWARD_STEP_M + along
                self._est = np.array([e[0] + step * math.cos(e[2]) - across * math.sin(e[2]),
                                      e[1] + step * math.sin(e[2]) + across * math.cos(e[2]),
                                      wrap_angle(e[2] + dth)])
        elif action in (LEFT, RIGHT):
            sign = 1.0 if action == LEFT else -1.0
            self._pose = np.array([x, y, wrap_angle(th + sign * TURN_ANGLE_RAD)])
            noise = float(self._rng.normal(0.0, s * TURN_ANGLE_RAD)) if s > 0 else 0.0
            self._est = np.array([self._est[0], self._est[1], wrap_angle(self._est[2] + sign * TURN_ANGLE_RAD + noise)])
        elif action != STOP:
            raise ValueError(f"unknown action {action!r}; expected FORWARD, LEFT, RIGHT or STOP")
        self._steps += 1
        self._sync_agent()
        return self._observe(collided)

    def _sync_agent(self) -> None:
        x, y, th = self._pose
        pb.resetBasePositionAndOrientation(self.agent_uid, (x, y, 0.6), pb.getQuaternionFromEuler((0, 0, th)),
                                           physicsClientId=self._client)

    def _observe(self, collided: bool) -> Observation:
        rgb, depth, seg = self.render(self._pose)
        return Observation(rgb=rgb, depth=depth, seg=seg, pose=self._est.copy(), step=self._steps,
                           collided=collided, info={"true_pose": self._pose.copy()})

    # --- the camera -------------------------------------------------------------------

    def render(self, pose=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """RGB ``uint8[H,W,3]``, depth ``float32[H,W]`` (m, NaN invalid), seg ``int32[H,W]`` at ``pose``."""
        pose = self._pose if pose is None else np.asarray(pose, dtype=float)
        key = (round(float(pose[0]), 9), round(float(pose[1]), 9), round(float(pose[2]), 9), self.light)
        if key != self._cache_key or self._cache is None:
            self._cache = self._render(pose)
            self._cache_key = key
        rgb, depth, seg = self._cache
        return rgb.copy(), depth.copy(), seg.copy()

    def _camera_image(self, pose) -> tuple:
        """pybullet's ``(rgba, zbuf, raw segmentation)`` at ``pose`` with this world's renderer."""
        cam = self.camera
        x, y, th = (float(v) for v in pose)
        eye = (x, y, cam.height_m)
        target = (x + math.cos(th), y + math.sin(th), cam.height_m)
        view = pb.computeViewMatrix(eye, target, (0, 0, 1), physicsClientId=self._client)
        kwargs = dict(shadow=0, lightDirection=self.light.direction, physicsClientId=self._client)
        if self.renderer == "egl":
            with egl.quiet_native_output():  # the plugin prints a line on every frame
                img = pb.getCameraImage(cam.width, cam.height, view, self._proj,
                                        renderer=pb.ER_BULLET_HARDWARE_OPENGL, **kwargs)
        else:
            img = pb.getCameraImage(
                cam.width, cam.height, view, self._proj, renderer=pb.ER_TINY_RENDERER,
                lightAmbientCoeff=self.light.ambient, lightDiffuseCoeff=self.light.diffuse,
                lightSpecularCoeff=self.light.specular, **kwargs)
        return img[2], img[3], img[4]

    def _self_check(self, raw) -> None:
        """The first EGL frame (``raw`` segmentation) must show a body: the agent stands
        inside the scene, so the floor, a wall or the ceiling is always in view, and an empty
        frame means the plugin is not drawing this client's bodies."""
        self._unchecked = False
        if not (np.asarray(raw).reshape(-1) >= 0).any():
            self.close(keep=False)
            raise egl.RendererError(
                f"renderer egl: the self-check frame of scene '{self.spec.name}' is empty (the "
                f"eglRenderer plugin drew none of its {len(self._uid_to_instance)} objects, "
                f"walls or floors); check Mesa ({egl.INSTALL_HINT}) or use --renderer tiny",
                code="egl-empty-frame")

    def _render(self, pose) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cam = self.camera
        rgba, zbuf, raw = self._camera_image(pose)
        if self._unchecked:
            self._self_check(raw)
        self.render_count += 1
        h, w = cam.height, cam.width
        rgb = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3])
        raw = np.asarray(raw, dtype=np.int64).reshape(h, w)
        depth = linear_depth(np.asarray(zbuf, dtype=np.float32).reshape(h, w))
        invalid = (raw < 0) | (depth < cam.depth_min) | (depth > cam.depth_max)
        depth[invalid] = np.nan
        body = np.where(raw >= 0, raw & ((1 << 24) - 1), -1)
        seg = self._lut[np.clip(body + 1, 0, len(self._lut) - 1)].astype(np.int32)
        return rgb, depth, seg

    def instance_of_uid(self, uid: int) -> int:
        """The instance id of pybullet body ``uid`` (-1 for structure and the agent)."""
        return self._uid_to_instance.get(int(uid), -1)

    @property
    def client(self) -> int:
        """The pybullet client id (for tests and tools that query pybullet directly)."""
        return self._client

    # --- lifetime ---------------------------------------------------------------------

    def close(self, keep: bool = True) -> None:
        """Disconnect the pybullet client (an EGL one is emptied and kept for the next EGL
        world of this process unless ``keep=False``); the world cannot be used afterwards."""
        if getattr(self, "_client", None) is not None:
            if getattr(self, "renderer", None) == "egl":
                egl.release_client(pb, self._client, keep=keep)
            else:
                try:
                    pb.disconnect(physicsClientId=self._client)
                except pb.error:
                    pass
            self._client = None

    def __enter__(self) -> "PyBulletWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass
