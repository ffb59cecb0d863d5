"""Replay: a recorded tick drawn as py_trees draws a live one, plus the state and the diff.

The tree is rebuilt from the snapshot header's structure (no tree file, no behaviour class
is imported), and drawn line for line like :func:`py_trees.display.unicode_tree`: the
composite symbols (``[-]`` sequence, ``[o]`` selector, ``{-}``/``{o}`` with memory, ``/_/``
parallel, ``-^-`` decorator, ``-->`` leaf) and, for every node that ran this tick, its
status in brackets (``[✓]`` SUCCESS, ``[✕]`` FAILURE, ``[*]`` RUNNING, ``[-]`` INVALID).
A node that did not run this tick is marked ``-- not ticked``.

Three views, all pure functions from a :class:`~consistnav_bt.debug.reader.Snapshot` to text:
:func:`render_tick`, :func:`render_when` and :func:`render_overview`.
"""

from __future__ import annotations

import json
from collections import Counter
from typing import Any

from py_trees import console
from py_trees.display import ascii_symbols, unicode_symbols

from consistnav_bt.debug import format as fmt
from consistnav_bt.debug.expressions import matching_ticks
from consistnav_bt.debug.reader import MISSING, Snapshot, Tick
from consistnav_bt.errors import InputError

_STATUS_BY_CODE = {code: status for status, code in fmt.STATUS_CODES.items()}
_COLOURS = (console.green, console.red, console.yellow, console.blue, console.bold, console.dim, console.reset)


def symbols(unicode: bool = True, colour: bool = False) -> dict[Any, str]:
    """py_trees' symbol table (unicode or ascii), with its colour escapes removed unless ``colour``."""
    table = dict(unicode_symbols if unicode else ascii_symbols)
    if not colour:
        for k, v in table.items():
            for esc in _COLOURS:
                if esc:
                    v = v.replace(esc, "")
            table[k] = v
    return table


def resolve_tick(snapshot: Snapshot, index: int) -> Tick:
    """The tick ``index`` (negative counts from the end); an :class:`InputError` if out of range."""
    n = len(snapshot.ticks)
    if n == 0:
        raise InputError("the snapshot holds no ticks (the recording stopped before the first "
                         "tick was flushed); there is nothing to replay", file=snapshot.path, code="tick-range")
    real = index + n if index < 0 else index
    if not 0 <= real < n:
        raise InputError(f"tick {index} is out of range: the snapshot has ticks 0..{n - 1}; "
                         f"use --tick 0..{n - 1} (or -1 for the last)", file=snapshot.path, code="tick-range")
    return snapshot.ticks[real]


def render_tree(snapshot: Snapshot, tick: Tick, visited_only: bool = False,
                unicode: bool = True, colour: bool = False) -> str:
    """The tree with each node's status at ``tick``, in py_trees' unicode (or ascii) style.

    With ``visited_only``, the children of a composite that did not run are folded into
    ``...``, like py_trees' ``show_only_visited``.
    """
    sym = symbols(unicode, colour)
    dim, reset = (console.dim, console.reset) if colour else ("", "")
    lines: list[str] = []

    def line(node_id: int, depth: int) -> None:
        node = snapshot.nodes[node_id]
        code = tick.status[node_id]
        text = " " * 4 * depth + sym[node.kind] + " " + node.name.replace("\n", " ")
        if code == fmt.NOT_TICKED:
            text += f" {dim}-- not ticked{reset}"
        else:
            text += f" [{sym[_STATUS_BY_CODE[code]]}]"
        lines.append(text)
        if not node.children:
            return
        if visited_only and code == fmt.NOT_TICKED:
            lines.append(" " * 4 * (depth + 1) + "...")
            return
        for child in node.children:
            line(child, depth + 1)

    line(0, 0)
    return "\n".join(lines)


def format_value(summary: Any) -> str:
    """A summary on one line: arrays as ``float32[240, 320] min .. max .. mean ..``, else JSON."""
    if summary is MISSING:
        return "(unset)"
    if isinstance(summary, dict) and summary.get("$type") == "ndarray":
        shape = ", ".join(str(s) for s in summary.get("shape", []))
        text = f"{summary.get('dtype')}[{shape}]"
        for stat in ("min", "max", "mean"):
            if stat in summary:
                text += f" {stat} {summary[stat]}"
        notes = []
        if summary.get("sampled"):
            notes.append("sampled")
        if summary.get("nonfinite"):
            notes.append(f"{summary['nonfinite']} non-finite")
        return text + (f" ({', '.join(notes)})" if notes else "")
    if isinstance(summary, dict) and summary.get("$type") == "list":
        head = ", ".join(_json(v) for v in summary.get("head", []))
        tail = ", ".join(_json(v) for v in summary.get("tail", []))
        return f"list of {summary.get('len')}: [{head}, ..., {tail}]"
    if isinstance(summary, dict) and set(summary) == {"$type"}:
        return f"<{summary['$type']}>"
    return _json(summary)


def _json(value: Any) -> str:
    return json.dumps(value, ensure_ascii=False, separators=(", ", ": "))


def _table(summary: Any) -> list[str] | None:
    """The rows of a ``snapshot()`` table (``{"columns": [...], "rows": [[...]]}``), aligned."""
    if not (isinstance(summary, dict) and isinstance(summary.get("snapshot"), dict)):
        return None
    snap = summary["snapshot"]
    cols, rows = snap.get("columns"), snap.get("rows")
    if not (isinstance(cols, list) and isinstance(rows, list) and all(isinstance(r, list) for r in rows)):
        return None
    cells = [[str(c) for c in cols]] + [[_cell(v) for v in r] for r in rows]
    widths = [max(len(row[i]) if i < len(row) else 0 for row in cells) for i in range(len(cols))]
    out = []
    for row in cells:
        out.append("  ".join(v.rjust(widths[i]) if i < len(widths) else v for i, v in enumerate(row)))
    return out


def _cell(v: Any) -> str:
    return v if isinstance(v, str) else _json(v)


def render_diff(snapshot: Snapshot, tick: Tick, full: bool = False) -> str:
    """The blackboard keys that changed at ``tick`` (or, with ``full``, every key's value)."""
    if full:
        values = snapshot.blackboard_at(tick.index)
        title = f"blackboard after tick {tick.index} ({len(values)} keys; * changed at this tick):"
        keys = sorted(values)
    else:
        values = tick.changed
        first = " (the first tick records every key)" if tick.index == 0 else ""
        title = f"blackboard changes at tick {tick.index}{first}:"
        keys = sorted(values)
    lines = [title]
    if not keys and not tick.removed:
        lines.append("  (no key changed)")
    for key in keys:
        summary = values[key]
        mark = "* " if full and key in tick.changed else "  "
        table = _table(summary)
        if table is not None:
            size = summary["snapshot"].get("size")
            lines.append(f"{mark}{key} = <{summary.get('$type')}>" + (f" ({size} rows, top shown)" if size is not None else ""))
            lines.extend("      " + row for row in table)
            continue
        text = f"{mark}{key} = {format_value(summary)}"
        if not full and tick.index > 0:
            before = snapshot.previous_value(key, tick.index)
            before_text = format_value(before)
            if before is MISSING:
                text += "  (new)"
            elif not isinstance(before, dict) and len(before_text) <= 60 and len(text) <= 100:
                text += f"  (was {before_text})"
        lines.append(text)
    for key in tick.removed:
        lines.append(f"  {key} removed")
    return "\n".join(lines)


def render_tick(snapshot: Snapshot, index: int, visited_only: bool = False, full: bool = False,
                unicode: bool = True, colour: bool = False) -> str:
    """Everything ``consistnav-bt replay FILE --tick N`` prints."""
    tick = resolve_tick(snapshot, index)
    n = len(snapshot.ticks)
    state = f"state: {tick.state}"
    if tick.index > 0:
        before = snapshot.ticks[tick.index - 1].state
        state += f"  (changed from {before})" if before != tick.state else "  (unchanged)"
    ran = sum(1 for c in tick.status if c != fmt.NOT_TICKED)
    parts = [
        f"{snapshot.path}: tick {tick.index} of 0..{n - 1} (step {tick.step}), "
        f"tree '{snapshot.tree_name}', {ran} of {len(snapshot.nodes)} nodes ran",
        state,
        f"action: {tick.action}",
        "",
        render_tree(snapshot, tick, visited_only=visited_only, unicode=unicode, colour=colour),
        "",
        render_diff(snapshot, tick, full=full),
    ]
    return "\n".join(parts)


def render_when(snapshot: Snapshot, expr: str) -> str:
    """The ticks where ``expr`` holds, one line each, then a count."""
    hits = matching_ticks(snapshot, expr)
    lines = []
    for i in hits:
        t = snapshot.ticks[i]
        lines.append(f"tick {t.index}  step {t.step}  state {t.state}  action {t.action}")
    lines.append(f"{len(hits)} of {len(snapshot.ticks)} ticks match {expr!r}")
    return "\n".join(lines)


def state_runs(ticks: list[Tick]) -> list[tuple[Any, int, int]]:
    """Consecutive runs of one state: ``[(state, first tick, last tick), ...]``."""
    runs: list[tuple[Any, int, int]] = []
    for t in ticks:
        if runs and runs[-1][0] == t.state:
            runs[-1] = (t.state, runs[-1][1], t.index)
        else:
            runs.append((t.state, t.index, t.index))
    return runs


def render_overview(snapshot: Snapshot) -> str:
    """What ``consistnav-bt replay FILE`` prints without --tick or --when: the run at a glance."""
    n = len(snapshot.ticks)
    status = "complete" if snapshot.complete else "incomplete"
    lines = [f"{snapshot.path}: snapshot of tree '{snapshot.tree_name}' ({len(snapshot.nodes)} nodes), "
             f"{n} ticks, {status}"]
    if snapshot.meta:
        lines.append("meta: " + ", ".join(f"{k}={format_value(v)}" for k, v in snapshot.meta.items()))
    if snapshot.sources:
        lines.append("tree files: " + ", ".join(snapshot.sources))
    if n:
        runs = state_runs(snapshot.ticks)
        lines.append("states: " + ", ".join(f"{s} {a}-{b}" if a != b else f"{s} {a}" for s, a, b in runs))
        actions = Counter(str(t.action) for t in snapshot.ticks)
        lines.append("actions: " + ", ".join(f"{a} {c}" for a, c in actions.most_common()))
        leaves = [n.id for n in snapshot.nodes if not n.children]
        failed: Counter[str] = Counter()
        for t in snapshot.ticks:
            for i in leaves:
                if t.status[i] == "F":
                    failed[snapshot.nodes[i].name] += 1
        if failed:
            lines.append("leaves that returned FAILURE most often: "
                         + ", ".join(f"{name} {c}" for name, c in failed.most_common(6)))
        last = snapshot.ticks[-1]
        lines.append(f"last tick {last.index}: step {last.step}, state {last.state}, action {last.action}")
    lines.append(f"next: consistnav-bt replay {snapshot.path} --tick N   |   --when 'state changed'")
    return "\n".join(lines)


def render_sources(snapshot: Snapshot) -> str:
    """The tree files stored in the header, each under a ``== path ==`` line."""
    if not snapshot.sources:
        return f"{snapshot.path}: the header stores no tree files (the tree was built in Python)"
    out = []
    for path, text in snapshot.sources.items():
        out.append(f"== {path} ==")
        out.append(text.rstrip("\n"))
    return "\n".join(out)
