"""A detection and the Detector protocol every detector (simulated or real) implements."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from consistnav_bt.sim.types import CameraSpec, Observation


@dataclass
class Detection:
    """One detected object in one frame.

    Attributes:
        category: the detector's label (may be wrong: the simulated detector confuses
            look-alikes and hallucinates false positives).
        score: detector confidence in [0, 1].
        box: ``(x0, y0, x1, y1)`` pixel box, inclusive-exclusive.
        mask: ``bool[H, W]`` mask or None.
        itm: image-text-matching score in [0, 1] (a BLIP-2 ITM stand-in).
        position: world ``(x, y)`` of the object's estimated centre, filled by projection
            from depth, intrinsics and pose (None until projected or if projection failed).
        distance: camera-to-object range in metres, when projected.
        instance_id: the true instance behind the detection, for evaluation only; -1 for a
            false positive. The executive never reads it.
    """

    category: str
    score: float
    box: tuple[int, int, int, int]
    itm: float = 0.0
    mask: np.ndarray | None = None
    position: np.ndarray | None = None
    distance: float | None = None
    instance_id: int = -1


class Detector(Protocol):
    """Turns an observation into detections for a set of categories."""

    def detect(self, obs: Observation, camera: CameraSpec, target: str) -> list[Detection]:
        """Detections in ``obs``; ``target`` is the episode's target category (for ITM)."""
        ...
