"""Statistics over finished records: where the failed stops landed, and paired comparisons.

Two questions ``consistnav-bt report`` answers from ``episodes.jsonl`` alone:

- **Where did the failures stop?** (:func:`stop_mix`) DESIGN.md's calibration rule asks that
  a third or more of the non-executive baseline's failures be STOPs on a look-alike or a
  false positive. Each failed record falls in one of :data:`STOP_KINDS`, from the object
  nearest its stop (``evidence.stop_nearest``, ground truth the executive never saw).
- **Did tree B beat tree A on the same episodes?** (:func:`paired`) Two runs of one suite
  share their episodes; the episodes only one of them solves decide, by the exact McNemar
  test (:func:`mcnemar_exact`), whether a difference in SR could be chance.
- **By how much, and how sure?** (:func:`bootstrap_intervals`) The SR and SPL differences
  B - A come with paired bootstrap 95% intervals: the shared episodes are resampled with
  replacement 10,000 times (numpy, seed 0, so the same records always give the same
  interval), each resample's mean difference is computed, and the interval is the middle
  95% of those means. Resampling *episodes* (not each run apart) keeps the pairing: an
  episode that is hard for both trees moves both runs' scores together.

Everything here is a pure function of records (dicts as :mod:`consistnav_bt.trials.record`
writes them); error records are left out, as in the summary.
"""

from __future__ import annotations

import math
import statistics
from collections import Counter

import numpy as np

from consistnav_bt.task import lookalike_group

#: Bootstrap resamples, generator seed and level of every interval :func:`paired` reports.
BOOTSTRAP_RESAMPLES = 10_000
BOOTSTRAP_SEED = 0
BOOTSTRAP_LEVEL = 0.95
_CHUNK = 1_000  # resamples drawn at a time (bounds memory at 1,000 x episodes indices)

#: The kinds of failed episode, by how it ended.
STOP_KINDS: tuple[str, ...] = (
    "stop_lookalike",         # STOP nearest a look-alike of the target (sofa for bed, ...)
    "stop_other_object",      # STOP nearest some other object: a false positive projected there
    "stop_empty",             # STOP far from every object, frontiers left: a false positive
    "stop_short_of_target",   # STOP nearest the true target, but not within success distance
    "give_up",                # STOP far from every object with no frontier left
    "no_stop",                # the step budget ran out
)

#: The kinds that count as "stopped on a look-alike or a false positive" (DESIGN.md).
WRONG_STOPS: frozenset[str] = frozenset({"stop_lookalike", "stop_other_object", "stop_empty"})


def _finished(records: list[dict]) -> list[dict]:
    return [r for r in records if not r.get("error")]


def stop_kind(record: dict) -> str:
    """How a failed episode ended: one of :data:`STOP_KINDS`."""
    if not record.get("stopped"):
        return "no_stop"
    evidence = record.get("evidence") or {}
    nearest = evidence.get("stop_nearest")
    if nearest is None:
        return "give_up" if evidence.get("frontiers_remaining") == 0 else "stop_empty"
    if nearest.get("is_target"):
        return "stop_short_of_target"
    if nearest.get("category") in lookalike_group(record["target"]):
        return "stop_lookalike"
    return "stop_other_object"


def stop_mix(records: list[dict]) -> dict:
    """The failed episodes by :func:`stop_kind`, and the share of wrong stops among them.

    Returns ``{"episodes", "failures", "kinds": {kind: count}, "wrong_stops",
    "wrong_stop_share"}``; the share is None when nothing failed.
    """
    done = _finished(records)
    failed = [r for r in done if not r.get("success")]
    kinds = Counter(stop_kind(r) for r in failed)
    wrong = sum(kinds[k] for k in WRONG_STOPS)
    return {
        "episodes": len(done),
        "failures": len(failed),
        "kinds": {k: kinds.get(k, 0) for k in STOP_KINDS},
        "wrong_stops": wrong,
        "wrong_stop_share": wrong / len(failed) if failed else None,
    }


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value for ``only_a`` against ``only_b`` discordant episodes.

    Under the null hypothesis each discordant episode is a fair coin: the p-value is twice
    the binomial tail of the smaller count, capped at 1.
    """
    n = only_a + only_b
    if n == 0:
        return 1.0
    k = min(only_a, only_b)
    tail = sum(math.comb(n, j) for j in range(k + 1)) / 2 ** n
    return min(1.0, 2.0 * tail)


def bootstrap_intervals(diffs, resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED,
                        level: float = BOOTSTRAP_LEVEL) -> list[tuple[float, float]] | None:
    """Paired bootstrap percentile intervals of the mean of each column of ``diffs``.

    ``diffs`` is ``(episodes, k)`` (or ``(episodes,)`` for one column): per episode, B's
    value minus A's (success 1/0, SPL). Each of ``resamples`` resamples draws ``episodes``
    rows with replacement (the *same* rows for every column, so SR and SPL are resampled
    together) and takes the column means; the interval of a column is the
    ``(1 - level) / 2`` and ``(1 + level) / 2`` percentiles of its means (numpy's linear
    interpolation). A fixed ``seed`` makes it a function of the data: the same records give
    the same interval on every machine. ``None`` for no episodes; ``[c, c]`` when every
    episode has the same difference ``c`` (all-equal runs give ``[0, 0]``).

    >>> bootstrap_intervals([0.0, 0.0, 0.0])
    [(0.0, 0.0)]
    """
    d = np.asarray(diffs, dtype=float)
    if d.ndim == 1:
        d = d[:, None]
    n = d.shape[0]
    if n == 0:
        return None
    rng = np.random.default_rng(seed)
    means = np.empty((resamples, d.shape[1]))
    for start in range(0, resamples, _CHUNK):
        k = min(_CHUNK, resamples - start)
        means[start:start + k] = d[rng.integers(0, n, size=(k, n))].mean(axis=1)
    tail = 50.0 * (1.0 - level)
    lo, hi = np.percentile(means, [tail, 100.0 - tail], axis=0)
    # rounded, so a float sum's last bits (and -0.0) never show as a difference
    return [(round(float(a), 12) + 0.0, round(float(b), 12) + 0.0) for a, b in zip(lo, hi)]


def paired(a: list[dict], b: list[dict]) -> dict:
    """Compare run B with run A over the episodes both finished.

    Returns the counts ``episodes``, ``both``, ``only_a``, ``only_b``, ``neither``, the exact
    McNemar ``p``; each run's ``sr`` and ``spl`` over the shared episodes (``(A, B)``), the
    differences ``sr_diff`` and ``spl_diff`` (B - A, fractions) with their paired bootstrap
    95% intervals ``sr_ci`` and ``spl_ci`` (:func:`bootstrap_intervals`; ``None`` without
    shared episodes); on the episodes both solved the median ``steps`` and mean
    ``path_length`` and ``spl`` of each (``None`` when they share no success); plus each
    run's wrong stops and budget exhaustions over the shared episodes.
    """
    ra = {r["episode_id"]: r for r in _finished(a)}
    rb = {r["episode_id"]: r for r in _finished(b)}
    ids = sorted(set(ra) & set(rb))
    both = [i for i in ids if ra[i]["success"] and rb[i]["success"]]
    only_a = sum(1 for i in ids if ra[i]["success"] and not rb[i]["success"])
    only_b = sum(1 for i in ids if rb[i]["success"] and not ra[i]["success"])

    def on_both(run: dict, field: str, how) -> float | None:
        return how(run[i][field] for i in both) if both else None

    def wrong(run: dict) -> int:
        return sum(1 for i in ids if not run[i]["success"] and stop_kind(run[i]) in WRONG_STOPS)

    def scores(run: dict) -> np.ndarray:
        return np.array([[1.0 if run[i]["success"] else 0.0, float(run[i].get("spl") or 0.0)]
                         for i in ids], dtype=float).reshape(len(ids), 2)

    sa, sb = scores(ra), scores(rb)
    cis = bootstrap_intervals(sb - sa)

    def mean(col: np.ndarray) -> float | None:
        return round(float(col.mean()), 12) + 0.0 if col.size else None

    return {
        "episodes": len(ids),
        "both": len(both),
        "only_a": only_a,
        "only_b": only_b,
        "neither": len(ids) - len(both) - only_a - only_b,
        "p": mcnemar_exact(only_a, only_b),
        "sr": (mean(sa[:, 0]), mean(sb[:, 0])),
        "spl": (mean(sa[:, 1]), mean(sb[:, 1])),
        "sr_diff": mean(sb[:, 0] - sa[:, 0]),
        "sr_ci": cis[0] if cis else None,
        "spl_diff": mean(sb[:, 1] - sa[:, 1]),
        "spl_ci": cis[1] if cis else None,
        "median_steps": (on_both(ra, "steps", statistics.median), on_both(rb, "steps", statistics.median)),
        "mean_path_length": (on_both(ra, "path_length", statistics.fmean),
                             on_both(rb, "path_length", statistics.fmean)),
        "mean_spl": (on_both(ra, "spl", statistics.fmean), on_both(rb, "spl", statistics.fmean)),
        "wrong_stops": (wrong(ra), wrong(rb)),
        "no_stop": (sum(1 for i in ids if not ra[i].get("stopped")),
                    sum(1 for i in ids if not rb[i].get("stopped"))),
    }
