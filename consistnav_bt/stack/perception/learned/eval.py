"""Scoring a detector against the segmentation: precision, recall, AP50, confusions, AUC, ECE.

Pure numpy over plain records, so any detector's output can be scored the same way and the
learned and simulated detectors compare row by row on the same frames.

Ground truth (:func:`ground_truth`): every instance visible in a frame, with its box and
visible area. Instances smaller than ``min_area`` pixels (by default 0.3% of the image, the
simulated detector's own ``min_area_frac``, below which neither detector is asked to see
anything) are *ignored*: a detection that matches one is neither a hit nor a false
positive.

Matching (:func:`match_frame`, COCO style at IoU 0.5): per category, detections in falling
score order each take the unmatched ground-truth box of that category with the highest box
IoU >= 0.5. A detection that matches nothing is a false positive.

- **AP50** per category: the area under the all-point interpolated precision-recall curve
  over every frame's detections of that category (VOC 2010+); **mAP50** the mean over the
  categories with at least one ground-truth instance.
- **precision** / **recall** per category at the detector's own operating point (every
  detection it returns).
- **confusions** within each look-alike group (:data:`~consistnav_bt.task.LOOKALIKE_GROUPS`):
  for each ground-truth instance of the group, the label of the highest-IoU detection
  (IoU >= 0.5) whose label is in the group, or ``missed``; rows are the true category.
- **ROC AUC** (Mann-Whitney) of an ITM-like score between target and look-alike examples,
  and the **expected calibration error** (10 equal-width bins) of a probability.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from consistnav_bt.task import CATEGORIES, LOOKALIKE_GROUPS

#: Ground truth smaller than this share of the image is ignored (module docstring).
MIN_AREA_FRAC = 0.003
IOU = 0.5


@dataclass
class GroundTruth:
    """One visible instance in one frame."""

    instance_id: int
    category: str
    box: tuple[int, int, int, int]
    area: int
    ignore: bool = False


@dataclass
class FrameResult:
    """A frame's ground truth and a detector's ``(category, score, box, itm)`` outputs."""

    truth: list[GroundTruth]
    detections: list[tuple[str, float, tuple[int, int, int, int], float]]
    target: str = ""
    matches: list[int] = field(default_factory=list)


def ground_truth(seg: np.ndarray, instances: dict[int, str],
                 min_area_frac: float = MIN_AREA_FRAC) -> list[GroundTruth]:
    """The visible instances of a frame, small ones flagged ``ignore``."""
    from scipy import ndimage

    labels = np.where(seg >= 0, seg.astype(np.int64) + 1, 0)
    out = []
    min_area = min_area_frac * seg.size
    for index, sl in enumerate(ndimage.find_objects(labels)):
        if sl is None or index not in instances:
            continue
        area = int((seg[sl] == index).sum())
        box = (sl[1].start, sl[0].start, sl[1].stop, sl[0].stop)
        out.append(GroundTruth(index, instances[index], box, area, area < min_area))
    return out


def box_iou(a, b) -> float:
    """IoU of two ``(x0, y0, x1, y1)`` boxes (inclusive-exclusive)."""
    ix = max(0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def match_frame(fr: FrameResult, iou: float = IOU) -> list[int]:
    """For each detection, the index of the ground truth it matched, -1 (false positive) or
    -2 (matched an ignored instance: not counted)."""
    out = [-1] * len(fr.detections)
    taken: set[int] = set()
    order = sorted(range(len(fr.detections)), key=lambda k: -fr.detections[k][1])
    for k in order:
        cat, _, box, _ = fr.detections[k]
        best, best_iou = -1, iou
        for g, gt in enumerate(fr.truth):
            if gt.category != cat or g in taken:
                continue
            v = box_iou(box, gt.box)
            if v >= best_iou:
                best, best_iou = g, v
        if best >= 0:
            taken.add(best)
            out[k] = -2 if fr.truth[best].ignore else best
    fr.matches = out
    return out


def average_precision(scores: np.ndarray, hits: np.ndarray, positives: int) -> float:
    """All-point interpolated AP of detections ``scores`` with hit flags, ``positives`` truths."""
    if positives == 0:
        return float("nan")
    if len(scores) == 0:
        return 0.0
    order = np.argsort(-scores, kind="stable")
    tp = np.cumsum(hits[order])
    fp = np.cumsum(~hits[order])
    recall = tp / positives
    precision = tp / np.maximum(tp + fp, 1)
    r = np.concatenate([[0.0], recall, [recall[-1]]])
    p = np.concatenate([[1.0], precision, [0.0]])
    p = np.maximum.accumulate(p[::-1])[::-1]
    return float(np.sum((r[1:] - r[:-1]) * p[1:]))


def detection_metrics(frames: list[FrameResult]) -> dict:
    """Per-category precision, recall and AP50, and mAP50 (module docstring)."""
    per: dict[str, dict] = {}
    for fr in frames:
        if not fr.matches and fr.detections:
            match_frame(fr)
    for cat in CATEGORIES:
        positives = sum(1 for fr in frames for gt in fr.truth if gt.category == cat and not gt.ignore)
        scores, hits = [], []
        for fr in frames:
            for (c, s, _, _), m in zip(fr.detections, fr.matches):
                if c == cat and m != -2:
                    scores.append(s)
                    hits.append(m >= 0)
        scores_a, hits_a = np.asarray(scores, float), np.asarray(hits, bool)
        tp = int(hits_a.sum())
        per[cat] = {"instances": positives, "detections": len(scores), "true_positives": tp,
                    "precision": tp / len(scores) if scores else None,
                    "recall": tp / positives if positives else None,
                    "ap50": None if positives == 0 else average_precision(scores_a, hits_a, positives)}
    aps = [v["ap50"] for v in per.values() if v["ap50"] is not None]
    return {"mAP50": float(np.mean(aps)) if aps else 0.0, "categories": per}


def group_confusions(frames: list[FrameResult], iou: float = IOU) -> dict:
    """``{group: {true: {label or 'missed': count}}}`` inside each look-alike group."""
    out = {}
    for group in LOOKALIKE_GROUPS:
        members = sorted(group)
        table = {t: {**{m: 0 for m in members}, "missed": 0} for t in members}
        for fr in frames:
            for gt in fr.truth:
                if gt.ignore or gt.category not in group:
                    continue
                best, best_iou = "missed", iou
                for c, _, box, _ in fr.detections:
                    if c in group:
                        v = box_iou(box, gt.box)
                        if v >= best_iou:
                            best, best_iou = c, v
                table[gt.category][best] += 1
        out["/".join(members)] = table
    return out


def roc_auc(scores, labels) -> float | None:
    """Probability that a random positive outscores a random negative (ties count half)."""
    s, y = np.asarray(scores, float), np.asarray(labels, bool)
    pos, neg = s[y], s[~y]
    if len(pos) == 0 or len(neg) == 0:
        return None
    ranks = _ranks(np.concatenate([pos, neg]))
    return float((ranks[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def _ranks(x: np.ndarray) -> np.ndarray:
    order = np.argsort(x, kind="stable")
    ranks = np.empty(len(x))
    sx = x[order]
    i = 0
    while i < len(x):
        j = i
        while j + 1 < len(x) and sx[j + 1] == sx[i]:
            j += 1
        ranks[order[i:j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    return ranks


def expected_calibration_error(probs, labels, bins: int = 10) -> float | None:
    """ECE: the bin-weighted mean |accuracy - confidence| of a binary probability."""
    p, y = np.asarray(probs, float), np.asarray(labels, float)
    if len(p) == 0:
        return None
    idx = np.minimum((p * bins).astype(int), bins - 1)
    err = 0.0
    for b in range(bins):
        sel = idx == b
        if sel.any():
            err += sel.mean() * abs(y[sel].mean() - p[sel].mean())
    return float(err)


def itm_pairs(frames: list[FrameResult]) -> tuple[list[float], list[bool]]:
    """``(itm, is_target)`` of detections matched to a target or a look-alike of the frame's
    target (the verified gate's question: is this candidate the target?)."""
    from consistnav_bt.task import lookalike_group

    scores, labels = [], []
    for fr in frames:
        group = lookalike_group(fr.target)
        for (_, _, _, itm), m in zip(fr.detections, fr.matches):
            if m >= 0 and fr.truth[m].category in group:
                scores.append(float(itm))
                labels.append(fr.truth[m].category == fr.target)
    return scores, labels
