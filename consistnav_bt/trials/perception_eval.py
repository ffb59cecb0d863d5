"""``perception eval``: a detector scored on the frames a trial's camera sees.

For the first N episodes of a suite's plan (:func:`~consistnav_bt.trials.plan.plan_trial`:
the same scenes, starts and targets a trial runs), :func:`~consistnav_bt.sim.dataset.episode_frames`
renders the view along each episode's shortest path, with the trial's light and colours.
A detector runs on every frame with the episode's target as its prompt, and
:mod:`consistnav_bt.stack.perception.learned.eval` scores it against the segmentation.

``--detector learned`` (default) is the shipped :class:`LearnedDetector`; ``simulated`` is
:class:`SimulatedDetector` with the suite's ``perception:`` knobs, seeded by each episode's
seed, so both are scored on the same frames. The learned one also reports its verifier
alone, on the ground-truth crops of the target's look-alike group (ROC AUC and calibration).

:func:`check_frames` is the fixed small set of unseen frames the tests and the model card
use (:data:`CHECK_SCENES`, apartments no suite uses).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from consistnav_bt.interfaces import CameraSpec, Observation
from consistnav_bt.stack.perception.learned import eval as metrics
from consistnav_bt.task import lookalike_group

#: The model card's check set: generated apartments no suite uses (nor the training set).
CHECK_SCENES = (9001, 9002, 9003)
CHECK_EPISODES_PER_SCENE = 2
CHECK_MAX_FRAMES = 20


def suite_episodes(suite, limit: int | None = None) -> list[tuple[Any, Any, int]]:
    """``(scene_spec, episode_spec, seed)`` of the plan's first ``limit`` episodes."""
    from consistnav_bt.trials.plan import plan_trial

    return [(t.scene_spec, t.spec, t.seed) for t in plan_trial(suite, limit=limit)]


def check_episodes() -> list[tuple[Any, Any, int]]:
    """The check set's episodes (module docstring), deterministic."""
    from consistnav_bt.sim.episodes import sample_episodes
    from consistnav_bt.sim.generator import generate

    out = []
    for s in CHECK_SCENES:
        spec = generate(s)
        out += [(spec, e, s * 100 + k) for k, e in enumerate(sample_episodes(spec, CHECK_EPISODES_PER_SCENE, s))]
    return out


def make_detector(kind: str, weights: str | None, spec, perception: dict, seed: int):
    """The detector to score: the learned one (shared), or a simulated one for this episode."""
    if kind == "learned":
        from consistnav_bt.stack.perception.learned.detector import LearnedDetector

        return LearnedDetector(weights)
    from consistnav_bt.stack.perception.noise import NoiseModel
    from consistnav_bt.stack.perception.simulated import SimulatedDetector

    knobs = {k: v for k, v in (perception or {}).items() if k != "detector"}
    return SimulatedDetector({o.instance_id: o.category for o in spec.objects},
                             NoiseModel.from_mapping(knobs), seed=seed)


def evaluate(episodes: list[tuple[Any, Any, int]], kind: str = "learned", weights: str | None = None,
             perception: dict | None = None, max_frames: int = 40) -> dict:
    """Score detector ``kind`` on the frames of ``episodes``; the report (module docstring)."""
    from consistnav_bt.sim.dataset import episode_frames
    from consistnav_bt.sim.grid import NavGrid

    camera = CameraSpec()
    results: list[metrics.FrameResult] = []
    crops: list[tuple[float, bool]] = []
    seconds, frames, grids = 0.0, 0, {}
    learned = None
    for spec, episode, seed in episodes:
        grid = grids.setdefault(spec.hash(), NavGrid.from_spec(spec))
        det = make_detector(kind, weights, spec, perception or {}, seed)
        learned = det if kind == "learned" else None
        for f in episode_frames(spec, episode, grid, max_frames=max_frames, camera=camera):
            obs = Observation(rgb=f.rgb, depth=f.depth, seg=f.seg, pose=f.pose)
            t0 = time.perf_counter()
            found = det.detect(obs, camera, episode.target)
            seconds += time.perf_counter() - t0
            frames += 1
            truth = metrics.ground_truth(f.seg, f.instances)
            results.append(metrics.FrameResult(
                truth, [(d.category, float(d.score), tuple(int(v) for v in d.box), float(d.itm)) for d in found],
                target=episode.target))
            if learned is not None:
                crops += _verifier_examples(learned, f.rgb, truth, episode.target)
    report = metrics.detection_metrics(results)
    scores, labels = metrics.itm_pairs(results)
    report.update({
        "detector": kind, "episodes": len(episodes), "frames": frames,
        "ms_per_frame": 1000.0 * seconds / max(1, frames),
        "confusions": metrics.group_confusions(results),
        "itm": {"auc": metrics.roc_auc(scores, labels), "pairs": len(scores),
                "what": "ITM of detections matched to the target or a look-alike of it"},
    })
    if learned is not None:
        p = [c[0] for c in crops]
        y = [c[1] for c in crops]
        report["verifier"] = {"auc": metrics.roc_auc(p, y), "ece": metrics.expected_calibration_error(p, y),
                              "crops": len(crops), "targets": int(sum(y)),
                              "what": "P(target) of ground-truth crops of the target's look-alike group"}
        report["weights"] = {k: v["sha256"][:12] for k, v in learned.card["files"].items()}
    return report


def _verifier_examples(det, rgb: np.ndarray, truth, target: str) -> list[tuple[float, bool]]:
    from consistnav_bt.stack.perception.learned.dataset import MIN_CROP_AREA
    from consistnav_bt.stack.perception.learned.models import CLASSES

    group = lookalike_group(target)
    gts = [g for g in truth if not g.ignore and g.category in group and g.area >= MIN_CROP_AREA]
    if not gts:
        return []
    p = det.verify(rgb, [g.box for g in gts])[:, CLASSES.index(target)]
    return [(float(q), g.category == target) for q, g in zip(p, gts)]


def evaluate_suite(suite, limit: int | None, kind: str, weights: str | None) -> dict:
    """:func:`evaluate` on the suite's first ``limit`` episodes, with the suite's knobs."""
    report = evaluate(suite_episodes(suite, limit), kind, weights, dict(suite.perception))
    report["suite"] = suite.name
    return report


def check_summary(report: dict) -> dict:
    """What the model card records of a check-set report (the tests compare against it)."""
    return {"scenes": list(CHECK_SCENES), "episodes_per_scene": CHECK_EPISODES_PER_SCENE,
            "max_frames": CHECK_MAX_FRAMES, "frames": report["frames"],
            "mAP50": round(report["mAP50"], 4),
            "ap50": {c: round(v["ap50"], 4) for c, v in report["categories"].items() if v["ap50"] is not None},
            "verifier_auc": None if report["verifier"]["auc"] is None else round(report["verifier"]["auc"], 4)}


def headline(report: dict) -> dict:
    """What the model card records of a suite report: mAP50, per-category figures, AUC, ECE."""
    r = {"episodes": report["episodes"], "frames": report["frames"], "mAP50": round(report["mAP50"], 4),
         "ms_per_frame": round(report["ms_per_frame"], 2),
         "categories": {c: {k: (None if v[k] is None else round(v[k], 4)) for k in ("precision", "recall", "ap50")}
                        for c, v in report["categories"].items()},
         "itm_auc": report["itm"]["auc"], "confusions": report["confusions"]}
    if "verifier" in report:
        r["verifier"] = {k: report["verifier"][k] for k in ("auc", "ece", "crops")}
    return r


def _num(v, fmt: str = ".3f") -> str:
    return "-" if v is None else format(v, fmt)


def format_report(r: dict) -> str:
    """The report as text: the per-category table, confusions, ITM/verifier, speed."""
    lines = [f"{r['detector']} detector on {r.get('suite', 'check set')}: {r['episodes']} episodes, "
             f"{r['frames']} frames", "",
             f"{'category':<12} {'truth':>6} {'dets':>6} {'precision':>9} {'recall':>7} {'AP50':>6}"]
    for cat, v in r["categories"].items():
        lines.append(f"{cat:<12} {v['instances']:>6} {v['detections']:>6} {_num(v['precision']):>9} "
                     f"{_num(v['recall']):>7} {_num(v['ap50']):>6}")
    lines += [f"{'mAP50':<12} {r['mAP50']:.3f}", "", "look-alike confusions (rows: true, columns: label)"]
    for group, table in r["confusions"].items():
        cols = list(next(iter(table.values())))
        lines.append("  " + f"{'':<12}" + "".join(f"{c:>12}" for c in cols))
        for true, row in table.items():
            lines.append("  " + f"{true:<12}" + "".join(f"{row[c]:>12}" for c in cols))
        lines.append("")
    lines.append(f"ITM AUC target vs look-alike (matched detections): {_num(r['itm']['auc'])} "
                 f"({r['itm']['pairs']} pairs)")
    if "verifier" in r:
        v = r["verifier"]
        lines.append(f"verifier on ground-truth crops: AUC {_num(v['auc'])}, ECE {_num(v['ece'])} "
                     f"({v['crops']} crops, {v['targets']} of the target)")
    lines.append(f"ms per frame: {r['ms_per_frame']:.2f}")
    return "\n".join(lines)
