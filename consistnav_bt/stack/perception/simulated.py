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

Beyond the protocol, :attr:`SimulatedDetector.last_frame_itm` holds the whole-frame
ITM-like score of the last frame (VLFM's BLIP-2 cosine between the image and the target
prompt), which the value map fuses; a real stack would compute it with its own ITM model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np
from scipy import ndimage

from consistnav_bt.interfaces import CameraSpec, Detection, Observation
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
        seed: seeds the detector's random generator.
    """

    def __init__(self, instances: Mapping[int, str], noise: NoiseModel | None = None, seed: int = 0):
        self.instances = {int(k): str(v) for k, v in instances.items()}
        self.noise = noise or NoiseModel()
        self.rng = np.random.default_rng(seed)
        self.last_frame_itm: float = self.noise.frame_itm_background
        self.last_views: list[InstanceView] = []
        self._labels: np.ndarray | None = None

    def detect(self, obs: Observation, camera: CameraSpec, target: str) -> list[Detection]:
        """Noisy detections of the instances visible in ``obs`` (and maybe one false positive)."""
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
        detections: list[Detection] = []
        frame_itm = nm.frame_itm_background + nm.itm_noise * 0.5 * frame_z[1]
        for i, v in enumerate(views):
            if not math.isfinite(v.distance):
                continue
            f_area = nm.area_factor(v.area_frac)
            itm = nm.itm_mean(v.category, target) * math.sqrt(f_area) + nm.itm_noise * z[i, 1]
            frame_itm = max(frame_itm, itm)
            p = nm.detect_probability(v.distance, v.area_frac, v.occlusion, v.truncated)
            if u[i, 0] >= p:
                continue
            label = _draw(nm.confusion_row(v.category), u[i, 1])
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
        self.last_frame_itm = float(np.clip(frame_itm, 0.0, 1.0))
        return detections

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
