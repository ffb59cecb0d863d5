"""The live page in a real headless Chromium (Debian's, driven by Playwright) while trials run.

- ``trial --tree trees/consistnav.yaml --suite smoke --live PORT --workers 2`` (the real stack,
  in its own process, with ``--snapshots all`` so what the page received can be compared
  with what the recorder wrote): the server listens on 127.0.0.1 only; the page receives
  ticks while the episodes run, lists both running episodes, survives a reload (the same
  episode, from its first tick), shows the end of the episode it shows and of both in the
  picker, exactly as ``episodes.jsonl`` has them, and every tick it holds equals the
  snapshot's line; it says so when the trial (and its server) ended.
- A harness trial on one worker with "show the next episode when this one ends": the page
  goes from episode to episode as each next one starts, and shows each end.

Without Chromium (or Playwright) these are skipped with the loud line of tests/conftest.py.
"""

from __future__ import annotations

import gzip
import json
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import browser
import pytest

pytestmark = pytest.mark.skipif(browser.missing() is not None, reason=f"viewer browser tests: {browser.missing()}")

from consistnav_bt.debug.format import STATUS_NAMES  # noqa: E402
from consistnav_bt.trials.feed import TickFeed  # noqa: E402
from consistnav_bt.trials.runner import run_trial  # noqa: E402
from consistnav_bt.trials.synthetic import harness_episode, synthetic_sampler  # noqa: E402
from consistnav_bt.viewer.live import LiveServer  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

STATE = """() => ({
  key: live.key, received: live.received, ends: live.ends.slice(),
  held: window.viewer ? viewer.ticks.length : -1,
  running: [...document.querySelectorAll('#running .ep')].map(b => b.dataset.key),
  finished: [...document.querySelectorAll('#finished .ep')].map(b => [b.dataset.key, b.querySelector('.what').textContent]),
  end: document.getElementById('live-end').hidden ? null : document.getElementById('live-end').textContent,
  status: document.getElementById('live-status').textContent
})"""


@pytest.fixture(scope="module")
def chromium():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = browser.launch(pw)
        yield b
        b.close()


@pytest.fixture
def tab(chromium):
    page = chromium.new_page(viewport={"width": 1400, "height": 900})
    page.errors = []
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    yield page
    assert page.errors == [], page.errors
    page.close()


def free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def poll(predicate, tries=4000, pause=0.05):
    """``predicate`` checked a bounded number of times (a count, not a clock)."""
    for _ in range(tries):
        value = predicate()
        if value:
            return value
        time.sleep(pause)
    return predicate()


def listening(port: int) -> set[str]:
    """The addresses a socket listens on at ``port`` (Linux's /proc/net/tcp, tcp6)."""
    found = set()
    for name in ("tcp", "tcp6"):
        path = Path("/proc/net") / name
        if not path.exists():
            continue
        for row in path.read_text().splitlines()[1:]:
            local, state = row.split()[1], row.split()[3]
            addr, hexport = local.split(":")
            if state == "0A" and int(hexport, 16) == port:
                raw = bytes.fromhex(addr)
                found.add(socket.inet_ntop(socket.AF_INET if len(raw) == 4 else socket.AF_INET6,
                                           raw[::-1] if len(raw) == 4 else raw))
    return found


def goto(page, url: str) -> None:
    """Open ``url`` once its server answers (a bounded number of tries)."""
    for _ in range(600):
        try:
            page.goto(url)
            return
        except Exception:  # noqa: BLE001 - connection refused until the server is up
            time.sleep(0.1)
    page.goto(url)


def outcome(record: dict) -> str:
    if record["success"]:
        return f"SUCCESS in {record['steps']} steps"
    return f"{record['failure_cause']} after {record['steps']} steps"


def snapshot_ticks(path: Path) -> list[dict]:
    with gzip.open(path, "rt") as f:
        return [json.loads(line) for line in f][1:-1]


def test_the_live_page_follows_a_smoke_trial(tab, tmp_path):
    port, out = free_port(), tmp_path / "out"
    err = open(tmp_path / "stderr", "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "consistnav_bt", "trial", "--tree", "trees/consistnav.yaml", "--suite", "smoke",
         "--out", str(out), "--live", str(port), "--workers", "2", "--snapshots", "all", "--no-progress"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err)
    try:
        goto(tab, f"http://127.0.0.1:{port}/")
        assert listening(port) == {"127.0.0.1"}                      # loopback only
        tab.wait_for_selector("body[data-ready='1']", timeout=120000)
        first = tab.evaluate(STATE)
        key = first["key"]
        # ticks arrive while the episode runs, and both workers' episodes are listed running
        grown = poll(lambda: (s := tab.evaluate(STATE))["received"] > first["received"] and key in s["running"] and s)
        assert grown, tab.evaluate(STATE)
        both = poll(lambda: len(tab.evaluate(STATE)["running"]) == 2 or tab.evaluate(STATE)["finished"])
        assert both is True, "the two running episodes were never listed together"
        # a reload shows the same episode again, from its first tick
        before = tab.evaluate(STATE)["received"]
        tab.reload()
        tab.wait_for_selector("body[data-ready='1']", timeout=60000)
        assert poll(lambda: (s := tab.evaluate(STATE))["key"] == key and s["received"] >= before)
        # its end, then the trial's
        tab.wait_for_selector(f"body[data-ended='{key}']", timeout=300000)
        assert proc.wait(timeout=300) == 0
        tab.wait_for_selector("body[data-trial-ended='1']", timeout=60000)
    finally:
        if proc.poll() is None:
            proc.kill()
        err.close()
    stderr = (tmp_path / "stderr").read_text()
    assert f"live: the episodes of this trial at http://127.0.0.1:{port}/" in stderr
    records = {r["episode_id"]: r for r in map(json.loads, (out / "episodes.jsonl").read_text().splitlines())}
    state = tab.evaluate(STATE)
    assert state["running"] == [] and "the trial has ended" in state["status"]
    assert dict(state["finished"]) == {f"consistnav/{e}": outcome(r) for e, r in records.items()}
    shown = records[key.split("/", 1)[1]]
    assert state["ends"] == [key] and outcome(shown) in state["end"]
    ticks = snapshot_ticks(out / "snapshots" / f"{shown['episode_id']}.snap.jsonl.gz")
    assert state["held"] == state["received"] == len(ticks) == shown["steps"]
    assert tab.evaluate("() => viewer.ticks") == ticks                # every tick, as recorded
    # the page drew the last tick: every node's status (and colour class) and the state are its
    last = tab.evaluate("""() => ({current: viewer.current, state: document.getElementById('now-state').textContent,
        rows: [...document.querySelectorAll('#tree .row')].map(r => [+r.dataset.id, r.dataset.status, r.className])})""")
    assert last["current"] == len(ticks) - 1 and last["state"] == ticks[-1]["state"]
    assert "".join(code for _, code, _ in sorted(last["rows"])) == ticks[-1]["status"]
    for _, code, cls in last["rows"]:
        assert f"st-{STATUS_NAMES[code]}" in cls.split()


SUITE = """version: 1
name: livebrowser
scenes: {generator: apartment, seeds: [1, 2, 3]}
episodes_per_scene: 1
protocol: {max_steps: 60}
"""


def test_the_page_goes_on_to_the_next_episode_as_it_starts(tab, tmp_path):
    (tmp_path / "suite.yaml").write_text(SUITE)
    with TickFeed() as feed:
        server = feed.add_listener(LiveServer(feed, port=0))
        tab.goto(server.url)
        tab.check("#follow-next")
        result = {}
        run = threading.Thread(target=lambda: result.update(r=run_trial(
            ROOT / "trees" / "consistnav.yaml", tmp_path / "suite.yaml", tmp_path / "out", workers=1,
            episode_fn=harness_episode, sampler=synthetic_sampler, progress=False, feed=feed,
            options={"step_seconds": 0.02})))
        run.start()
        one_at_a_time = poll(lambda: (s := tab.evaluate(STATE))["finished"] and len(s["running"]) == 1)
        assert poll(lambda: len(tab.evaluate(STATE)["ends"]) == 3), tab.evaluate(STATE)
        run.join(timeout=300)
        state = tab.evaluate(STATE)
    records = result["r"].records
    assert one_at_a_time                                             # one worker: one running at a time
    assert state["ends"] == [f"consistnav/{r['episode_id']}" for r in records]   # each, as it started
    assert dict(state["finished"]) == {f"consistnav/{r['episode_id']}": outcome(r) for r in records}
    assert outcome(records[-1]) in state["end"] and state["held"] == records[-1]["steps"]
