"""One snapshot as one HTML page: the data the page draws, and the page around it.

The page is a single file: its style (``static/viewer.css``), its script
(``static/viewer.js``, ``panels.js``, ``map.js``) and its data are inlined, so it needs no network, no server and no
build step, and opens from ``file://``. The data is one JSON object in a
``<script type="application/json" id="viewer-data">`` element::

    {"viewer": 1,                          # the page data's own version
     "title": "consistnav - apartment-0001-e00",
     "file": "runs/x/snapshots/apartment-0001-e00.snap.jsonl.gz",
     "header": {"version": 2, "tree": {"name", "nodes"}, "meta": {...}, "recording": {...},
                "sources": {...}},        # the snapshot's header
     "ticks": [TICK, ...],                 # the snapshot's tick lines, as written
     "complete": true,                     # the file ended with its end line
     "warning": null,                      # or the reader's one-line warning (the banner)
     "when": {"expr": "state == VERIFY", "ticks": [12, 13]} | null}

A ``TICK`` is exactly a snapshot tick line (``docs/snapshots.md``; ``docs/viewer.md`` shows
its shape). The script reads the data with two functions, ``viewer.appendTick(record)``
(fold one tick record in) and ``viewer.renderTick(n)`` (show tick ``n``): a live feed can
push the same records one by one.

:func:`page_data` builds the data from a :class:`~consistnav_bt.debug.reader.Snapshot`,
:func:`render_page` the HTML, :func:`build_page` both from a file.
"""

from __future__ import annotations

import html
import os
from functools import lru_cache
from pathlib import Path
from typing import Any

import msgspec

from consistnav_bt.debug.expressions import matching_ticks
from consistnav_bt.debug.reader import Snapshot, read_snapshot

#: The version of the page data (the object above).
DATA_VERSION = 1
STATIC = Path(__file__).resolve().parent / "static"
_HEADER_KEYS = ("format", "version", "tree", "meta", "recording", "sources")
#: The page's scripts, inlined in this order (viewer.js defines the Viewer the others extend).
SCRIPTS = ("viewer.js", "panels.js", "map.js")


@lru_cache(maxsize=8)
def static_text(name: str) -> str:
    """The text of a file of ``static/`` (the page's script and style)."""
    return (STATIC / name).read_text(encoding="utf-8")


def page_title(snapshot: Snapshot) -> str:
    """``tree - episode`` (or the tree alone)."""
    episode = snapshot.meta.get("episode")
    return f"{snapshot.tree_name} - {episode}" if episode else snapshot.tree_name


def page_data(snapshot: Snapshot, when: str | None = None) -> dict[str, Any]:
    """The page's data for ``snapshot`` (the module docstring); ``when`` is a replay
    expression whose matching ticks become markers (a bad one raises its one-line error)."""
    data: dict[str, Any] = {
        "viewer": DATA_VERSION,
        "title": page_title(snapshot),
        "file": snapshot.path,
        "header": {k: snapshot.header[k] for k in _HEADER_KEYS if k in snapshot.header},
        "ticks": [t.to_line() for t in snapshot.ticks],
        "complete": snapshot.complete,
        "warning": snapshot.warning,
        "when": None,
    }
    if when is not None:
        data["when"] = {"expr": when, "ticks": matching_ticks(snapshot, when)}
    return data


_ENCODER = msgspec.json.Encoder()


def embed_json(obj: Any) -> str:
    """``obj`` as JSON safe inside a ``<script>`` element: every ``<`` is written ``\\u003c``
    (it can only occur inside strings), so no ``</script>`` or ``<!--`` can end the element;
    non-finite floats become null (msgspec), which ``JSON.parse`` accepts."""
    return _ENCODER.encode(obj).replace(b"<", b"\\u003c").decode("utf-8")


PAGE = """<!DOCTYPE html>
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
<div id="app" class="app"><p class="loading">Loading the snapshot...</p></div>
<noscript><p class="banner">This page draws the snapshot with JavaScript; enable it to see the tree.</p></noscript>
<script type="application/json" id="viewer-data">{data}</script>
<script>
{js}
</script>
<script>
ConsistNavViewer.boot(document.getElementById("app"), JSON.parse(document.getElementById("viewer-data").textContent));
</script>
</body>
</html>
"""


def render_page(data: dict[str, Any]) -> str:
    """The self-contained HTML page for ``data`` (see :func:`page_data`)."""
    return PAGE.format(title=html.escape(str(data.get("title", "snapshot"))),
                       css=static_text("viewer.css"), js="\n".join(static_text(n) for n in SCRIPTS),
                       data=embed_json(data))


def build_page(path: str | os.PathLike, when: str | None = None,
               on_warning: Any = None) -> tuple[str, Snapshot]:
    """Read the snapshot at ``path`` and return ``(html, snapshot)``.

    A damaged file gives a page for the ticks it holds (the page shows the reader's warning
    in a banner; ``on_warning`` gets it too); a file that is not a snapshot, or of an
    unknown version, raises its one-line :class:`~consistnav_bt.debug.reader.SnapshotError`.
    """
    snapshot = read_snapshot(path, on_warning=on_warning)
    return render_page(page_data(snapshot, when=when)), snapshot
