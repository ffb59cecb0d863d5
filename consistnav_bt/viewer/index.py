"""A run folder as pages: one viewer page per snapshot and an index listing the episodes.

``consistnav-bt view RUN_DIR -o DIR`` reads ``RUN_DIR/snapshots/*.snap.jsonl.gz`` (or the
snapshots directly in ``RUN_DIR``) and the run's ``episodes.jsonl``, and writes
``DIR/<episode>.html`` for every snapshot and ``DIR/index.html``: one row per episode (the
records' episodes in their order, then snapshots without a record) with its target,
success, failure cause, steps, final state and a link to its page. Click a column heading to
sort by it. Like the episode pages the index is one self-contained file.

A snapshot that is damaged gives a page with its banner (and one warning line); one that
cannot be read at all is listed as unreadable, with its one-line error, and gets no page. An
``episodes.jsonl`` the trial store refuses is reported (its one-line error) and the index
lists the snapshots without the records' columns.
"""

from __future__ import annotations

import html
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from consistnav_bt.debug.reader import SnapshotError
from consistnav_bt.errors import InputError
from consistnav_bt.outputs import write_output
from consistnav_bt.trials.store import EPISODES_FILE, dedupe, read_jsonl
from consistnav_bt.viewer.page import build_page, static_text

SNAPSHOT_SUFFIX = ".snap.jsonl.gz"


@dataclass
class Entry:
    """One row of the index."""

    episode: str
    record: dict[str, Any] | None = None
    snapshot: Path | None = None
    page: str | None = None
    ticks: int | None = None
    problem: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def snapshot_files(run_dir: Path) -> list[Path]:
    """The snapshots of a run folder: ``snapshots/*.snap.jsonl.gz``, else ``*.snap.jsonl.gz``."""
    folder = run_dir / "snapshots"
    if not folder.is_dir():
        folder = run_dir
    return sorted(p for p in folder.iterdir() if p.name.endswith(SNAPSHOT_SUFFIX) and p.is_file())


def page_name(episode: str) -> str:
    """A file name for an episode's page (characters outside ``[A-Za-z0-9._-]`` become ``_``)."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", episode) + ".html"


def prepare_out_dir(out: Path) -> Path:
    """``out`` as a folder to write pages into: made if its parent exists."""
    if out.exists() and not out.is_dir():
        raise InputError(f"{out} is a file; give -o a folder for the pages of a run",
                         str(out), code="bad-out")
    if not out.exists():
        if not out.parent.is_dir():
            raise InputError(f"the folder {out.parent} does not exist; give -o a folder whose "
                             "parent exists", str(out), code="bad-out")
        try:
            out.mkdir()
        except OSError as exc:
            raise InputError(f"cannot make the folder ({exc.strerror or exc}); give -o a writable "
                             "folder", str(out), code="bad-out") from None
    return out


def build_run(run_dir: str | os.PathLike, out_dir: str | os.PathLike, when: str | None = None,
              warn: Callable[[str], None] = lambda line: None) -> list[Entry]:
    """Write the pages and the index of ``run_dir`` into ``out_dir``; the index's rows."""
    run = Path(run_dir)
    files = snapshot_files(run)
    try:
        records = dedupe(read_jsonl(run / EPISODES_FILE))
    except InputError as exc:  # the pages do not need the records: list the snapshots alone
        warn(str(exc))
        records = []
    if not files:
        raise InputError(f"{run} holds no snapshots (no snapshots/*{SNAPSHOT_SUFFIX}); run the trial "
                         "with --snapshots all (add --frames for camera frames and the map)",
                         str(run), code="no-snapshots")
    out = prepare_out_dir(Path(out_dir))
    entries: dict[str, Entry] = {}
    for rec in records:
        entries[str(rec["episode_id"])] = Entry(episode=str(rec["episode_id"]), record=rec)
    for path in files:
        stem = path.name[: -len(SNAPSHOT_SUFFIX)]
        try:
            text, snap = build_page(path, when=when, on_warning=warn)
        except SnapshotError as exc:
            warn(str(exc))
            entry = entries.setdefault(stem, Entry(episode=stem))
            entry.snapshot, entry.problem = path, str(exc)
            continue
        episode = str(snap.meta.get("episode") or stem)
        entry = entries.setdefault(episode, Entry(episode=episode))
        entry.snapshot, entry.ticks = path, len(snap.ticks)
        entry.page = page_name(episode)
        if snap.warning:
            entry.problem = "damaged: " + snap.warning.split("warning[snapshot-damaged]: ", 1)[-1]
        entry.extra = {"target": snap.meta.get("target"),
                       "final_state": snap.ticks[-1].state if snap.ticks else None}
        write_output(out / entry.page, text)
    write_output(out / "index.html", render_index(run, list(entries.values()), when))
    return list(entries.values())


def _cell(value: Any, sort: Any = None, cls: str | None = None) -> str:
    text = "-" if value is None else str(value)
    key = text if sort is None else sort
    attrs = f' data-sort="{html.escape(str(key))}"'
    if cls:
        attrs += f' class="{cls}"'
    return f"<td{attrs}>{html.escape(text)}</td>"


def _row(e: Entry) -> str:
    rec = e.record or {}
    target = rec.get("target", e.extra.get("target"))
    success = rec.get("success")
    ok = {True: "yes", False: "no", None: None}.get(success, str(success))
    steps = rec.get("steps")
    final = rec.get("final_state", e.extra.get("final_state"))
    cause = rec.get("failure_cause") or (("error: " + str(rec["error"].get("message", ""))[:80])
                                         if isinstance(rec.get("error"), dict) else None)
    if e.page:
        link = f'<a href="{html.escape(e.page)}">{html.escape(e.episode)}</a>'
    else:
        link = html.escape(e.episode)
    note = e.problem or ("" if e.snapshot else "no snapshot (recorded with --snapshots failures?)")
    return ("<tr>" + f'<td data-sort="{html.escape(e.episode)}">{link}</td>' + _cell(target)
            + _cell(ok, sort={"yes": 1, "no": 0}.get(ok, -1), cls={"yes": "ok", "no": "fail"}.get(ok))
            + _cell(cause) + _cell(steps, sort=steps if steps is not None else -1)
            + _cell(final) + _cell(e.ticks, sort=e.ticks if e.ticks is not None else -1)
            + _cell(note or None) + "</tr>")


INDEX = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="consistnav-bt view">
<title>{title}</title>
<style>
{css}
</style>
</head>
<body>
<h1>{title}</h1>
<p class="muted">{summary}. Click a column heading to sort; click an episode to open its page.</p>
<table id="episodes">
<thead><tr><th data-type="text">episode</th><th data-type="text">target</th><th data-type="num">success</th>
<th data-type="text">failure cause</th><th data-type="num">steps</th><th data-type="text">final state</th>
<th data-type="num">ticks</th><th data-type="text">notes</th></tr></thead>
<tbody>
{rows}
</tbody>
</table>
<script>
{js}
</script>
</body>
</html>
"""


def render_index(run: Path, entries: list[Entry], when: str | None = None) -> str:
    """The index page of a run's episodes (see the module docstring)."""
    pages = sum(1 for e in entries if e.page)
    successes = sum(1 for e in entries if (e.record or {}).get("success") is True)
    with_record = sum(1 for e in entries if e.record)
    summary = f"{len(entries)} episodes, {pages} with a page"
    if with_record:
        summary += f", {successes} of {with_record} succeeded"
    if when:
        summary += f"; --when {when!r} marked on every page"
    return INDEX.format(title=html.escape(f"consistnav-bt run {run}"), summary=html.escape(summary),
                        rows="\n".join(_row(e) for e in entries), css=static_text("index.css"),
                        js=static_text("index.js"))
