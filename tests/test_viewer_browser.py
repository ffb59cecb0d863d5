"""The viewer page in a real headless Chromium (Debian's, driven by Playwright).

Each test opens a page that ``consistnav-bt view`` wrote, from ``file://``, and checks what a
person would see against the snapshot itself: every node's colour class and the state band
at a tick, the markers, the keyboard, the banner of a damaged file, the map and the camera.
Without Chromium (or Playwright) every test here is skipped, and the run ends with one loud
line saying so (``tests/conftest.py``).
"""

from __future__ import annotations

import browser
import pytest

pytestmark = pytest.mark.skipif(browser.missing() is not None, reason=f"viewer browser tests: {browser.missing()}")

from viewer_snapshots import (lookalike_script, record_episode, record_harness,  # noqa: E402
                              transitions)

from consistnav_bt.cli import main  # noqa: E402
from consistnav_bt.debug import format as fmt  # noqa: E402
from consistnav_bt.debug import frames  # noqa: E402
from consistnav_bt.debug.expressions import matching_ticks  # noqa: E402

WHEN = "state == VERIFY and action == LEFT"


@pytest.fixture(scope="module")
def chromium():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = browser.launch(pw)
        yield b
        b.close()


@pytest.fixture(scope="module")
def lookalike(tmp_path_factory):
    """The look-alike episode, its page (with --when) and the snapshot."""
    folder = tmp_path_factory.mktemp("viewer")
    snap = record_harness(folder / "lookalike.snap.jsonl.gz")
    page = folder / "lookalike.html"
    assert main(["view", str(snap.path), "-o", str(page), "--when", WHEN]) == 0
    return page, snap


@pytest.fixture
def open_page(chromium):
    """``open_page(path)``: a fresh tab showing the page, with every request it makes recorded
    (``ready=False`` for a page without the viewer, such as a run's index)."""
    pages = []

    def opener(path, ready=True):
        page = chromium.new_page(viewport={"width": 1400, "height": 900})
        page.requests = []
        page.errors = []
        page.on("request", lambda r: page.requests.append(r.url))
        page.on("pageerror", lambda e: page.errors.append(str(e)))
        page.goto(path.resolve().as_uri())
        if ready:
            page.wait_for_selector("body[data-ready='1']", timeout=15000)
        pages.append(page)
        return page

    yield opener
    for p in pages:
        assert p.errors == [], p.errors  # no script error on any page
        p.close()


SHOWN = """() => ({
  current: viewer.current,
  tickInput: document.getElementById('tick-input').value,
  scrub: document.getElementById('scrub').value,
  state: document.getElementById('now-state').textContent,
  stateClass: document.getElementById('now-state').className,
  rows: [...document.querySelectorAll('#tree .row')].map(r => [+r.dataset.id, r.dataset.status, r.className]),
  bandAtCursor: (() => {
    const n = viewer.current;
    const seg = [...document.querySelectorAll('#band .seg')].find(s => +s.dataset.from <= n && n <= +s.dataset.to);
    return seg ? [seg.dataset.state, seg.className] : null;
  })(),
})"""


def assert_shows(page, snap, n):
    """The page shows tick ``n`` as the snapshot holds it: every node, the state, the band."""
    got = page.evaluate(SHOWN)
    tick = snap.ticks[n]
    assert got["current"] == n and got["tickInput"] == str(n) and got["scrub"] == str(n)
    assert len(got["rows"]) == len(snap.nodes)
    for node_id, status, cls in got["rows"]:
        code = tick.status[node_id]
        classes = cls.split()
        assert status == code, (n, node_id)
        assert f"st-{fmt.STATUS_NAMES[code]}" in classes, (n, node_id, cls)
        assert sum(c.startswith("st-") for c in classes) == 1, cls
        assert ("ticked" in classes) == (code != "."), (n, node_id, cls)
    assert got["state"] == tick.state and f"state-{tick.state}" in got["stateClass"].split()
    assert got["bandAtCursor"] == [tick.state, f"seg state-{tick.state}"]


def expected_markers(snap) -> list[tuple[int, str]]:
    """The markers the page must show, computed here from the snapshot."""
    out = [(t, "failover" if to == "FAILOVER" else "state") for t, _, to in transitions(snap)]
    collided = False
    for tick in snap.ticks:
        if tick.index > 0 and "/guard/events" in tick.changed:
            out.append((tick.index, "guard"))
        if "/obs/collided" in tick.changed:
            collided = tick.changed["/obs/collided"] is True
        if collided:
            out.append((tick.index, "collision"))
        if tick.action == "STOP":
            out.append((tick.index, "stop"))
    out += [(t, "when") for t in matching_ticks(snap, WHEN)]
    return sorted(out)


def test_every_node_and_the_state_band_equal_the_snapshot_at_each_tick(open_page, lookalike):
    page_path, snap = lookalike
    page = open_page(page_path)
    assert_shows(page, snap, 0)
    failover = next(t for t, _, to in transitions(snap) if to == "FAILOVER")
    verify = next(t for t, _, to in transitions(snap) if to == "VERIFY")
    for n in sorted({1, verify, verify + 1, failover, failover + 1, len(snap.ticks) // 2, len(snap.ticks) - 1}):
        page.locator("#scrub").fill(str(n))
        assert_shows(page, snap, n)
    # the band: one segment per run of a state, in order, covering every tick
    segs = page.evaluate("() => [...document.querySelectorAll('#band .seg')].map(s => [s.dataset.state, +s.dataset.from, +s.dataset.to])")
    runs = []
    for t in snap.ticks:
        if runs and runs[-1][0] == t.state:
            runs[-1][2] = t.index
        else:
            runs.append([t.state, t.index, t.index])
    assert segs == runs


def test_the_keyboard_steps_ticks_and_markers(open_page, lookalike):
    page_path, snap = lookalike
    page = open_page(page_path)
    last = len(snap.ticks) - 1
    for _ in range(3):
        page.keyboard.press("ArrowRight")
    assert_shows(page, snap, 3)
    page.keyboard.press("ArrowLeft")
    assert_shows(page, snap, 2)
    page.keyboard.press("Shift+ArrowRight")
    assert_shows(page, snap, 12)
    page.keyboard.press("End")
    assert_shows(page, snap, last)
    page.keyboard.press("Home")
    assert_shows(page, snap, 0)
    marks = sorted({t for t, _ in expected_markers(snap)})
    visited = []
    for _ in range(len(marks)):
        page.keyboard.press("n")
        visited.append(page.evaluate("viewer.current"))
    assert visited == marks
    page.keyboard.press("n")  # past the last marker: stays
    assert page.evaluate("viewer.current") == marks[-1]
    page.keyboard.press("p")
    assert_shows(page, snap, marks[-2])
    # the scrubber keeps the focus: one key press is still one tick
    page.locator("#scrub").focus()
    page.keyboard.press("ArrowRight")
    assert page.evaluate("viewer.current") == marks[-2] + 1


def test_the_markers_are_the_snapshots_events_and_a_click_lands_on_its_tick(open_page, lookalike):
    page_path, snap = lookalike
    page = open_page(page_path)
    shown = page.evaluate("() => [...document.querySelectorAll('#markers .marker')].map(m => [+m.dataset.tick, m.dataset.kind])")
    assert sorted(map(tuple, shown)) == expected_markers(snap)
    kinds = {k for _, k in shown}
    assert {"state", "failover", "stop", "when"} <= kinds
    failover = next(t for t, _, to in transitions(snap) if to == "FAILOVER")
    page.locator(f"#markers .marker.kind-failover[data-tick='{failover}']").click()
    assert_shows(page, snap, failover)
    assert page.evaluate("document.getElementById('now-state').textContent") == "FAILOVER"
    stop = next(t.index for t in snap.ticks if t.action == "STOP")
    page.locator(f"#markers .marker.kind-stop[data-tick='{stop}']").click()
    assert_shows(page, snap, stop)
    assert page.evaluate("document.getElementById('now-action').textContent") == "STOP"
    # hiding a kind removes its markers, and n/p skip it
    page.locator("input[data-kind='when']").uncheck()
    assert page.locator("#markers .marker.kind-when").count() == 0
    assert page.locator("#markers .marker.kind-failover").count() == 1


def test_the_blackboard_shows_the_tick_and_highlights_what_changed(open_page, lookalike):
    page_path, snap = lookalike
    page = open_page(page_path)
    n = next(t for t, _, to in transitions(snap) if to == "FAILOVER")
    page.locator("#scrub").fill(str(n))
    rows = page.evaluate("""() => [...document.querySelectorAll('#bb-body tr')].filter(r => !r.hidden)
        .map(r => [r.dataset.key, r.classList.contains('changed'), r.cells[1].textContent])""")
    values = snap.blackboard_at(n)
    assert [r[0] for r in rows] == sorted(values)
    changed = {k for k, c, _ in rows if c}
    assert changed == set(snap.ticks[n].changed) and "/exec/state" in changed
    text = {k: v for k, _, v in rows}
    assert text["/exec/state"] == '"FAILOVER"' and text["/obs/step"] == str(snap.ticks[n].step)


def test_the_candidate_table_sorts_and_a_node_shows_its_params_and_keys(open_page, lookalike):
    page_path, snap = lookalike
    page = open_page(page_path)
    page.keyboard.press("End")
    table = frames.candidates_at(snap.ticks, len(snap.ticks) - 1)
    col = table["columns"].index("c_hat")

    def shown():
        return page.evaluate("() => [...document.querySelectorAll('#candidates tbody tr')].map(r => +r.dataset.id)")

    page.locator("#candidates th[data-col='c_hat']").click()
    by_c = [r[0] for r in sorted(table["rows"], key=lambda r: (-r[col], r[0]))]
    assert shown() == by_c
    page.locator("#candidates th[data-col='c_hat']").click()
    assert shown() == [r[0] for r in sorted(table["rows"], key=lambda r: (r[col], r[0]))]
    active = snap.blackboard_at(len(snap.ticks) - 1)["/exec/active"]
    assert page.evaluate("() => +document.querySelector('#candidates tr.active').dataset.id") == active
    # a leaf's params and blackboard keys, on click
    node = next(x for x in snap.nodes if x.params and x.reads)
    page.locator(f"#node-{node.id}").click()
    details = page.locator("#details").inner_text()
    assert node.name in details and all(k in details for k in node.params) and all(k in details for k in node.reads)
    assert f"{node.source[0]}:{node.source[1]}" in details


def test_the_candidate_table_is_the_memory_at_each_tick(open_page, tmp_path):
    """A crowded memory (about 80 candidates, a few rows changing a tick): the page folds the
    recorded rows into the same table as the snapshot's reader, and shows every row."""
    from consistnav_bt.stack.harness import crowded_script

    snap = record_harness(tmp_path / "crowded.snap.jsonl.gz", script=crowded_script(60), max_steps=40)
    html = tmp_path / "crowded.html"
    assert main(["view", str(snap.path), "-o", str(html)]) == 0
    page = open_page(html)
    for n in (0, 1, 17, 39, 5):
        expected = frames.candidates_at(snap.ticks, n)
        got = page.evaluate(f"(() => {{ const c = viewer.candidatesAt({n}); return [c.full, c.table.size, c.table.rows.filter(r => r)]; }})()")
        assert got == [True, expected["size"], expected["rows"]], n
        page.locator("#scrub").fill(str(n))
        assert page.locator("#candidates tbody tr").count() == expected["size"]


def test_a_subtree_folds(open_page, lookalike):
    page_path, snap = lookalike
    page = open_page(page_path)
    parent = next(n for n in snap.nodes if n.children and n.id > 0)
    child = parent.children[0]
    assert page.locator(f"#node-{child}").is_visible()
    page.locator(f"#node-{parent.id} .tog").click()
    assert not page.locator(f"#node-{child}").is_visible()
    page.locator(f"#node-{parent.id} .tog").click()
    assert page.locator(f"#node-{child}").is_visible()


def test_a_truncated_snapshot_shows_the_banner_and_the_ticks_it_holds(open_page, lookalike, tmp_path):
    page_path, snap = lookalike
    with open(snap.path, "rb") as f:
        raw = f.read()
    cut = tmp_path / "cut.snap.jsonl.gz"
    cut.write_bytes(raw[: int(len(raw) * 0.6)])
    html = tmp_path / "cut.html"
    assert main(["view", str(cut), "-o", str(html)]) == 0
    page = open_page(html)
    banner = page.locator("#banner")
    assert banner.is_visible()
    from consistnav_bt.debug.reader import read_snapshot

    held = read_snapshot(cut)
    assert f"read ticks 0..{len(held.ticks) - 1}" in banner.inner_text()
    page.keyboard.press("End")
    assert_shows(page, held, len(held.ticks) - 1)
    assert page.evaluate("document.getElementById('scrub').max") == str(len(held.ticks) - 1)
    # a complete file has no banner
    whole = open_page(page_path)
    assert not whole.locator("#banner").is_visible()


def test_a_snapshot_cut_before_its_first_tick_still_opens(open_page, lookalike, tmp_path):
    _, snap = lookalike
    with open(snap.path, "rb") as f:
        raw = f.read()
    import zlib

    first = zlib.decompressobj(31)
    first.decompress(raw)
    header_only = raw[: len(raw) - len(first.unused_data)]  # the header's gzip member alone
    cut = tmp_path / "header.snap.jsonl.gz"
    cut.write_bytes(header_only)
    html = tmp_path / "header.html"
    assert main(["view", str(cut), "-o", str(html)]) == 0
    page = open_page(html)
    assert "read no ticks" in page.locator("#banner").inner_text()
    assert page.locator("#tree .row").count() == len(snap.nodes)
    assert page.evaluate("viewer.current") == -1
    page.keyboard.press("ArrowRight")  # nothing to step to, and no error
    assert page.evaluate("viewer.current") == -1


def test_a_page_without_frames_says_so_and_fetches_nothing(open_page, tmp_path):
    snap = record_harness(tmp_path / "plain.snap.jsonl.gz", frames=False, max_steps=20)
    html = tmp_path / "plain.html"
    assert main(["view", str(snap.path), "-o", str(html)]) == 0
    page = open_page(html)
    assert "not recorded" in page.locator("#frame-note").inner_text()
    assert not page.locator("#frame").is_visible()
    pcm = snap.blackboard_at(len(snap.ticks) - 1)["/memory/pcm"]["snapshot"]
    assert page.locator("#cand-caption").inner_text().startswith(f"top {len(pcm['rows'])} of {pcm['size']} candidates")
    assert page.requests == [html.resolve().as_uri()]  # the page itself, nothing else


def test_the_map_and_the_camera_of_a_real_episode(open_page, tmp_path):
    """The page's map at a tick equals the recorded map folded in Python; the frame shows."""
    snap = record_episode(tmp_path / "ep.snap.jsonl.gz", steps=30)
    html = tmp_path / "ep.html"
    assert main(["view", str(snap.path), "-o", str(html)]) == 0
    page = open_page(html)
    for n in (0, 7, 29, 13):  # out of order: keyframes are reused
        grid, cells = frames.map_at(snap.ticks, n)
        got = page.evaluate(f"viewer.mapAt({n}).join('')")  # one digit per cell, row-major
        assert got == "".join(map(str, cells.reshape(-1).tolist())), n
        assert str(frames.OCCUPIED) in got and str(frames.FREE) in got
    page.keyboard.press("End")
    page.wait_for_function("document.getElementById('frame').naturalWidth > 0")
    assert page.evaluate("document.getElementById('frame').naturalWidth") == 160
    boxes = snap.ticks[-1].view["boxes"]
    assert page.locator("#boxes .box").count() == len(boxes)
    assert page.requests[0] == html.resolve().as_uri()
    assert all(u.startswith(("file:", "data:")) for u in page.requests)


def test_the_run_index_sorts_its_episodes(open_page, tmp_path):
    run = tmp_path / "run"
    (run / "snapshots").mkdir(parents=True)
    import json

    steps = {"ep-a": 40, "ep-b": 25, "ep-c": 33}
    for ep, k in steps.items():
        record_harness(run / "snapshots" / f"{ep}.snap.jsonl.gz", script=lookalike_script(), max_steps=k)
    from consistnav_bt.trials.record import EpisodeRecord

    (run / "episodes.jsonl").write_text("".join(json.dumps(EpisodeRecord(
        episode_id=ep, scene="s", scene_seed=1, target="sofa", seed=1, success=ep == "ep-c", steps=k,
        max_steps=300, final_state="SEARCH", failure_cause="success" if ep == "ep-c" else "timeout").to_dict())
        + "\n" for ep, k in steps.items()))
    out = tmp_path / "pages"
    assert main(["view", str(run), "-o", str(out)]) == 0
    page = open_page(out / "index.html", ready=False)
    order = lambda: page.evaluate("() => [...document.querySelectorAll('#episodes tbody tr')].map(r => r.cells[0].textContent)")  # noqa: E731
    assert order() == ["ep-a", "ep-b", "ep-c"]
    page.locator("#episodes th", has_text="steps").click()
    assert order() == ["ep-b", "ep-c", "ep-a"]
    page.locator("#episodes th", has_text="steps").click()
    assert order() == ["ep-a", "ep-c", "ep-b"]
    page.locator("#episodes th", has_text="success").click()
    assert order()[-1] == "ep-c"
    page.locator("a", has_text="ep-b").click()
    page.wait_for_selector("body[data-ready='1']")
    assert page.evaluate("viewer.ticks.length") == 25
