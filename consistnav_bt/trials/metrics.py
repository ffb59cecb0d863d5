"""SR, SPL and the failure-cause fractions, eq. (exp_metrics), over episode records.

.. math::

    SR = \\frac{1}{N}\\sum_i s_i, \\qquad
    SPL = \\frac{1}{N}\\sum_i s_i \\frac{l_i^\\star}{\\max(l_i, l_i^\\star)}

with ``s_i`` the record's ``success``, ``l_i`` its ``path_length`` and ``l*_i`` its
``geodesic``.

**How errors count.** An error record (an episode that raised, or whose worker died) is a
fault of the software, not an outcome of the navigation: it is counted in ``errors`` and
left out of N. So ``sr``, ``spl`` and the ``failure_causes`` fractions are over the
``episodes - errors`` finished, non-error episodes, and the fractions sum to 1 over them.
With no such episode they are null. A run with errors says so in ``summary.json``; do not
compare its SR with a clean run's without looking at them.
"""

from __future__ import annotations

from collections import Counter, defaultdict

from consistnav_bt.trials.causes import CAUSES
from consistnav_bt.trials.record import is_error


def episode_spl(success: bool, path_length: float, geodesic: float | None) -> float:
    """One episode's term of eq. (exp_metrics): ``s * l* / max(l, l*)``.

    A success with ``l* = 0`` (the start is a view point) scores 1; a failure scores 0.
    """
    if not success:
        return 0.0
    if geodesic is None:
        return 0.0
    denom = max(float(path_length), float(geodesic))
    return 1.0 if denom <= 0.0 else float(geodesic) / denom


def valid(records: list[dict]) -> list[dict]:
    """The finished, non-error records: the N of eq. (exp_metrics)."""
    return [r for r in records if not is_error(r)]


def success_rate(records: list[dict]) -> float | None:
    """SR over the non-error records (None when there are none)."""
    ok = valid(records)
    return sum(bool(r["success"]) for r in ok) / len(ok) if ok else None


def spl(records: list[dict]) -> float | None:
    """SPL over the non-error records (None when there are none)."""
    ok = valid(records)
    if not ok:
        return None
    return sum(episode_spl(bool(r["success"]), r.get("path_length") or 0.0, r.get("geodesic"))
               for r in ok) / len(ok)


def cause_fractions(records: list[dict]) -> dict[str, float | None]:
    """The six causes' shares of the non-error records, in :data:`CAUSES` order."""
    ok = valid(records)
    counts = Counter(r.get("failure_cause") for r in ok)
    unknown = set(counts) - set(CAUSES)
    if unknown:
        raise ValueError(f"records carry unknown failure causes: {sorted(map(str, unknown))}")
    return {c: (counts.get(c, 0) / len(ok) if ok else None) for c in CAUSES}


def summarize(records: list[dict], tree: str, suite: str) -> dict:
    """``summary.json``, exactly DESIGN.md's shape::

        {"tree", "suite", "episodes", "errors", "sr", "spl", "failure_causes": {six}}

    ``episodes`` counts every finished episode, errors included.
    """
    return {
        "tree": tree,
        "suite": suite,
        "episodes": len(records),
        "errors": sum(is_error(r) for r in records),
        "sr": success_rate(records),
        "spl": spl(records),
        "failure_causes": cause_fractions(records),
    }


def per_category(records: list[dict]) -> dict[str, dict]:
    """``{target: {"episodes", "sr", "spl"}}`` over the non-error records, sorted by target."""
    groups: dict[str, list[dict]] = defaultdict(list)
    for r in valid(records):
        groups[r["target"]].append(r)
    return {t: {"episodes": len(rs), "sr": success_rate(rs), "spl": spl(rs)}
            for t, rs in sorted(groups.items())}
