"""Reports over run folders: the paper's Table 2 layout, run comparisons, the cause chart.

- :func:`ablation_rows` / :func:`ablation_markdown`: Table 2 ("Executive ablation"): one
  row per variant with its PCM / FSEC / SAAC marks, SR and SPL in percent.
- :func:`comparison_markdown`: any runs side by side: episodes, errors, SR, SPL and the six
  cause fractions; then SR per target category (:func:`consistnav_bt.trials.metrics.per_category`).
- :func:`cause_chart`: the failure-cause figure: one horizontal bar per run, stacked by the
  six outcomes in the paper's order, each segment labelled with its percentage.
- :func:`write_report`: all of it for a list of run folders, as ``report.md``,
  ``report.json`` and ``failure_causes.png``.

Numbers come from the records (``episodes.jsonl``), recomputed with the metrics module, so a
partial run (killed, not yet resumed) reports what it has, and says how many episodes that is.
Records are checked as they are read (:func:`consistnav_bt.trials.record.check_record`), so a
``"success": "yes"`` is refused with its place, not counted. Errors are counted apart from
SR and SPL; the Errors column says how many ran past ``--episode-timeout`` (:func:`errors_cell`)
and ``report.json`` has each run's ``error_kinds``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from consistnav_bt.outputs import check_output_dir
from consistnav_bt.trials import analysis
from consistnav_bt.trials import commit as commits
from consistnav_bt.trials.causes import CAUSES, LABELS
from consistnav_bt.trials.metrics import per_category, summarize
from consistnav_bt.trials.record import EPISODE_TIMEOUT, error_kind
from consistnav_bt.trials.store import load_run, write_json_atomic


@dataclass(frozen=True)
class Variant:
    """A row of Table 2: the tree file and which executive components it has (``None`` for
    a peer, a tree built without the paper's components: its marks read ``-``)."""

    key: str
    label: str
    tree: str
    pcm: bool | None
    fsec: bool | None
    saac: bool | None

    @property
    def is_peer(self) -> bool:
        return self.pcm is None


#: The paper's Table 2, in its order; ``tree`` is resolved under ``trees/``.
ABLATION: tuple[Variant, ...] = (
    Variant("non_executive", "Non-executive baseline", "ablation/non_executive.yaml",
            False, False, False),
    Variant("pcm", "+ Persistent Candidate Memory", "ablation/pcm.yaml", True, False, False),
    Variant("pcm_fsec", "+ Finite-State Executive Controller", "ablation/pcm_fsec.yaml",
            True, True, False),
    Variant("consistnav", "+ Stability-Aware Action Control", "consistnav.yaml",
            True, True, True),
)


@dataclass
class Run:
    """A run folder read back: its label, ``run.json``, records and recomputed summary."""

    label: str
    path: Path
    run: dict
    records: list[dict]
    summary: dict


def load(path: str | Path, label: str | None = None) -> Run:
    """Read a run folder (see :func:`consistnav_bt.trials.store.load_run`)."""
    path = Path(path)
    run, records = load_run(path)
    summary = summarize(records, run.get("tree", path.name), run.get("suite", "?"))
    return Run(label or run.get("tree", path.name), path, run, records, summary)


def error_kinds(records: list[dict]) -> dict[str, int]:
    """``{kind: count}`` of the error records (``exception``, ``worker-died``,
    ``episode-timeout``), sorted by kind; empty for a run without errors."""
    counts: dict[str, int] = {}
    for r in records:
        kind = error_kind(r)
        if kind is not None:
            counts[kind] = counts.get(kind, 0) + 1
    return dict(sorted(counts.items()))


def errors_cell(records: list[dict], errors: int) -> str:
    """The Errors column: the count, and how many of them timed out (``3 (1 timed out)``)."""
    timeouts = error_kinds(records).get(EPISODE_TIMEOUT, 0)
    return f"{errors} ({timeouts} timed out)" if timeouts else str(errors)


def pct(x: float | None) -> str:
    """A fraction as a percentage with two decimals (``-`` for None), as in the paper."""
    return "-" if x is None else f"{100.0 * x:.2f}"


def _mark(flag: bool | None) -> str:
    return "-" if flag is None else "✓" if flag else "✗"


def ablation_rows(runs: dict[str, Run], variants: Sequence[Variant] = ABLATION) -> list[dict]:
    """Table 2 as data: one dict per variant of ``variants`` present in ``runs`` (keyed by
    variant key), in that order."""
    rows = []
    for v in variants:
        if v.key not in runs:
            continue
        s = runs[v.key].summary
        rows.append({"variant": v.label, "key": v.key, "pcm": v.pcm, "fsec": v.fsec,
                     "saac": v.saac, "sr": s["sr"], "spl": s["spl"],
                     "episodes": s["episodes"], "errors": s["errors"],
                     "error_kinds": error_kinds(runs[v.key].records),
                     "failure_causes": s["failure_causes"]})
    return rows


def ablation_markdown(rows: list[dict], suite: str, commit: str | None = None,
                      pairs: list[tuple[str, str, dict]] | None = None) -> str:
    """Table 2's layout in Markdown: Variant, PCM, FSEC, SAAC, SR, SPL (percent); the
    commit every run was made at, and the paired comparisons (:func:`ablation_pairs`)."""
    best_sr = max((r["sr"] for r in rows if r["sr"] is not None), default=None)
    best_spl = max((r["spl"] for r in rows if r["spl"] is not None), default=None)
    lines = [f"Executive ablation on `{suite}` under the same stack "
             f"({rows[0]['episodes'] if rows else 0} episodes per variant)."]
    if commit is not None:
        lines += ["", f"Every run made at commit `{commit}`."]
    lines += ["", "| Variant | PCM | FSEC | SAAC | SR | SPL |", "|---|:-:|:-:|:-:|--:|--:|"]
    for r in rows:
        sr, spl = pct(r["sr"]), pct(r["spl"])
        if r["sr"] is not None and r["sr"] == best_sr:
            sr = f"**{sr}**"
        if r["spl"] is not None and r["spl"] == best_spl:
            spl = f"**{spl}**"
        lines.append(f"| {r['variant']} | {_mark(r['pcm'])} | {_mark(r['fsec'])} | "
                     f"{_mark(r['saac'])} | {sr} | {spl} |")
    errors = sum(r["errors"] for r in rows)
    if errors:
        timeouts = sum(r.get("error_kinds", {}).get(EPISODE_TIMEOUT, 0) for r in rows)
        lines += ["", f"{errors} episode(s) ended in an error"
                      f"{f' ({timeouts} ran past --episode-timeout)' if timeouts else ''} "
                      f"and are left out of SR and SPL."]
    if pairs:
        lines += ["", "Paired on the same episodes (each step, the full tree against the "
                      "baseline, each peer against both):", ""]
        lines += paired_rows(pairs) + ["", INTERVAL_NOTE]
    return "\n".join(lines) + "\n"


def ablation_pairs(keys: Sequence[str], variants: Sequence[Variant] = ABLATION) -> list[tuple[str, str]]:
    """The ``(A, B)`` variant keys Table 2 pairs, of those in ``keys``: each ablation step
    against the one before, the full tree against the baseline, and each peer against the
    baseline and the full tree."""
    steps = [v.key for v in ABLATION if v.key in keys]
    out = list(zip(steps, steps[1:]))
    base, full = ABLATION[0].key, ABLATION[-1].key
    if base in keys and full in keys and (base, full) not in out:
        out.append((base, full))
    for v in variants:
        if v.is_peer and v.key in keys:
            out += [(a, b) for a, b in ((base, v.key), (v.key, full)) if a in keys and b in keys]
    return out


def comparison_markdown(runs: list[Run]) -> str:
    """Runs side by side (SR, SPL, causes, in percent), then SR per target category."""
    head = "| Run | Suite | Episodes | Errors | SR | SPL | " + \
        " | ".join(LABELS[c] for c in CAUSES) + " |"
    lines = ["## Runs", "", head, "|" + "---|" * (6 + len(CAUSES))]
    for r in runs:
        s = r.summary
        causes = " | ".join(pct(s["failure_causes"][c]) for c in CAUSES)
        lines.append(f"| {r.label} | {s['suite']} | {s['episodes']} | "
                     f"{errors_cell(r.records, s['errors'])} | "
                     f"{pct(s['sr'])} | {pct(s['spl'])} | {causes} |")
    cats = sorted({t for r in runs for t in per_category(r.records)})
    if cats:
        lines += ["", "## SR per target category (episodes in brackets)", "",
                  "| Run | " + " | ".join(cats) + " |", "|" + "---|" * (1 + len(cats))]
        for r in runs:
            pc = per_category(r.records)
            cells = [f"{pct(pc[c]['sr'])} ({pc[c]['episodes']})" if c in pc else "-" for c in cats]
            lines.append(f"| {r.label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


#: Colours of the six outcomes in the chart (success green, the failures warm to cool).
CAUSE_COLORS: dict[str, str] = {
    "success": "#4caf50", "infeasible": "#9e9e9e", "unstable_commitment": "#e53935",
    "frontier_exhaustion": "#fb8c00", "timeout": "#8e24aa", "missing_target": "#1e88e5",
}


def cause_chart(runs: list[tuple[str, dict]], path: str | Path, title: str | None = None) -> Path:
    """The failure-cause figure: one stacked horizontal bar per ``(label, summary)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 1.6 + 0.55 * len(runs)))
    labels = [label for label, _ in runs]
    for row, (_, summary) in enumerate(runs):
        left = 0.0
        for cause in CAUSES:
            frac = summary["failure_causes"].get(cause) or 0.0
            if frac <= 0:
                continue
            ax.barh(row, frac * 100, left=left, color=CAUSE_COLORS[cause], edgecolor="white",
                    height=0.6)
            if frac >= 0.04:
                ax.text(left + frac * 50, row, f"{frac * 100:.1f}", ha="center", va="center",
                        fontsize=8, color="white")
            left += frac * 100
    ax.set_yticks(range(len(runs)), labels)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("episodes (%)")
    ax.set_title(title or "Failure-cause comparison")
    handles = [plt.Rectangle((0, 0), 1, 1, color=CAUSE_COLORS[c]) for c in CAUSES]
    ax.legend(handles, [LABELS[c] for c in CAUSES], fontsize=8, frameon=False,
              loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def _num(x: float | None, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def points(x: float) -> str:
    """A difference of fractions in signed percentage points, one decimal (``+6.0``)."""
    v = round(100.0 * x, 1) + 0.0
    return f"{v:+.1f}" if v else "0.0"


def diff_cell(diff: float | None, ci: tuple[float, float] | None) -> str:
    """A difference and its 95% interval in points: ``+6.0 [-2.0, +14.0]`` (``-`` for None)."""
    if diff is None:
        return "-"
    return points(diff) if ci is None else f"{points(diff)} [{points(ci[0])}, {points(ci[1])}]"


def run_pairs(runs: list[Run]) -> list[tuple[Run, Run, dict]]:
    """``(A, B, analysis.paired(A, B))`` for every pair of runs, A given before B, that share
    at least one finished episode (runs of different suites share none and are left out)."""
    out = []
    for i, ra in enumerate(runs):
        for rb in runs[i + 1:]:
            p = analysis.paired(ra.records, rb.records)
            if p["episodes"]:
                out.append((ra, rb, p))
    return out


#: The paired table's header: the differences with their intervals beside McNemar's p.
PAIRED_HEADER = ("| A vs B | Episodes | Both succeed | Only A | Only B | SR B - A, points [95% CI] | "
                 "Exact McNemar p | SPL B - A, points [95% CI] | "
                 "Median steps, both succeed (A / B) | Mean SPL, both succeed (A / B) | "
                 "Wrong stops (A / B) | No stop (A / B) |")


def paired_rows(pairs: list[tuple[str, str, dict]]) -> list[str]:
    """The paired table (:data:`PAIRED_HEADER`) for ``(label A, label B, paired)`` triples."""
    lines = [PAIRED_HEADER, "|" + "---|" * 12]
    for la, lb, p in pairs:
        lines.append(
            f"| {la} vs {lb} | {p['episodes']} | {p['both']} | {p['only_a']} | {p['only_b']} | "
            f"{diff_cell(p['sr_diff'], p['sr_ci'])} | {p['p']:.3f} | "
            f"{diff_cell(p['spl_diff'], p['spl_ci'])} | {_num(p['median_steps'][0], 'g')} / "
            f"{_num(p['median_steps'][1], 'g')} | {_num(p['mean_spl'][0], '.3f')} / "
            f"{_num(p['mean_spl'][1], '.3f')} | {p['wrong_stops'][0]} / {p['wrong_stops'][1]} | "
            f"{p['no_stop'][0]} / {p['no_stop'][1]} |")
    return lines


#: What the intervals are, printed under every paired table.
INTERVAL_NOTE = ("SR and SPL differences are B - A in percentage points over the episodes both "
                 "finished; in brackets the paired bootstrap 95% interval (10,000 resamples of "
                 "those episodes, seed 0). An interval that spans 0 does not tell the two apart.")


def analysis_markdown(runs: list[Run], pairs: list[tuple[Run, Run, dict]] | None = None) -> str:
    """Where each run's failures stopped, then every pair of runs on the same episodes
    (``pairs``: :func:`run_pairs` of ``runs``, computed here if not given)."""
    lines = ["## How the failures ended (calibration check: wrong stops >= 1/3 of a baseline's failures)",
             "", "| Run | Failures | " + " | ".join(STOP_KIND_LABELS[k] for k in analysis.STOP_KINDS)
             + " | Wrong stops / failures |", "|" + "---|" * (3 + len(analysis.STOP_KINDS))]
    for r in runs:
        m = analysis.stop_mix(r.records)
        share = "-" if m["wrong_stop_share"] is None else f"{m['wrong_stops']} ({m['wrong_stop_share']:.0%})"
        lines.append(f"| {r.label} | {m['failures']} | "
                     + " | ".join(str(m["kinds"][k]) for k in analysis.STOP_KINDS) + f" | {share} |")
    pairs = run_pairs(runs) if pairs is None else pairs
    if pairs:
        lines += ["", "## Paired comparisons (every pair of runs, on the episodes both finished)", ""]
        lines += paired_rows([(a.label, b.label, p) for a, b, p in pairs])
        lines += ["", INTERVAL_NOTE]
    return "\n".join(lines) + "\n"


#: Column titles of :data:`consistnav_bt.trials.analysis.STOP_KINDS`.
STOP_KIND_LABELS: dict[str, str] = {
    "stop_lookalike": "Stop on a look-alike", "stop_other_object": "Stop on another object",
    "stop_empty": "Stop in empty space", "stop_short_of_target": "Stop short of the target",
    "give_up": "Gave up (no frontier)", "no_stop": "No stop (budget)",
}


#: The way out of ``error[mixed-commits]`` for ``report`` (a template of
#: :func:`~consistnav_bt.trials.commit.check_one_commit`).
REPORT_FIX = ("make both at one commit (git checkout {commit}, then run {odd}'s tree again into a "
              "new --out), or pass --allow-mixed-commits to compare them anyway")

#: The way out of ``error[mixed-commits]`` for an ablation table.
ABLATION_FIX = ("an ablation table needs every run at one commit: git checkout {commit}, delete "
                "{odd} and run ablate --resume, or start the ablation again into a new --out")


def commit_line(runs: list[Run], mixed: bool) -> str:
    """The report's commit sentence: the one commit, or each run's when ``mixed``."""
    if not mixed:
        made = list(dict.fromkeys(commits.commit_of(r.run) for r in runs))
        if len(made) > 1:  # commits that differ outside the code (same_code)
            return (f"Every run made with the same code: commits "
                    + ", ".join(f"`{c}`" for c in made)
                    + " differ only outside it (docs, tests).")
        return f"Every run made at commit `{made[0]}`."
    stamps = sorted({commits.commit_of(r.run) for r in runs})
    if len(stamps) == 1:
        return f"Every run made at commit `{stamps[0]}`."
    return ("**Runs made at different commits** (compared with --allow-mixed-commits): "
            + "; ".join(f"{r.label} `{commits.commit_of(r.run)}`" for r in runs) + ".")


def write_report(dirs: list[str | Path], out: str | Path, allow_mixed_commits: bool = False) -> dict:
    """``report.md``, ``report.json`` and ``failure_causes.png`` for run folders, in ``out``.

    Runs made at different commits (:mod:`~consistnav_bt.trials.commit`) are refused with
    ``error[mixed-commits]`` unless ``allow_mixed_commits``; the report then names each
    run's commit."""
    runs = [load(d) for d in dirs]
    if not allow_mixed_commits:
        commits.check_one_commit([(str(r.path), r.run) for r in runs], REPORT_FIX)
    labels = [r.label for r in runs]
    for i, r in enumerate(runs):  # two runs of one tree: tell them apart by folder
        if labels.count(r.label) > 1:
            r.label = f"{r.label} ({r.path.name})"
    out = check_output_dir(out, "-o")
    pairs = run_pairs(runs)
    md = "# Trial report\n\n" + commit_line(runs, allow_mixed_commits) + "\n\n" + \
        comparison_markdown(runs) + "\n" + analysis_markdown(runs, pairs) + \
        "\n![failure causes](failure_causes.png)\n"
    (out / "report.md").write_text(md, encoding="utf-8")
    data = {"runs": [{"label": r.label, "path": str(r.path), "commit": commits.commit_of(r.run),
                      "summary": r.summary, "error_kinds": error_kinds(r.records),
                      "per_category": per_category(r.records),
                      "stop_mix": analysis.stop_mix(r.records)} for r in runs],
            "paired": [{"a": a.label, "b": b.label, **p} for a, b, p in pairs]}
    write_json_atomic(out / "report.json", data)
    cause_chart([(r.label, r.summary) for r in runs], out / "failure_causes.png")
    return {"markdown": md, "json": data, "dir": out}


def write_ablation(runs: dict[str, Run], suite: str, out: str | Path,
                   variants: Sequence[Variant] = ABLATION) -> dict:
    """``table2.md``, ``table2.json`` and ``failure_causes.png`` for an ablation folder.

    Every run must have been made at one commit (else ``error[mixed-commits]``); the commit
    is stamped into both tables, with the paired comparisons of :func:`ablation_pairs`."""
    stamp = commits.check_one_commit([(str(r.path), r.run) for r in runs.values()], ABLATION_FIX)
    out = check_output_dir(out, "--out")
    rows = ablation_rows(runs, variants)
    labels = {v.key: v.label for v in variants}
    pairs = [(a, b, analysis.paired(runs[a].records, runs[b].records))
             for a, b in ablation_pairs(list(runs), variants)]
    md = ablation_markdown(rows, suite, stamp, [(labels[a], labels[b], p) for a, b, p in pairs])
    (out / "table2.md").write_text(md, encoding="utf-8")
    write_json_atomic(out / "table2.json", {
        "suite": suite, "commit": stamp, "rows": rows,
        "paired": [{"a": a, "b": b, **p} for a, b, p in pairs]})
    cause_chart([(r["variant"], runs[r["key"]].summary) for r in rows],
                out / "failure_causes.png", title=f"Failure causes on {suite}")
    return {"markdown": md, "rows": rows, "commit": stamp}
