"""The non-executive baseline's object map (paper Table 2, first row): VLFM/ApexNav-style.

An honest, strong baseline without the executive: target detections are fused into objects
(nearest object within a merge radius, else a new one); an object's position is the
score-weighted mean of its detections, its confidence the highest score seen (VLFM keeps
the most confident detection of an object), and ``frames`` how many steps saw it. The
baseline goes to the most confident object once it is confident enough and seen at least
twice, and stops within a radius of a navigable point beside it; otherwise it explores
frontiers. No negative evidence, no verification, no failure loop: that is what the
executive adds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ObjectMap:
    """Fused target detections: ``xy (N, 2)``, ``conf (N,)``, ``weight (N,)``, ``frames (N,)``."""

    merge_radius: float = 0.75
    xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    conf: np.ndarray = field(default_factory=lambda: np.zeros(0))
    weight: np.ndarray = field(default_factory=lambda: np.zeros(0))
    frames: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    last: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    docks: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.conf)

    def add(self, xy: np.ndarray, score: float, t: int) -> int:
        """Fuse one target detection; returns the object index."""
        xy = np.asarray(xy, dtype=np.float64)[:2]
        if len(self):
            d = np.linalg.norm(self.xy - xy[None, :], axis=1)
            i = int(np.argmin(d))
            if d[i] <= self.merge_radius:
                w = self.weight[i]
                self.xy[i] = (self.xy[i] * w + xy * score) / (w + score)
                self.weight[i] = w + score
                self.conf[i] = max(self.conf[i], score)
                if self.last[i] != t:
                    self.frames[i] += 1
                    self.last[i] = t
                return i
        self.xy = np.vstack([self.xy, xy[None, :]])
        self.conf = np.append(self.conf, score)
        self.weight = np.append(self.weight, score)
        self.frames = np.append(self.frames, 1)
        self.last = np.append(self.last, t)
        return len(self) - 1

    def best(self, tau_conf: float, min_frames: int) -> int:
        """The most confident object with ``conf >= tau_conf`` and ``frames >= min_frames``, or -1."""
        if not len(self):
            return -1
        ok = (self.conf >= tau_conf) & (self.frames >= min_frames)
        if not ok.any():
            return -1
        return int(np.argmax(np.where(ok, self.conf, -np.inf)))
