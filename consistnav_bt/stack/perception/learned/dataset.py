"""Reading a rendered training set, and turning frames into the networks' inputs.

A dataset folder (written by ``consistnav-bt perception dataset``, rendered by
:mod:`consistnav_bt.sim.dataset`) holds ``manifest.json`` and one ``.npz`` shard per
apartment with ``rgb`` (``uint8[N, H, W, 3]``), ``cat`` (``uint8[N, H, W]``, 0 background,
``k + 1`` for :data:`~consistnav_bt.task.CATEGORIES` ``[k]``) and ``boxes``
(``int32[M, 8]``: frame, instance id, category index, x0, y0, x1, y1, area).

The detector learns from :func:`detector_arrays` (the frame at half resolution, the label
map at a quarter: the networks' input and output grids); the verifier from crops
(:func:`square_crop`) drawn by :func:`sample_crops`: every labelled box (jittered in place
and scale), and background patches that hold almost no object. This module imports numpy
and OpenCV only; it reads what the simulator wrote, never the simulator.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from consistnav_bt.errors import InputError

#: Boxes smaller than this many pixels (at 320x240) are not verifier examples.
MIN_CROP_AREA = 60


@dataclass
class TrainingSet:
    """Every shard of a dataset folder, concatenated.

    ``rgb`` ``uint8[N, H, W, 3]``, ``cat`` ``uint8[N, H, W]``, ``boxes`` ``int32[M, 8]``
    (frame indices into ``rgb``), ``scenes`` the shard of each frame, ``manifest`` as read.
    """

    rgb: np.ndarray
    cat: np.ndarray
    boxes: np.ndarray
    scenes: np.ndarray
    manifest: dict


def load_training_set(folder: str | Path, limit: int | None = None) -> TrainingSet:
    """Read ``folder`` (its manifest and shards); a missing or broken file is one line."""
    folder = Path(folder)
    mpath = folder / "manifest.json"
    try:
        manifest = json.loads(mpath.read_text())
        shards = [row["shard"] for row in manifest["shards"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"not a perception dataset manifest ({type(exc).__name__}); give --data a "
                         f"folder written by 'consistnav-bt perception dataset'", str(mpath),
                         code="bad-data") from None
    rgbs, cats, boxes, scenes = [], [], [], []
    offset = 0
    for k, name in enumerate(shards[:limit]):
        path = folder / name
        try:
            with np.load(path) as z:
                rgb, cat, box = z["rgb"], z["cat"], z["boxes"]
        except (OSError, ValueError, KeyError) as exc:
            raise InputError(f"cannot read this shard ({type(exc).__name__}: {exc}); render the "
                             f"dataset again", str(path), code="bad-data") from None
        if rgb.ndim != 4 or cat.shape != rgb.shape[:3] or box.ndim != 2 or box.shape[1] != 8:
            raise InputError("shard arrays have the wrong shapes; render the dataset again",
                             str(path), code="bad-data")
        box = box.copy()
        box[:, 0] += offset
        offset += len(rgb)
        rgbs.append(rgb), cats.append(cat), boxes.append(box)
        scenes.append(np.full(len(rgb), k, dtype=np.int32))
    if not rgbs:
        raise InputError("the manifest lists no shards; render the dataset again", str(mpath),
                         code="bad-data")
    return TrainingSet(np.concatenate(rgbs), np.concatenate(cats), np.concatenate(boxes),
                       np.concatenate(scenes), manifest)


def detector_input(rgb: np.ndarray, downsample: int = 2) -> np.ndarray:
    """The detector's input: ``rgb`` (``uint8[H, W, 3]``) at ``1/downsample`` (area filter)."""
    h, w = rgb.shape[:2]
    return cv2.resize(rgb, (w // downsample, h // downsample), interpolation=cv2.INTER_AREA)


def label_grid(cat: np.ndarray, stride: int = 4) -> np.ndarray:
    """The label map on the detector's output grid: the label at each cell's centre pixel."""
    return np.ascontiguousarray(cat[stride // 2::stride, stride // 2::stride])


def detector_arrays(ts: TrainingSet, downsample: int = 2, stride: int = 4
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``(inputs uint8[N, h, w, 3], labels uint8[N, h', w'])`` of every frame."""
    x = np.stack([detector_input(f, downsample) for f in ts.rgb])
    y = np.stack([label_grid(c, stride) for c in ts.cat])
    return x, y


def square_crop(rgb: np.ndarray, box, side: int, pad: float = 0.15) -> np.ndarray:
    """The ``box`` ``(x0, y0, x1, y1)`` padded to a square ``(1 + pad)`` its longer side,
    centred on the box, resized to ``side x side`` (the image's border is replicated)."""
    x0, y0, x1, y1 = (float(v) for v in box)
    s = max(x1 - x0, y1 - y0, 4.0) * (1.0 + pad)
    cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
    m = np.array([[side / s, 0.0, side / 2.0 - cx * side / s],
                  [0.0, side / s, side / 2.0 - cy * side / s]])
    return cv2.warpAffine(rgb, m, (side, side), flags=cv2.INTER_AREA if s > side else cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REPLICATE)


def sample_crops(ts: TrainingSet, rng: np.random.Generator, n: int, side: int,
                 background_share: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """``n`` verifier examples ``(crops uint8[n, side, side, 3], classes int64[n])``.

    Object crops: a random labelled box (at least :data:`MIN_CROP_AREA` px), its centre moved
    by up to 10% of its size and its scale by 0.85-1.25, class its category index. Background
    crops (``background_share`` of them): a random square of 20-120 px whose pixels are at
    least 90% background, class 0.
    """
    boxes = ts.boxes[ts.boxes[:, 7] >= MIN_CROP_AREA]
    crops = np.zeros((n, side, side, 3), dtype=np.uint8)
    cls = np.zeros(n, dtype=np.int64)
    nf, h, w = ts.cat.shape
    for k in range(n):
        if rng.uniform() >= background_share and len(boxes):
            f, _, c, x0, y0, x1, y1, _ = boxes[rng.integers(len(boxes))]
            bw, bh = x1 - x0, y1 - y0
            dx, dy = rng.uniform(-0.1, 0.1, 2) * (bw, bh)
            s = rng.uniform(0.85, 1.25)
            cx, cy = (x0 + x1) / 2 + dx, (y0 + y1) / 2 + dy
            box = (cx - s * bw / 2, cy - s * bh / 2, cx + s * bw / 2, cy + s * bh / 2)
            crops[k] = square_crop(ts.rgb[f], box, side)
            cls[k] = int(c)
            continue
        for _ in range(20):
            f = int(rng.integers(nf))
            s = int(rng.integers(20, 121))
            x0, y0 = int(rng.integers(0, w - s)), int(rng.integers(0, h - s))
            if (ts.cat[f, y0:y0 + s, x0:x0 + s] > 0).mean() <= 0.1:
                break
        crops[k] = square_crop(ts.rgb[f], (x0, y0, x0 + s, y0 + s), side, pad=0.0)
        cls[k] = 0
    return crops, cls
