"""The tick feed (consistnav_bt.trials.feed, feed_client): every tick of every episode, in
order, and its end, from the workers to the trial's parent; a dead, slow or failing feed or
listener never fails an episode.

The episodes are ``harness_episode``: ``trees/consistnav.yaml`` ticked on the world-free
harness (about 26 ticks each, no pybullet), recorded with ``--snapshots all`` too, so what
the feed delivered is compared with what the recorder wrote into the files.
"""

from __future__ import annotations

import gzip
import json
import socket
import struct
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from consistnav_bt.debug.recorder import SnapshotRecorder
from consistnav_bt.trials import feed_client
from consistnav_bt.trials.feed import FeedAddress, FeedListener, TickFeed
from consistnav_bt.trials.feed_client import FeedClient
from consistnav_bt.trials.record import comparable
from consistnav_bt.trials.runner import run_trial
from consistnav_bt.trials.synthetic import (SyntheticSpec, harness_episode, synthetic_episode,
                                            synthetic_sampler)
from consistnav_bt.trials.worker import EpisodeContext

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / "trees" / "consistnav.yaml"
SUITE = """version: 1
name: feedtest
scenes: {generator: apartment, seeds: [1, 2]}
episodes_per_scene: 2
protocol: {max_steps: 60}
"""


def poll(predicate, tries=3000, pause=0.01):
    """``predicate`` checked a bounded number of times (a count, not a clock)."""
    for _ in range(tries):
        if predicate():
            return True
        time.sleep(pause)
    return bool(predicate())


class Collect(FeedListener):
    """Every event, in the order the feed delivered them."""

    def __init__(self):
        self.events = []

    def on_run(self, run):
        self.events.append(("run", run.label, run.tree_path))

    def on_header(self, episode):
        self.events.append(("header", episode.key, episode.header))

    def on_tick(self, episode, tick):
        self.events.append(("tick", episode.key, tick.index, tick.line))

    def on_end(self, episode):
        self.events.append(("end", episode.key, episode.record, dict(episode.end or {})))


@pytest.fixture
def suite(tmp_path):
    path = tmp_path / "feed.yaml"
    path.write_text(SUITE)
    return path


def trial(suite, out, **kw):
    kw.setdefault("episode_fn", harness_episode)
    kw.setdefault("sampler", synthetic_sampler)
    kw.setdefault("progress", False)
    return run_trial(TREE, suite, out, **kw)


def snapshot_lines(path: Path) -> tuple[dict, list[dict], dict]:
    """(header, tick lines, end line) exactly as the recorder wrote them."""
    with gzip.open(path, "rt") as f:
        lines = [json.loads(line) for line in f]
    return lines[0], lines[1:-1], lines[-1]


@pytest.mark.parametrize("backend", ["local", "ray"])
def test_the_feed_gets_every_tick_in_order_and_each_end(suite, tmp_path, backend):
    with TickFeed() as feed:
        seen = feed.add_listener(Collect())
        result = trial(suite, tmp_path / "out", workers=2, backend=backend, snapshots="all", feed=feed)
        assert feed.idle()
    assert [e[:2] for e in seen.events if e[0] == "run"] == [("run", "consistnav")]
    assert len(result.records) == 4 and all(r["error"] is None for r in result.records)
    for record in result.records:
        key = f"consistnav/{record['episode_id']}"
        mine = [e for e in seen.events if e[0] != "run" and e[1] == key]
        header, ticks, end = snapshot_lines(tmp_path / "out" / "snapshots" / f"{record['episode_id']}.snap.jsonl.gz")
        assert [e[0] for e in mine] == ["header"] + ["tick"] * len(ticks) + ["end"]
        assert mine[0][2] == header                                  # the recorder's header
        assert [e[2] for e in mine[1:-1]] == list(range(len(ticks)))   # in order, no gap
        assert [e[3] for e in mine[1:-1]] == ticks                   # the recorder's lines
        assert len(ticks) == record["steps"] > 0
        assert mine[-1][2] == record                                 # the end carries the record
        assert mine[-1][3] == {**end, "sent": len(ticks), "dropped": 0}


def test_watching_does_not_change_the_run_hash_and_a_resume_with_a_feed_is_accepted(suite, tmp_path):
    out = tmp_path / "out"
    trial(suite, out, episode_fn=synthetic_episode, workers=1)
    before = json.loads((out / "run.json").read_text())["run_hash"]
    with TickFeed() as feed:
        again = trial(suite, out, episode_fn=synthetic_episode, workers=1, resume=True, feed=feed)
    assert again.ran == 0
    assert json.loads((out / "run.json").read_text())["run_hash"] == before


def dead_address() -> FeedAddress:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    return FeedAddress("127.0.0.1", port, b"k" * 32, "dead")


def test_a_dead_feed_does_not_fail_the_episodes(suite, tmp_path):
    plain = trial(suite, tmp_path / "plain", workers=2)
    feed = TickFeed()
    feed.close()                                                     # dead before the run starts
    fed = trial(suite, tmp_path / "fed", workers=2, feed=feed)
    assert {r["episode_id"]: comparable(r) for r in fed.records} == \
        {r["episode_id"]: comparable(r) for r in plain.records}
    assert all(r["error"] is None for r in fed.records)


def task(episode_id="e0", target="chair"):
    return SimpleNamespace(episode_id=episode_id, seed=7, scene="s", scene_seed=1, target=target,
                           spec=SyntheticSpec(target, 3.0, True), index=0)


def test_a_dead_feed_drops_and_counts_every_line_in_the_worker(monkeypatch):
    address = dead_address()
    client = FeedClient(address)
    monkeypatch.setitem(feed_client._CLIENTS, (address.host, address.port), client)
    sinks = []

    class Sink(feed_client.EpisodeSink):
        def __init__(self, *a):
            super().__init__(*a)
            sinks.append(self)

    monkeypatch.setattr(feed_client, "EpisodeSink", Sink)
    fields = harness_episode(task(), EpisodeContext(tree_path=str(TREE), feed=address))
    plain = harness_episode(task(), EpisodeContext(tree_path=str(TREE)))
    assert {k: v for k, v in fields.items() if k != "timings"} == \
        {k: v for k, v in plain.items() if k != "timings"}
    assert fields["steps"] > 0 and fields["final_state"] == "SUCCESS"
    assert poll(lambda: client.failed is not None)
    assert "ConnectionRefused" in client.failed
    assert client.sent == 0 and client.dropped >= 2                   # nothing left; header, end
    assert sinks[0].sent + sinks[0].dropped == fields["steps"]        # every tick counted


class StuckSocket:
    """A non-blocking socket of a feed that takes the episode's header, then nothing until
    ``release`` is set (its buffers full: a stuck parent); ``messages`` is what it took."""

    def __init__(self, release):
        self.release = release
        self.data = bytearray()

    def send(self, buf):
        if self.data and not self.release.is_set():
            raise BlockingIOError
        n = len(buf) if self.data else 4 + struct.unpack("!i", bytes(buf[:4]))[0]
        self.data += buf[:n]
        return n

    @property
    def messages(self):
        out, i = [], 0
        while i < len(self.data):
            (n,) = struct.unpack("!i", bytes(self.data[i:i + 4]))
            out.append(json.loads(self.data[i + 4:i + 4 + n]))
            i += 4 + n
        return out

    def close(self):
        pass


def test_a_slow_feed_keeps_a_prefix_of_the_ticks_and_never_holds_the_episode_up(monkeypatch):
    release = threading.Event()
    sock = StuckSocket(release)
    monkeypatch.setattr(FeedClient, "_open", lambda self: sock)
    monkeypatch.setattr(feed_client, "DRAIN_SECONDS", 0.05)
    monkeypatch.setattr(SnapshotRecorder, "SINK_EVERY", 2)            # a batch every 2 ticks
    address = FeedAddress("127.0.0.1", 1, b"k" * 32, "slow")
    client = FeedClient(address, max_bytes=8000)                     # room for a few batches
    monkeypatch.setitem(feed_client._CLIENTS, (address.host, address.port), client)
    fields = harness_episode(task(), EpisodeContext(tree_path=str(TREE), feed=address))
    assert not release.is_set() and sock.messages[0]["kind"] == "header"   # it never waited
    release.set()
    assert client.drain(10.0)
    kinds = [m["kind"] for m in sock.messages]
    ticks = [line["tick"] for m in sock.messages if m["kind"] == "ticks" for line in m["lines"]]
    assert kinds[0] == "header" and kinds[-1] == "end" and set(kinds[1:-1]) == {"ticks"}
    assert ticks == list(range(len(ticks))) and 0 < len(ticks) < fields["steps"]   # a prefix
    end = sock.messages[-1]
    assert (end["sent"], end["dropped"]) == (len(ticks), fields["steps"] - len(ticks))
    assert end["end"] == {"end": True, "ticks": fields["steps"]}
    assert client.sent == len(sock.messages) and client.dropped == 1   # one refused batch, then the gap


class Raises(FeedListener):
    def on_tick(self, episode, tick):
        raise RuntimeError("boom")


def test_a_listener_that_raises_is_removed_with_one_line_and_the_trial_goes_on(suite, tmp_path, capfd):
    with TickFeed() as feed:
        feed.add_listener(Raises())
        seen = feed.add_listener(Collect())
        result = trial(suite, tmp_path / "out", workers=1, episodes=2, feed=feed)
        assert feed.idle()
    assert all(r["error"] is None for r in result.records)
    assert sum(e[0] == "tick" for e in seen.events) == sum(r["steps"] for r in result.records)
    lines = [line for line in capfd.readouterr().err.splitlines() if "tick feed" in line]
    assert len(lines) == 1 and "Raises.on_tick raised RuntimeError: boom" in lines[0]


def test_the_parent_keeps_the_lines_of_the_last_finished_episodes_only(suite, tmp_path):
    with TickFeed(keep_finished=1) as feed:
        result = trial(suite, tmp_path / "out", workers=1, feed=feed)
        summaries = feed.summaries()
    assert len(summaries) == 4 and all(s["finished"] for s in summaries)
    latest = summaries[0]                                            # finished ones: latest first
    assert latest["held"] and latest["ticks"] == next(
        r["steps"] for r in result.records if r["episode_id"] == latest["episode"])
    assert [s["held"] for s in summaries[1:]] == [False] * 3
    assert {s["episode"]: (s["success"], s["failure_cause"], s["steps"]) for s in summaries} == \
        {r["episode_id"]: (r["success"], r["failure_cause"], r["steps"]) for r in result.records}


def test_a_client_that_fails_the_handshake_is_refused_and_the_workers_go_on(suite, tmp_path):
    with TickFeed() as feed:
        stranger = FeedClient(FeedAddress(feed.host, feed.port, b"wrong" * 7, "x"))
        stranger.put(b'{"kind": "header"}', force=True)
        assert poll(lambda: stranger.failed is not None)
        assert poll(lambda: feed.rejected == 1)
        seen = feed.add_listener(Collect())
        result = trial(suite, tmp_path / "out", workers=1, episodes=1, feed=feed)
        assert feed.idle()
    assert sum(e[0] == "tick" for e in seen.events) == result.records[0]["steps"]


def test_runs_on_one_feed_are_told_apart_as_an_ablation_s_variants_are(suite, tmp_path):
    with TickFeed() as feed:
        seen = feed.add_listener(Collect())
        a = trial(suite, tmp_path / "a", workers=1, episodes=2, feed=feed, label="pcm")
        b = trial(suite, tmp_path / "b", workers=1, episodes=2, feed=feed, label="pcm")
        assert feed.idle()
        keys = {s["key"] for s in feed.summaries()}
    assert [e[1] for e in seen.events if e[0] == "run"] == ["pcm", "pcm#2"]
    assert keys == {f"{run}/{r['episode_id']}" for run, res in (("pcm", a), ("pcm#2", b)) for r in res.records}
    ends = [e for e in seen.events if e[0] == "end"]
    assert len(ends) == 4 and all(e[3]["dropped"] == 0 for e in ends)
