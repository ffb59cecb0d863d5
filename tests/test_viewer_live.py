"""The live page's server (consistnav_bt.viewer.live) without a browser, and the command's
``--live`` / ``--groot2`` options: the page, the event stream (list, header, every tick in
order, the end, a resume after Last-Event-ID, ``gone``, ``bye``), the loopback bind and the
Host check, a port in use, a widened bind's warning, usage errors.

The feed is driven in-process: a worker's :class:`FeedClient` and :class:`EpisodeSink`
send hand-made lines, as a worker's recorder would.
"""

from __future__ import annotations

import http.client
import json
import socket
import sys
import threading
import time
from pathlib import Path

import pytest

from consistnav_bt.cli import main
from consistnav_bt.trials.feed import TickFeed
from consistnav_bt.trials.feed_client import EpisodeSink, FeedClient
from consistnav_bt.viewer.live import LiveServer
from consistnav_bt.viewer.page import static_text

ROOT = Path(__file__).resolve().parents[1]


def poll(predicate, tries=3000, pause=0.01):
    for _ in range(tries):
        if predicate():
            return True
        time.sleep(pause)
    return bool(predicate())


class Stream:
    """An event stream read by a thread: ``events`` as ``{"event", "id"?, "data"}`` dicts."""

    def __init__(self, port, path, headers=None):
        self.conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        self.conn.request("GET", path, headers=headers or {})
        self.response = self.conn.getresponse()
        self.events = []
        self.closed = False
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        current = {}
        try:
            for raw in self.response:
                line = raw.decode().rstrip("\n")
                if not line:
                    if current:
                        self.events.append(current)
                    current = {}
                elif not line.startswith(":"):
                    name, _, value = line.partition(": ")
                    current[name] = value
        except OSError:
            pass
        self.closed = True

    def of(self, kind):
        return [e for e in self.events if e["event"] == kind]

    def close(self):
        self.conn.close()


def header(episode):
    return {"format": "consistnav-bt-snapshot", "version": 2,
            "tree": {"name": "t", "nodes": [{"id": 0, "name": "root", "children": []}]},
            "meta": {"episode": episode, "target": "bed", "tree": "t"}, "recording": {"frames": False}}


def tick(i):
    return {"tick": i, "step": i, "state": "SEARCH", "action": "FORWARD", "status": "S",
            "changed": {"/obs/step": i}}


RECORD = {"episode_id": "ep1", "success": False, "failure_cause": "timeout", "steps": 8,
          "final_state": "SEARCH", "error": None}


@pytest.fixture
def live():
    """(feed, server, run address, sink of episode ep1)."""
    feed = TickFeed()
    server = LiveServer(feed, port=0)
    feed.add_listener(server)
    address = feed.begin_run("t")
    sink = EpisodeSink(FeedClient(address), address.run, "ep1")
    yield feed, server, address, sink
    feed.close()


def send_ticks(feed, sink, ticks):
    sink.ticks([tick(i) for i in ticks])
    held = lambda: (ep := feed.get("t/ep1")) is not None and len(ep.ticks) == ticks[-1] + 1  # noqa: E731
    assert poll(held)


def test_the_page_is_the_static_viewer_in_live_mode(live):
    _, server, *_ = live
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    conn.request("GET", "/")
    r = conn.getresponse()
    page = r.read().decode()
    assert r.status == 200 and r.getheader("Content-Type").startswith("text/html")
    assert "connect-src 'self'" in r.getheader("Content-Security-Policy")
    for name in ("viewer.js", "panels.js", "map.js", "live.js", "viewer.css", "live.css"):
        assert static_text(name) in page                   # the static files, inlined
    assert "ConsistNavLive.start(" in page and "<script src" not in page and "http" not in page


def test_it_binds_loopback_unless_widened(live):
    feed, server, *_ = live
    assert server.httpd.socket.getsockname()[0] == "127.0.0.1" and server.url.startswith("http://127.0.0.1:")
    wide = LiveServer(feed, port=0, bind="0.0.0.0")
    try:
        assert wide.httpd.socket.getsockname()[0] == "0.0.0.0" and not wide.loopback
    finally:
        wide.close()


def test_the_stream_sends_the_list_the_header_every_tick_in_order_and_the_end(live):
    feed, server, address, sink = live
    sink.header(header("ep1"))
    send_ticks(feed, sink, range(3))
    s = Stream(server.port, "/events?episode=t/ep1")
    assert poll(lambda: len(s.of("tick")) == 3)            # the ticks so far, replayed
    send_ticks(feed, sink, range(3, 8))                     # then pushed as they come
    sink.end({"end": True, "ticks": 8})
    feed.finish(address.run, RECORD)
    assert poll(lambda: s.of("end"))
    kinds = [e["event"] for e in s.events]
    assert kinds[:2] == ["episodes", "header"] and kinds[-1] == "end"
    assert [json.loads(e["data"]) for e in s.of("tick")] == [tick(i) for i in range(8)]
    assert [e["id"] for e in s.of("tick")] == [str(i) for i in range(1, 9)]
    assert json.loads(s.of("header")[0]["data"])["header"] == header("ep1")
    end = json.loads(s.of("end")[0]["data"])
    assert (end["summary"]["success"], end["summary"]["failure_cause"], end["summary"]["steps"]) == (False, "timeout", 8)
    assert end["end"] == {"end": True, "ticks": 8, "sent": 8, "dropped": 0}
    lists = [json.loads(e["data"])["episodes"] for e in s.of("episodes")]
    assert lists[0][0]["finished"] is False and lists[-1][0]["finished"] is True
    s.close()


def test_a_reconnect_resumes_after_its_last_event_id(live):
    feed, server, address, sink = live
    sink.header(header("ep1"))
    send_ticks(feed, sink, range(6))
    s = Stream(server.port, "/events?episode=t/ep1", headers={"Last-Event-ID": "4"})
    assert poll(lambda: len(s.of("tick")) == 2)
    assert not s.of("header") and [e["id"] for e in s.of("tick")] == ["5", "6"]
    assert [json.loads(e["data"])["tick"] for e in s.of("tick")] == [4, 5]
    s.close()


def test_the_list_and_an_episode_no_longer_held():
    feed = TickFeed(keep_finished=0)
    server = LiveServer(feed, port=0)
    feed.add_listener(server)
    try:
        address = feed.begin_run("t")
        sink = EpisodeSink(FeedClient(address), address.run, "ep1")
        sink.header(header("ep1"))
        sink.ticks([tick(0)])
        assert poll(lambda: feed.get("t/ep1") is not None and len(feed.get("t/ep1").ticks) == 1)
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
        conn.request("GET", "/episodes")
        listed = json.loads(conn.getresponse().read())["episodes"]
        assert [(e["key"], e["finished"], e["ticks"], e["target"]) for e in listed] == [("t/ep1", False, 1, "bed")]
        feed.finish(address.run, RECORD, wait=0)
        s = Stream(server.port, "/events?episode=t/ep1")
        assert poll(lambda: s.of("gone"))
        gone = json.loads(s.of("gone")[0]["data"])
        assert gone["summary"]["failure_cause"] == "timeout" and gone["reason"] == "trimmed"
        s.close()
        feed.finish(address.run, {**RECORD, "episode_id": "ep2"}, wait=0)   # no line ever came
        s = Stream(server.port, "/events?episode=t/ep2")
        assert poll(lambda: s.of("gone"))
        assert json.loads(s.of("gone")[0]["data"])["reason"] == "never"
        s.close()
    finally:
        feed.close()


def test_a_foreign_host_name_is_refused_on_a_loopback_bind(live):
    _, server, *_ = live
    for host, status in ((f"evil.example:{server.port}", 403), (f"localhost:{server.port}", 200),
                         (f"127.0.0.1:{server.port}", 200)):
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
        conn.putrequest("GET", "/episodes", skip_host=True)
        conn.putheader("Host", host)
        conn.endheaders()
        assert conn.getresponse().status == status, host
        conn.close()


def test_the_streams_say_bye_and_the_port_is_released_when_it_closes(live):
    feed, server, *_ = live
    s = Stream(server.port, "/events")
    assert poll(lambda: s.of("episodes"))
    server.close()
    assert poll(lambda: s.of("bye") and s.closed)
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", server.port), timeout=5).close()


# -- the command's options ----------------------------------------------------------------------
def trial_argv(tmp_path, *extra):
    return ["trial", "--tree", "trees/consistnav.yaml", "--suite", "smoke", "--out",
            str(tmp_path / "out"), "--no-progress", *extra]


@pytest.fixture
def taken():
    """A port something already listens on."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    yield s.getsockname()[1]
    s.close()


def test_a_live_port_in_use_is_one_line_and_exit_1_before_anything_runs(tmp_path, taken, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(trial_argv(tmp_path, "--live", str(taken))) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error[bad-port]" in err[0] and f"127.0.0.1:{taken}" in err[0]
    assert not (tmp_path / "out").exists()


def test_a_groot2_port_in_use_is_one_line_and_exit_1(tmp_path, taken, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(trial_argv(tmp_path, "--groot2", str(taken))) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error[bad-port]" in err[0] and "--groot2" in err[0]
    assert not (tmp_path / "out").exists()


def test_groot2_without_pyzmq_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.setitem(sys.modules, "zmq", None)
    assert main(trial_argv(tmp_path, "--groot2")) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error[missing-dependency]" in err[0] and "pyzmq" in err[0]


def test_a_widened_live_bind_warns_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "episodes.jsonl").write_text("")     # the run stops at out-exists
    assert main(trial_argv(tmp_path, "--live", "0", "--live-bind", "0.0.0.0")) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2
    assert err[0].startswith("warning: --live-bind 0.0.0.0: the live page") and "without authentication" in err[0]
    assert "error[out-exists]" in err[1]


@pytest.mark.parametrize("extra, message", [
    (["--live-bind", "0.0.0.0"], "--live-bind goes with --live"),
    (["--groot2-bind", "0.0.0.0"], "--groot2-bind goes with --groot2"),
    (["--live", "70000"], "expected a port in 0..65535"),
    (["--groot2", "65535"], "expected a port in 1..65534"),
    (["--frames"], "--frames needs --snapshots failures, --snapshots all or --live"),
])
def test_usage_errors_exit_2(tmp_path, capsys, monkeypatch, extra, message):
    monkeypatch.chdir(ROOT)
    with pytest.raises(SystemExit) as exit_:
        main(trial_argv(tmp_path, *extra))
    assert exit_.value.code == 2 and message in capsys.readouterr().err


def test_ablate_with_a_live_port_in_use_is_one_line_too(tmp_path, taken, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    argv = ["ablate", "--suite", "smoke", "--out", str(tmp_path / "abl"), "--no-progress", "--live", str(taken)]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error[bad-port]" in err[0]
    assert not (tmp_path / "abl").exists() or not any((tmp_path / "abl").iterdir())
