"""The screenshots of ``docs/viewer.md``: the viewer page of a real episode at three ticks.

Run (``make screenshots`` does)::

    .venv/bin/python -m benchmarks.screenshots_viewer [--out docs/img] [--keep DIR]

1. Runs the first episode of the ``smoke`` suite with ``trees/consistnav.yaml``, recorded at
   the frames level: ``consistnav-bt trial --suite smoke --episodes 1 --snapshots all --frames``
   (a real pybullet episode: the agent verifies a candidate, fails over, finds the target
   and stops);
2. writes its page with ``consistnav-bt view``;
3. opens the page in Debian's headless Chromium and saves, into ``--out``:
   ``viewer_verify.png`` (a VERIFY tick where the camera sees something, the first VERIFY
   run's if it can), ``viewer_failover.png`` (the first FAILOVER tick) and
   ``viewer_stop.png`` (the STOP); in each the branch of the state the tick started in is
   selected, so its details show.

Needs Chromium (``apt-get install -y chromium``) and Playwright (``pip install -e '.[test]'``).
The test suite never writes into ``docs/``: this script is how the pictures are remade.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from benchmarks import chromium

ROOT = Path(__file__).resolve().parents[1]
SHOTS = ("verify", "failover", "stop")


def pick_ticks(snapshot) -> dict[str, int]:
    """The tick of each screenshot: the middle of the first VERIFY run, the first FAILOVER
    tick, the STOP."""
    ticks = snapshot.ticks
    verify = [t.index for t in ticks if t.state == "VERIFY"]
    if not verify:
        raise RuntimeError("the episode never verified: no VERIFY screenshot")
    first_run = [verify[0]]
    for i in verify[1:]:
        if i != first_run[-1] + 1:
            break
        first_run.append(i)
    failover = next((t.index for t in ticks if t.state == "FAILOVER"), None)
    stop = next((t.index for t in ticks if t.action == "STOP"), None)
    if failover is None or stop is None:
        raise RuntimeError("the episode has no FAILOVER or no STOP")
    # a VERIFY tick where the camera sees something, from the first VERIFY run if it can
    seen = [i for i in first_run if ticks[i].view and ticks[i].view.get("boxes")]
    seen = seen or [i for i in verify if ticks[i].view and ticks[i].view.get("boxes")]
    pick = seen or first_run
    return {"verify": pick[len(pick) // 2], "failover": failover, "stop": stop}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.screenshots_viewer",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "img"), help="folder for the PNGs")
    parser.add_argument("--keep", metavar="DIR", help="keep the run and the page here")
    args = parser.parse_args(argv)
    why = chromium.missing()
    if why:
        print(f"screenshots_viewer: cannot run: {why}", file=sys.stderr)
        return 1
    from playwright.sync_api import sync_playwright

    from consistnav_bt.cli import main as cli
    from consistnav_bt.debug.reader import read_snapshot

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(args.keep) if args.keep else Path(tmp)
        run = work / "run"
        code = cli(["trial", "--tree", str(ROOT / "trees" / "consistnav.yaml"), "--suite", "smoke",
                    "--episodes", "1", "--out", str(run), "--snapshots", "all", "--frames", "--no-progress"])
        if code:
            return code
        [snap_path] = sorted((run / "snapshots").glob("*.snap.jsonl.gz"))
        snap = read_snapshot(snap_path)
        page_path = work / "episode.html"
        if cli(["view", str(snap_path), "-o", str(page_path)]):
            return 1
        ticks = pick_ticks(snap)
        by_name = {n.name: n.id for n in snap.nodes}
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        with sync_playwright() as pw:
            b = chromium.launch(pw)
            try:
                page = b.new_page(viewport={"width": 1440, "height": 1000})
                page.goto(page_path.resolve().as_uri())
                page.wait_for_selector("body[data-ready='1']", timeout=30000)
                for name in SHOTS:
                    n = ticks[name]
                    page.evaluate(f"viewer.renderTick({n})")
                    # select the branch of the state the tick started in: the one that ran
                    branch = by_name.get(str(snap.ticks[max(0, n - 1)].state))
                    if branch is not None:
                        page.evaluate(f"viewer.select({branch}); viewer.reveal({branch})")
                    page.wait_for_function("document.getElementById('frame').complete")
                    page.wait_for_timeout(100)
                    target = out / f"viewer_{name}.png"
                    page.screenshot(path=str(target))
                    print(f"wrote {target} (tick {ticks[name]}, state {snap.ticks[ticks[name]].state})")
            finally:
                b.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
