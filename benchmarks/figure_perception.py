"""The picture of docs/stack.md's "Perception": one instance over a walk, two noise shapes.

The studio's armchair (a look-alike of the target "sofa") is watched from a walk around it
(96 frames on an arc in front of it, 1.2-2.6 m away, always facing it), rendered by
pybullet, and fed frame by frame to two simulated detectors with the same seed: the
independent model (the defaults) and a persistent setting (``--persistent``, by default
``correlation 0.9, itm_instance_noise 0.05, fp_anchors_per_room 3``; an illustration, not
the calibrated values). Per frame it plots the armchair's label (or a miss), its score and
ITM, and the false positives (sporadic and anchored), with the frames shaded by the
(view sector, distance band) the armchair is seen from; on the left, the walk and the
anchors on the studio's plan. It prints, per detector, how often the armchair was called
"sofa", the frame-count majority label, and in how many of ``--seeds`` seeds some view key
of the walk calls it "sofa" persistently.

    .venv/bin/python -m benchmarks.figure_perception [--seed 5] [--out docs/img/perception_consistency.png]
"""

from __future__ import annotations

import argparse
import json
import math
from collections import Counter

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches as mpatches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from consistnav_bt.interfaces import Observation  # noqa: E402
from consistnav_bt.paths import builtin  # noqa: E402
from consistnav_bt.sim.spec import load_spec  # noqa: E402
from consistnav_bt.sim.topdown import draw_scene  # noqa: E402
from consistnav_bt.sim.world import PyBulletWorld  # noqa: E402
from consistnav_bt.stack.navigation import NavigationStack  # noqa: E402
from consistnav_bt.stack.perception.noise import NoiseModel  # noqa: E402

TARGET = "sofa"
WATCHED = "armchair"
PERSISTENT = {"correlation": 0.9, "itm_instance_noise": 0.05, "fp_anchors_per_room": 3.0}
LABELS = ("sofa", "bed", "bench", "armchair")
COLOURS = {"sofa": "#d62728", "bed": "#9467bd", "bench": "#8c564b", "armchair": "#1f77b4"}


def walk(world, centre, frames: int = 96) -> list[np.ndarray]:
    """Poses on an arc in front of ``centre`` (its +x side), facing it; invalid spots skipped."""
    poses = []
    for k in range(frames):
        t = k / (frames - 1)
        ang = math.radians(-60.0 + 120.0 * t)
        r = 1.9 + 0.7 * math.sin(2.0 * math.pi * t * 1.5)
        while r > 1.0:
            xy = np.array([centre[0] + r * math.cos(ang), centre[1] + r * math.sin(ang)])
            if world.is_valid_position(xy):
                poses.append(np.array([xy[0], xy[1], math.atan2(centre[1] - xy[1], centre[0] - xy[0])]))
                break
            r -= 0.1
    return poses


def run(world, poses, knobs: dict, seed: int, iid: int) -> dict:
    """Per frame: the watched instance's label/score/ITM (None if missed), FPs, view key."""
    stack = NavigationStack.for_world(world, noise=knobs, seed=seed)
    det = stack.detector
    out = {"label": [], "score": [], "itm": [], "sporadic": [], "anchored": [], "key": [], "anchors": det.anchors}
    for pose in poses:
        rgb, depth, seg = world.render(pose)
        obs = Observation(rgb=rgb, depth=depth, seg=seg, pose=pose, info={"true_pose": pose})
        dets = stack.perceive(obs, TARGET)
        mine = [d for d in dets if d.instance_id == iid]
        out["label"].append(mine[0].category if mine else None)
        out["score"].append(mine[0].score if mine else None)
        out["itm"].append(mine[0].itm if mine else None)
        fps = sum(d.instance_id == -1 for d in dets)
        out["anchored"].append(len(det.last_anchors))
        out["sporadic"].append(fps - len(det.last_anchors))
        view = next((v for v in det.last_views if v.instance_id == iid), None)
        out["key"].append(det.view_key(view, pose, world.camera) if view is not None else None)
    return out


def summary(r: dict) -> dict:
    labels = [x for x in r["label"] if x is not None]
    counts = Counter(labels)
    return {"frames": len(r["label"]), "detected": len(labels),
            "called_sofa": round(counts[TARGET] / max(1, len(labels)), 3),
            "majority": counts.most_common(1)[0][0] if counts else None,
            "anchored_fp_frames": sum(1 for a in r["anchored"] if a),
            "sporadic_fp_frames": sum(1 for a in r["sporadic"] if a)}


def _shade(ax, keys) -> None:
    """Alternate grey bands where the (sector, band) key changes."""
    start, shade = 0, False
    for k in range(1, len(keys) + 1):
        if k == len(keys) or keys[k] != keys[start]:
            if shade:
                ax.axvspan(start - 0.5, k - 0.5, color="#000000", alpha=0.06, lw=0)
            shade, start = not shade, k


def draw(spec, poses, runs: dict, out: str, seed: int, persistent: NoiseModel) -> None:
    fig = plt.figure(figsize=(15, 8.2))
    gs = fig.add_gridspec(3, 3, width_ratios=[1.05, 1.4, 1.4], hspace=0.35, wspace=0.25)
    top = fig.add_subplot(gs[:, 0])
    draw_scene(top, spec)
    xy = np.array([p[:2] for p in poses])
    top.plot(xy[:, 0], xy[:, 1], "-", color="#444444", lw=0.8, zorder=8)
    top.scatter(xy[:, 0], xy[:, 1], c=np.arange(len(xy)), cmap="viridis", s=10, zorder=9, label="walk (frame colour)")
    for a in runs["persistent"]["anchors"]:
        x, y, _ = a.xyz
        fov = persistent.fp_anchor_fov_deg
        top.add_patch(mpatches.Wedge((x, y), persistent.fp_anchor_range, math.degrees(a.facing) - fov / 2,
                                     math.degrees(a.facing) + fov / 2, color="#ff7f0e", alpha=0.12, zorder=2))
        top.scatter([x], [y], marker="*", s=90, color="#ff7f0e", edgecolor="k", zorder=10)
    top.scatter([], [], marker="*", s=90, color="#ff7f0e", edgecolor="k", label="FP anchor (persistent run)")
    top.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=7)
    top.set_title(f"studio: the walk around the armchair, seed {seed}", fontsize=9)
    frames = np.arange(len(poses))
    for col, (name, r) in enumerate(runs.items(), start=1):
        s = summary(r)
        ax = fig.add_subplot(gs[0, col])
        _shade(ax, r["key"])
        for lab in LABELS:
            f = [i for i, x in enumerate(r["label"]) if x == lab]
            ax.scatter(f, [LABELS.index(lab)] * len(f), s=14, color=COLOURS[lab], zorder=3)
        miss = [i for i, x in enumerate(r["label"]) if x is None]
        ax.scatter(miss, [-1] * len(miss), marker="x", s=10, color="#999999", zorder=3)
        ax.set_yticks(range(-1, len(LABELS)), ["missed"] + list(LABELS), fontsize=8)
        ax.set_xlim(-0.5, len(poses) - 0.5)
        ax.set_title(f"{name}: the armchair's label per frame\n(called '{TARGET}' in {100 * s['called_sofa']:.0f}% of "
                     f"{s['detected']} detections; frame majority: {s['majority']})", fontsize=9)
        ax2 = fig.add_subplot(gs[1, col])
        _shade(ax2, r["key"])
        sc = [np.nan if v is None else v for v in r["score"]]
        it = [np.nan if v is None else v for v in r["itm"]]
        ax2.plot(frames, sc, "o", ms=3, color="#2ca02c", label="score")
        ax2.plot(frames, it, "s", ms=3, color="#ff7f0e", label="ITM")
        ax2.axhline(0.32, color="#d62728", lw=0.8, ls="--", label="mean ITM of a true sofa")
        ax2.axhline(0.24, color="#1f77b4", lw=0.8, ls=":", label="mean ITM of a look-alike")
        ax2.set_ylim(0, 1)
        ax2.set_xlim(-0.5, len(poses) - 0.5)
        ax2.legend(fontsize=7, loc="upper right", ncol=2)
        ax2.set_title("its score and ITM when detected", fontsize=9)
        ax3 = fig.add_subplot(gs[2, col])
        ax3.bar(frames, r["sporadic"], color="#7f7f7f", label="sporadic")
        ax3.bar(frames, r["anchored"], bottom=r["sporadic"], color="#ff7f0e", label="anchored")
        ax3.set_xlim(-0.5, len(poses) - 0.5)
        ax3.set_ylim(0, max(2, max(a + b for a, b in zip(r["sporadic"], r["anchored"])) + 0.5))
        ax3.set_xlabel("frame (grey bands: the (view sector, distance band) it is seen from)", fontsize=8)
        ax3.legend(fontsize=7, loc="upper right")
        ax3.set_title("false positives in the frame", fontsize=9)
    fig.savefig(out, dpi=110, bbox_inches="tight")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=5, help="the episode seed of the picture (5 shows both "
                    "a persistent confusion and anchors on the walk; see the printed counts for how common)")
    ap.add_argument("--seeds", type=int, default=20, help="seeds to count persistent 'sofa' keys over")
    ap.add_argument("--persistent", type=json.loads, default=PERSISTENT, help="JSON perception knobs")
    ap.add_argument("--out", default="docs/img/perception_consistency.png")
    args = ap.parse_args(argv)
    spec = load_spec(builtin("scenes") / "specs" / "studio.yaml")
    iid = next(o.instance_id for o in spec.objects if o.category == WATCHED)
    with PyBulletWorld(spec) as world:
        poses = walk(world, spec.object(iid).center)
        runs = {"independent (correlation 0)": run(world, poses, {}, args.seed, iid),
                "persistent": run(world, poses, args.persistent, args.seed, iid)}
        draw(spec, poses, runs, args.out, args.seed, NoiseModel.from_mapping(args.persistent))
        sofa_seeds = anchor_seeds = 0
        for s in range(args.seeds):
            r = run(world, poses, {**args.persistent, "correlation": 1.0}, s, iid)
            sofa_seeds += any(lab == TARGET for lab in r["label"])
            anchor_seeds += any(r["anchored"])
    print(json.dumps({name: summary(r) for name, r in runs.items()}, indent=1))
    print(f"of seeds 0-{args.seeds - 1} (persistent knobs, correlation 1): some view key of the walk calls the "
          f"armchair '{TARGET}' in {sofa_seeds}; an anchor fires on the walk in {anchor_seeds}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
