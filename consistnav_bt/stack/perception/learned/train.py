"""Training the detector and the verifier, reproducibly on CPU.

:func:`train_all` reads a dataset folder, trains :class:`~.models.SegNet` on the frames
(pixel-wise cross-entropy on the output grid, classes weighted by the inverse square root
of their pixel share, so small objects count against the walls and floors around them) and
:class:`~.models.CropNet` on crops (:func:`~.dataset.sample_crops`), and writes
``detector.pt``, ``verifier.pt``, ``card.json`` (hashes, data, config, losses, time) and
``loss.png``.

Reproducible: one seed drives torch's initialisation and every numpy draw (batches,
flips, colour jitter, crops); :func:`deterministic` sets ``torch.manual_seed``,
``torch.use_deterministic_algorithms(True)`` and a fixed thread count, so the same data,
seed and threads give the same weights, bit for bit, on the same machine.

Augmentation: horizontal flips, and a brightness/contrast jitter on top of the rendered
light variation. Optimiser: AdamW, one-cycle learning rate.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from consistnav_bt.stack.perception.learned import dataset as ds
from consistnav_bt.stack.perception.learned.models import (CLASSES, CROP, INPUT_DOWNSAMPLE,
                                                          NUM_CLASSES, OUTPUT_STRIDE, build)
from consistnav_bt.stack.perception.learned.weights import FILES, sha256


@dataclass
class TrainConfig:
    """What training does; the defaults are the shipped weights' (about 12 min on 2 idle cores)."""

    seed: int = 0
    threads: int = 1
    detector_steps: int = 2500
    detector_batch: int = 16
    detector_lr: float = 4e-3
    verifier_steps: int = 2000
    verifier_batch: int = 64
    verifier_lr: float = 4e-3
    weight_decay: float = 1e-4


def deterministic(seed: int, threads: int) -> None:
    """Seed torch and make it deterministic on ``threads`` CPU threads."""
    import torch

    torch.manual_seed(int(seed))
    torch.use_deterministic_algorithms(True)
    # Deterministic mode also fills every new tensor with NaN (to expose reads of
    # uninitialised memory), which costs a third of a CPU training step; nothing here reads
    # uninitialised memory, and the results do not depend on it.
    torch.utils.deterministic.fill_uninitialized_memory = False
    torch.set_num_threads(int(threads))


def class_weights(labels: np.ndarray) -> np.ndarray:
    """Per-class loss weights: ``share^-0.5`` normalised to mean 1 over present classes."""
    counts = np.bincount(labels.ravel(), minlength=NUM_CLASSES).astype(np.float64)
    share = counts / max(1.0, counts.sum())
    w = np.where(share > 0, 1.0 / np.sqrt(np.maximum(share, 1e-12)), 0.0)
    present = w > 0
    w[present] /= w[present].mean()
    return np.minimum(w, 10.0).astype(np.float32)


def _jitter(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Per-example brightness/contrast jitter of ``uint8`` images, as float32 in [0, 255]."""
    n = x.shape[0]
    gain = rng.uniform(0.8, 1.2, (n, 1, 1, 1)).astype(np.float32)
    bias = rng.uniform(-20.0, 20.0, (n, 1, 1, 1)).astype(np.float32)
    return np.clip(x.astype(np.float32) * gain + bias, 0.0, 255.0)


def _to_tensor(x: np.ndarray):
    import torch

    return torch.from_numpy(np.ascontiguousarray(x.transpose(0, 3, 1, 2)))


def _schedule(opt, lr: float, steps: int):
    import torch

    return torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=steps, pct_start=0.15)


def train_detector(x: np.ndarray, y: np.ndarray, cfg: TrainConfig, steps: int | None = None,
                   progress: Callable[[int], None] | None = None):
    """Train a :class:`SegNet` on inputs ``x`` and label grids ``y``; ``(net, losses)``."""
    import torch
    from torch.nn import functional as F

    steps = steps or cfg.detector_steps
    rng = np.random.default_rng([cfg.seed, 1])
    net = build("detector").train()
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.detector_lr, weight_decay=cfg.weight_decay)
    sched = _schedule(opt, cfg.detector_lr, steps)
    weight = torch.from_numpy(class_weights(y))
    losses = []
    for _ in range(steps):
        idx = rng.integers(0, len(x), cfg.detector_batch)
        xb, yb = x[idx], y[idx]
        flip = rng.uniform(size=len(idx)) < 0.5
        xb = np.where(flip[:, None, None, None], xb[:, :, ::-1], xb)
        yb = np.where(flip[:, None, None], yb[:, :, ::-1], yb)
        logits = net(_to_tensor(_jitter(xb, rng)))
        loss = F.cross_entropy(logits, torch.from_numpy(yb.astype(np.int64)), weight=weight)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss.detach()))
        if progress is not None:
            progress(1)
    return net.eval(), losses


def train_verifier(ts: ds.TrainingSet, cfg: TrainConfig, steps: int | None = None,
                   progress: Callable[[int], None] | None = None):
    """Train a :class:`CropNet` on crops of ``ts``; ``(net, losses)``."""
    import torch
    from torch.nn import functional as F

    steps = steps or cfg.verifier_steps
    rng = np.random.default_rng([cfg.seed, 2])
    net = build("verifier").train()
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.verifier_lr, weight_decay=cfg.weight_decay)
    sched = _schedule(opt, cfg.verifier_lr, steps)
    losses = []
    for _ in range(steps):
        crops, cls = ds.sample_crops(ts, rng, cfg.verifier_batch, CROP)
        flip = rng.uniform(size=len(cls)) < 0.5
        crops = np.where(flip[:, None, None, None], crops[:, :, ::-1], crops)
        logits = net(_to_tensor(_jitter(crops, rng)))
        loss = F.cross_entropy(logits, torch.from_numpy(cls))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss.detach()))
        if progress is not None:
            progress(1)
    return net.eval(), losses


def smooth(values: list[float], k: int = 50) -> list[float]:
    """Running mean over the last ``k`` values (for the loss curve and the card)."""
    v = np.asarray(values, dtype=np.float64)
    c = np.cumsum(np.insert(v, 0, 0.0))
    out = [(c[i + 1] - c[max(0, i + 1 - k)]) / (i + 1 - max(0, i + 1 - k)) for i in range(len(v))]
    return [float(x) for x in out]


def plot_losses(path: Path, det: list[float], ver: list[float]) -> None:
    """The loss curves (raw and smoothed) of both networks, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, name, v in ((axes[0], "detector (pixel CE)", det), (axes[1], "verifier (crop CE)", ver)):
        ax.plot(v, color="0.8", lw=0.6, label="per step")
        ax.plot(smooth(v), color="C0", lw=1.5, label="mean of 50")
        ax.set_title(name), ax.set_xlabel("step"), ax.set_yscale("log"), ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def train_all(data: str | Path, out: str | Path, cfg: TrainConfig | None = None,
              progress: Callable[[int], None] | None = None, commit: str | None = None) -> dict:
    """Train both networks on the dataset folder ``data``, write them to ``out``; the card."""
    import torch

    cfg = cfg or TrainConfig()
    out = Path(out)
    t0 = time.perf_counter()
    deterministic(cfg.seed, cfg.threads)
    ts = ds.load_training_set(data)
    x, y = ds.detector_arrays(ts, INPUT_DOWNSAMPLE, INPUT_DOWNSAMPLE * OUTPUT_STRIDE)
    det, det_losses = train_detector(x, y, cfg, progress=progress)
    t1 = time.perf_counter()
    ver, ver_losses = train_verifier(ts, cfg, progress=progress)
    t2 = time.perf_counter()
    torch.save(det.state_dict(), out / FILES["detector"])
    torch.save(ver.state_dict(), out / FILES["verifier"])
    plot_losses(out / "loss.png", det_losses, ver_losses)
    m = ts.manifest
    card = {
        "format": 1,
        "classes": list(CLASSES),
        "files": {k: {"file": f, "sha256": sha256(out / f)} for k, f in FILES.items()},
        "data": {"suite": m.get("suite_name"), "suite_file": m.get("suite"),
                 "scene_seeds": m.get("scene_seeds"), "frames": int(len(ts.rgb)),
                 "boxes": int(len(ts.boxes)), "renderer": m.get("renderer", "tiny"),
                 "dataset_commit": m.get("commit"), "frames_per_scene": m.get("frames_per_scene"),
                 "variants": m.get("variants"), "seed": m.get("seed")},
        "training": {"config": asdict(cfg), "commit": commit, "torch": torch.__version__,
                     "seconds": round(t2 - t0, 1), "detector_seconds": round(t1 - t0, 1),
                     "verifier_seconds": round(t2 - t1, 1),
                     "detector_loss": {"first50": round(float(np.mean(det_losses[:50])), 4),
                                       "last50": round(float(np.mean(det_losses[-50:])), 4)},
                     "verifier_loss": {"first50": round(float(np.mean(ver_losses[:50])), 4),
                                       "last50": round(float(np.mean(ver_losses[-50:])), 4)}},
    }
    import json

    (out / "card.json").write_text(json.dumps(card, indent=2) + "\n")
    return card
