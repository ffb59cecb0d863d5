"""``LearnedDetector``: the trained networks behind the :class:`~consistnav_bt.interfaces.Detector` protocol.

Per frame (:meth:`LearnedDetector.detect`):

1. the RGB frame, downsampled by 2 (area filter), goes through the detector
   (:class:`~.models.SegNet`), which gives class probabilities on a grid a quarter of the
   camera's resolution (80x60 for 320x240);
2. each pixel takes its most probable class; each 8-connected region of one category with at
   least ``min_cells`` cells is one detection: its ``category``, its ``score`` (the mean
   probability of that category over the region), its ``mask`` (the region at the camera's
   resolution) and its ``box``; regions scoring below ``min_score`` are dropped;
3. the verifier (:class:`~.models.CropNet`) scores the square crop around each box: its
   probability ``p`` that the crop is the episode's ``target``. The stack's ITM consumers
   were calibrated on a BLIP-2-like scale (the simulated detector's means: 0.06 for an
   unrelated object, 0.32 for the target; the verified gate's ``tau_itm`` is 0.12), so
   ``itm = ITM_LOW + (ITM_HIGH - ITM_LOW) * p`` keeps those thresholds meaningful;
   :attr:`LearnedDetector.last_probabilities` keeps the raw ``p``;
4. :attr:`last_frame_itm` (the value map's whole-frame score) is the best ITM of the frame's
   detections, or ``ITM_LOW`` with none.

It reads ``obs.rgb`` only: never the segmentation (ground truth) nor the depth; the stack
projects each mask from depth as for any detector
(:func:`~consistnav_bt.stack.perception.projection.project_mask`). ``instance_id`` is -1 on
every detection (a learned detector does not know instances); evaluation matches
detections to the ground truth by box overlap.

Threads: ``torch.set_num_threads(threads)`` (1 by default: one worker, one core), and
inference under ``torch.inference_mode``. The weights are loaded once per process and
folder (:func:`~.weights.load_networks`), after their sha256 is checked.
"""

from __future__ import annotations

import numpy as np

from consistnav_bt.interfaces import CameraSpec, Detection, Observation
from consistnav_bt.stack.perception.learned.dataset import detector_input, square_crop
from consistnav_bt.stack.perception.learned.models import (CLASSES, CROP, INPUT_DOWNSAMPLE,
                                                          OUTPUT_STRIDE)
from consistnav_bt.stack.perception.learned.weights import load_networks

#: The ITM scale the verifier's probability is mapped onto (module docstring).
ITM_LOW = 0.06
ITM_HIGH = 0.32


class LearnedDetector:
    """The trained detector and verifier as a :class:`~consistnav_bt.interfaces.Detector`.

    Args:
        weights: a weights folder (default: the shipped weights).
        min_cells: smallest region, in output cells (4x4 camera pixels each), that is a detection.
        min_score: lowest mean probability of a region that is a detection.
        threads: torch threads for this process (1: one worker per core).
    """

    def __init__(self, weights: str | None = None, min_cells: int = 6, min_score: float = 0.35,
                 threads: int = 1):
        import torch

        torch.set_num_threads(int(threads))
        self._torch = torch
        self.detector, self.verifier, self.card = load_networks(None if weights is None else str(weights))
        self.min_cells = int(min_cells)
        self.min_score = float(min_score)
        self.last_frame_itm: float = ITM_LOW
        self.last_probabilities: list[float] = []
        self._stride = INPUT_DOWNSAMPLE * OUTPUT_STRIDE

    def probabilities(self, rgb: np.ndarray) -> np.ndarray:
        """Class probabilities ``float32[C, h, w]`` of a frame on the output grid."""
        return self._classify(rgb)[0]

    def _classify(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(probabilities [C, h, w], most probable class [h, w], its probability [h, w])``."""
        torch = self._torch
        x = torch.from_numpy(detector_input(rgb, INPUT_DOWNSAMPLE)).permute(2, 0, 1)[None].float()
        with torch.inference_mode():
            prob = torch.softmax(self.detector(x.contiguous(memory_format=torch.channels_last))[0], dim=0)
            conf, cls = prob.max(dim=0)
            return prob.numpy(), cls.numpy().astype(np.uint8), conf.numpy()

    def verify(self, rgb: np.ndarray, boxes: list[tuple[int, int, int, int]]) -> np.ndarray:
        """The verifier's class probabilities ``float32[K, C]`` of the crops around ``boxes``."""
        if not boxes:
            return np.zeros((0, len(CLASSES)), dtype=np.float32)
        torch = self._torch
        crops = torch.from_numpy(np.stack([square_crop(rgb, b, CROP) for b in boxes])).permute(0, 3, 1, 2)
        with torch.inference_mode():
            logits = self.verifier(crops.float().contiguous(memory_format=torch.channels_last))
            return torch.softmax(logits, dim=1).numpy()

    def regions(self, cls: np.ndarray, conf: np.ndarray, shape: tuple[int, int]
                ) -> list[tuple[str, float, tuple, np.ndarray]]:
        """``(category, score, box, mask)`` of every region of the class map ``cls`` with its
        probabilities ``conf`` (step 2 of the module docstring)."""
        import cv2

        s = self._stride
        h, w = shape
        out = []
        for c in np.unique(cls):
            if c == 0:
                continue
            n, lab, stats, _ = cv2.connectedComponentsWithStats((cls == c).astype(np.uint8), connectivity=8)
            for k in range(1, n):
                x, y, bw, bh, area = (int(v) for v in stats[k])
                if area < self.min_cells:
                    continue
                cells = lab[y:y + bh, x:x + bw] == k
                score = float(conf[y:y + bh, x:x + bw][cells].mean())
                if score < self.min_score:
                    continue
                box = (x * s, y * s, min(w, (x + bw) * s), min(h, (y + bh) * s))
                up = np.repeat(np.repeat(cells, s, axis=0), s, axis=1)
                mask = up[:box[3] - box[1], :box[2] - box[0]]  # box-local (Detection.mask)
                out.append((CLASSES[c], score, box, mask))
        return out

    def detect(self, obs: Observation, camera: CameraSpec, target: str) -> list[Detection]:
        """Detections in ``obs.rgb`` with verifier ITM for ``target`` (module docstring)."""
        rgb = np.asarray(obs.rgb)
        _, cls, conf = self._classify(rgb)
        found = self.regions(cls, conf, rgb.shape[:2])
        p = self.verify(rgb, [b for _, _, b, _ in found])
        t = CLASSES.index(target) if target in CLASSES else None
        probs = [float(p[k, t]) if t is not None else 0.0 for k in range(len(found))]
        self.last_probabilities = probs
        dets = [Detection(category=c, score=score, box=box, mask=mask,
                          itm=ITM_LOW + (ITM_HIGH - ITM_LOW) * q, instance_id=-1)
                for (c, score, box, mask), q in zip(found, probs)]
        self.last_frame_itm = max((d.itm for d in dets), default=ITM_LOW)
        return dets
