"""The simulated detector: pybullet's segmentation, degraded by a seeded noise model.

**This is not a learned detector.** It reads the ground-truth instance segmentation that
pybullet renders (``obs.seg``) and the scene's instance table ``{instance_id: category}``,
measures each visible instance (visible area, distance, occlusion by nearer surfaces,
truncation by the image border), and then applies :class:`~consistnav_bt.stack.perception.noise.NoiseModel`:
misses, look-alike confusions, false positives, distance/area/occlusion-dependent
confidence and an ITM-like score. It implements the
:class:`~consistnav_bt.interfaces.Detector` protocol, so a real open-vocabulary
detector can replace it without touching the stack or the trees.

Determinism: one ``numpy.random.Generator`` seeded at construction; every frame draws a
fixed number of random numbers per visible instance (in instance-id order) and per frame,
so the same seed and the same frames give the same detections, whatever the outcomes.

View-consistent errors (:mod:`~consistnav_bt.stack.perception.consistent`, off by default):
with ``correlation``, ``itm_instance_noise`` or ``fp_anchors_per_room`` above 0, labels are
drawn per (instance, view sector, distance band), ITM carries a per-instance offset and
anchored false positives fire from their places. Those draws are counter-based (a hash of
the seed and the key), so the generator's stream above is the same draw for draw, and with
all three at 0 the detector is exactly the independent model. The detector needs the scene
for them: a :class:`~consistnav_bt.stack.perception.consistent.SceneLayout` (instance
centres, rooms, doors; :meth:`NavigationStack.for_world
<consistnav_bt.stack.navigation.NavigationStack.for_world>` passes the world's) and the
camera's true pose (``obs.info["true_pose"]``, else ``obs.pose``).

Beyond the protocol, :attr:`SimulatedDetector.last_frame_itm` holds the whole-frame
ITM-like score of the last frame (VLFM's BLIP-2 cosine between the image and the target
prompt), which the value map fuses; a real stack would compute it with its own ITM model.
In the independent model it is the best ITM over the *visible* instances (detected or not);
with the view-consistent effects on it is computed only from what the detector reports in
this frame: the best ITM of its detections, else the background level.
:attr:`SimulatedDetector.last_anchors` lists the anchors that fired in the last frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np
from scipy import ndimage

from consistnav_bt.interfaces import CameraSpec, Detection, Observation
from consistnav_bt.stack.perception.consistent import (TAG_ANCHOR_ITM, TAG_ANCHOR_SCORE, TAG_FIRE, TAG_ITM,
                                                      TAG_LABEL, TAG_MIX, Anchor, SceneLayout, anchor_box,
                                                      anchor_in_view, anchor_label, centre_from_view,
                                                      hash_normal, hash_uniform, place_anchors, view_key)
from consistnav_bt.stack.perception.noise import NoiseModel
from consistnav_bt.stack.perception.projection import pixel_rays, valid_depth


@dataclass
class InstanceView:
    """What the detector measures of one visible instance in one frame."""

    instance_id: int
    category: str
    box: tuple[int, int, int, int]
    area: int
    area_frac: float
    distance: float
    occlusion: float
    truncated: bool


def instance_views(seg: np.ndarray, depth: np.ndarray, camera: CameraSpec,
                   instances: Mapping[int, str], occluder_margin: float = 0.15,
                   floor_eps: float = 0.05, labels: np.ndarray | None = None) -> list[InstanceView]:
    """Measure every instance of ``instances`` visible in ``seg``, in instance-id order.

    ``distance`` is the median valid depth of the instance's pixels (NaN if none);
    ``occlusion`` is the number of *other* pixels, in the instance's box grown by a quarter
    of its size, that are nearer than the instance's own near surface minus
    ``occluder_margin`` and are not floor (things in front of it), relative to those pixels
    plus the instance's own; ``truncated`` means the box touches
    the image border. ``labels`` is an optional ``int32[H, W]`` buffer to work in (the
    detector keeps one, so a frame allocates nothing of the frame's size).
    """
    h, w = seg.shape
    if labels is None or labels.shape != seg.shape:
        labels = np.empty(seg.shape, dtype=np.int32)
    np.add(seg, 1, out=labels, casting="unsafe")      # background (-1) becomes 0
    np.maximum(labels, 0, out=labels)
    slices = ndimage.find_objects(labels)
    _, sv = pixel_rays(camera)
    out: list[InstanceView] = []
    for index, sl in enumerate(slices):
        iid = index  # slices[k] holds label k + 1, i.e. instance id k
        if sl is None or iid not in instances:
            continue
        mine = seg[sl] == iid
        area = int(mine.sum())
        if area == 0:
            continue
        own = depth[sl][mine & valid_depth(depth[sl], camera)]
        box = (sl[1].start, sl[0].start, sl[1].stop, sl[0].stop)
        occluders = 0
        if own.size:
            p5, p50 = np.quantile(own, (0.05, 0.5))  # one partition for both (= percentile, median)
            distance = float(p50)
            near = float(p5) - occluder_margin
            # The box grown by a quarter of its size: an occluder usually sits beside the
            # visible part, hiding the rest. Floor pixels (in front of every object) do not count.
            gr, gc = max(2, (box[3] - box[1]) // 4), max(2, (box[2] - box[0]) // 4)
            r0, r1 = max(0, box[1] - gr), min(h, box[3] + gr)
            c0, c1 = max(0, box[0] - gc), min(w, box[2] + gc)
            d = depth[r0:r1, c0:c1]
            with np.errstate(invalid="ignore"):
                height = camera.height_m - sv[r0:r1, None] * d
                nearer = valid_depth(d, camera) & (d < near) & (height > floor_eps) & (seg[r0:r1, c0:c1] != iid)
            occluders = int(nearer.sum())
        else:
            distance = float("nan")
        truncated = box[0] == 0 or box[1] == 0 or box[2] == w or box[3] == h
        out.append(InstanceView(iid, instances[iid], box, area, area / float(h * w), distance,
                                occluders / float(occluders + area), truncated))
    return out


class SimulatedDetector:
    """Detections from segmentation through a seeded :class:`NoiseModel` (module docstring).

    Args:
        instances: the scene's instance table ``{instance_id: category}`` (for a
            ``PyBulletWorld``, ``{i: o.category for i, o in world.instances.items()}``).
        noise: the knobs; defaults are :class:`NoiseModel`'s.
        seed: seeds the detector's random generator and its persistent draws (the episode's
            seed: the same seed, the same persistent errors).
        layout: the scene for the view-consistent effects (instance centres for the view
            keys, rooms and doors for the anchors); without it view keys use centres
            estimated from each view and there are no anchors.
    """

    def __init__(self, instances: Mapping[int, str], noise: NoiseModel | None = None, seed: int = 0,
                 layout: SceneLayout | None = None):
        self.instances = {int(k): str(v) for k, v in instances.items()}
        self.noise = noise or NoiseModel()
        self.seed = int(seed)
        self.rng = np.random.default_rng(seed)
        self.layout = layout or SceneLayout()
        self.anchors: tuple[Anchor, ...] = place_anchors(self.layout, self.noise.fp_anchors_per_room, self.seed)
        self.frames = 0
        self.last_frame_itm: float = self.noise.frame_itm_background
        self.last_views: list[InstanceView] = []
        self._labels: np.ndarray | None = None
        self.last_anchors: list[int] = []

    def detect(self, obs: Observation, camera: CameraSpec, target: str) -> list[Detection]:
        """Noisy detections of the instances visible in ``obs`` (and maybe false positives)."""
        nm = self.noise
        seg, depth = np.asarray(obs.seg), np.asarray(obs.depth)
        if self._labels is None or self._labels.shape != seg.shape:
            self._labels = np.empty(seg.shape, dtype=np.int32)
        views = instance_views(seg, depth, camera, self.instances, labels=self._labels)
        self.last_views = views
        k = len(views)
        u = self.rng.random((k, 2))           # detect?, which label?
        z = self.rng.normal(size=(k, 2))      # score noise, itm noise
        frame_u = self.rng.random(4)          # fp?, fp box x, fp box y, fp score
        frame_z = self.rng.normal(size=2)     # fp itm noise, frame itm noise
        frame, self.frames = self.frames, self.frames + 1
        consistent = nm.view_consistent
        pose = _camera_pose(obs) if consistent else None
        detections: list[Detection] = []
        frame_itm = nm.frame_itm_background + nm.itm_noise * 0.5 * frame_z[1]
        for i, v in enumerate(views):
            if not math.isfinite(v.distance):
                continue
            f_area = nm.area_factor(v.area_frac)
            mean = nm.itm_mean(v.category, target)
            if consistent:
                mean += self.itm_offset(v.instance_id)
            itm = mean * math.sqrt(f_area) + nm.itm_noise * z[i, 1]
            if not consistent:
                frame_itm = max(frame_itm, itm)
            p = nm.detect_probability(v.distance, v.area_frac, v.occlusion, v.truncated)
            if u[i, 0] >= p:
                continue
            u_label = self._label_uniform(v, pose, camera, frame, u[i, 1]) if consistent else u[i, 1]
            label = _draw(nm.confusion_row(v.category), u_label)
            score = nm.mean_score(v.distance, v.area_frac, v.occlusion, v.truncated)
            if label != v.category:
                score *= nm.confusion_score
            score = float(np.clip(score + nm.score_noise * z[i, 0], 0.01, 1.0))
            x0, y0, x1, y1 = v.box
            mask = seg[y0:y1, x0:x1] == v.instance_id  # box-local (Detection.mask)
            detections.append(Detection(category=label, score=score, box=v.box,
                                        itm=float(np.clip(itm, 0.0, 1.0)), mask=mask,
                                        instance_id=v.instance_id))
        if frame_u[0] < nm.false_positive_rate:
            fp = self._false_positive(depth, camera, target, frame_u[1:], frame_z[0])
            if fp is not None:
                detections.append(fp)
        self.last_anchors = []
        if consistent:
            if pose is not None and self.anchors:
                detections += self._anchor_detections(depth, camera, pose, target, frame)
            frame_itm = max([frame_itm] + [d.itm for d in detections])
        self.last_frame_itm = float(np.clip(frame_itm, 0.0, 1.0))
        return detections

    # -- the view-consistent effects ------------------------------------------------------
    def itm_offset(self, instance_id: int) -> float:
        """The instance's ITM offset for this episode: ``itm_instance_noise * N(0, 1)``, one
        draw per (seed, instance)."""
        s = self.noise.itm_instance_noise
        return s * hash_normal(self.seed, TAG_ITM, instance_id) if s > 0 else 0.0

    def view_key(self, view: InstanceView, pose, camera: CameraSpec) -> tuple[int, int]:
        """``(sector, band)`` the instance of ``view`` is seen from at ``pose`` (its true centre
        if the layout has it, else one estimated from the view)."""
        centre = self.layout.centres.get(view.instance_id)
        if centre is None:
            centre = centre_from_view(view.box, view.distance, pose, camera)
        nm = self.noise
        return view_key(pose[:2], centre, nm.view_sectors, nm.distance_band_m, self.seed, view.instance_id)

    def _label_uniform(self, view: InstanceView, pose, camera: CameraSpec, frame: int, fresh: float) -> float:
        """The uniform the label is drawn with: with probability ``correlation`` the persistent
        one of the instance's view key, else this frame's ``fresh`` one."""
        c = self.noise.correlation
        if c <= 0 or pose is None:
            return fresh
        if c < 1 and hash_uniform(self.seed, TAG_MIX, view.instance_id, frame) >= c:
            return fresh
        sector, band = self.view_key(view, pose, camera)
        return hash_uniform(self.seed, TAG_LABEL, view.instance_id, sector, band)

    def _anchor_detections(self, depth: np.ndarray, camera: CameraSpec, pose, target: str,
                           frame: int) -> list[Detection]:
        """The anchors that fire in this frame, as detections with instance id -1."""
        nm = self.noise
        out: list[Detection] = []
        for a in self.anchors:
            seen = anchor_in_view(a, pose, depth, camera, nm.fp_anchor_fov_deg, nm.fp_anchor_range)
            if seen is None or hash_uniform(self.seed, TAG_FIRE, a.index, frame) >= nm.fp_anchor_fire:
                continue
            x0, y0, x1, y1 = box = anchor_box(*seen, nm.fp_anchor_size, camera)
            mask = valid_depth(depth[y0:y1, x0:x1], camera)  # box-local (Detection.mask)
            if not mask.any():
                continue
            score = nm.fp_score_min + (nm.fp_score_max - nm.fp_score_min) * a.score_u \
                + nm.score_noise * hash_normal(self.seed, TAG_ANCHOR_SCORE, a.index, frame)
            itm = nm.itm_other + nm.itm_instance_noise * a.itm_z \
                + nm.itm_noise * hash_normal(self.seed, TAG_ANCHOR_ITM, a.index, frame)
            out.append(Detection(category=anchor_label(a, target), score=float(np.clip(score, 0.01, 1.0)),
                                 box=box, itm=float(np.clip(itm, 0.0, 1.0)), mask=mask, instance_id=-1))
            self.last_anchors.append(a.index)
        return out

    def _false_positive(self, depth: np.ndarray, camera: CameraSpec, target: str,
                        u: np.ndarray, z: float) -> Detection | None:
        """A hallucinated ``target`` on a patch of valid depth (instance id -1)."""
        nm = self.noise
        h, w = depth.shape
        if not valid_depth(depth, camera).any():  # only on the rare frames with a false positive
            return None
        bw, bh = max(4, int(0.12 * w)), max(4, int(0.15 * h))
        x0 = int(u[0] * (w - bw))
        y0 = int(u[1] * (h - bh))
        box = (x0, y0, x0 + bw, y0 + bh)
        mask = valid_depth(depth[y0:y0 + bh, x0:x0 + bw], camera)  # box-local (Detection.mask)
        if not mask.any():
            return None
        score = nm.fp_score_min + (nm.fp_score_max - nm.fp_score_min) * float(u[2])
        itm = float(np.clip(nm.itm_other + nm.itm_noise * z, 0.0, 1.0))
        return Detection(category=target, score=score, box=box, itm=itm, mask=mask, instance_id=-1)


def _draw(row: dict[str, float], u: float) -> str:
    """The label drawn from ``row`` (P(label | true)) with the uniform number ``u``."""
    acc = 0.0
    items = sorted(row.items())
    for label, p in items:
        acc += p
        if u < acc:
            return label
    return items[-1][0]


def _camera_pose(obs: Observation) -> np.ndarray | None:
    """The camera's true ``(x, y, theta)`` (``obs.info["true_pose"]``, else ``obs.pose``), or None."""
    for pose in ((obs.info or {}).get("true_pose"), obs.pose):
        if pose is None:
            continue
        pose = np.asarray(pose, dtype=float).reshape(-1)
        if pose.size >= 3 and np.isfinite(pose[:3]).all():
            return pose[:3]
    return None
