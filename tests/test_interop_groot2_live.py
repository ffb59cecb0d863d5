"""``trial --groot2``: Groot2's protocol served from the trial's tick feed.

A pyzmq client on loopback asks a smoke trial's publisher (``trial --tree
trees/consistnav.yaml --suite smoke --groot2 PORT --workers 2``, in its own process) for the
tree (``T``: our exported tree, as the publisher of the same compiled tree serves it), the
statuses (``S``: they change between requests while the episode runs) and the blackboard
(``B``); the sockets listen on 127.0.0.1 only. The follower (one episode at a time; an
ablation's next tree on the same port) is checked in-process on small trees.
"""

from __future__ import annotations

import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

zmq = pytest.importorskip("zmq")

from consistnav_bt.interop.btcpp_export import export_tree  # noqa: E402
from consistnav_bt.interop.groot2 import tree_uuid  # noqa: E402
from consistnav_bt.interop.groot2_live import Groot2Follower  # noqa: E402
from consistnav_bt.interop.runtime import Instance  # noqa: E402
from consistnav_bt.trials.feed import TickFeed  # noqa: E402
from consistnav_bt.trials.feed_client import EpisodeSink, FeedClient  # noqa: E402
from consistnav_bt.tree import compile_file, load_registry  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    """A port P with P and P + 1 free on loopback."""
    for _ in range(200):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        if port < 65535:
            try:
                with socket.socket() as t:
                    t.bind(("127.0.0.1", port + 1))
                return port
            except OSError:
                continue
    raise RuntimeError("no two free ports")


def ask(port: int, kind: str, extra: bytes | None = None, request_id: int = 7) -> list[bytes]:
    s = zmq.Context.instance().socket(zmq.REQ)
    s.setsockopt(zmq.RCVTIMEO, 20000)
    s.setsockopt(zmq.LINGER, 0)
    s.connect(f"tcp://127.0.0.1:{port}")
    try:
        s.send_multipart([struct.pack("<BBI", 2, ord(kind), request_id)] + ([extra] if extra is not None else []))
        return s.recv_multipart()
    finally:
        s.close()


def poll(predicate, tries=4000, pause=0.02):
    for _ in range(tries):
        value = predicate()
        if value:
            return value
        time.sleep(pause)
    return predicate()


def listening(port: int) -> set[str]:
    found = set()
    for row in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = row.split()[1], row.split()[3]
        addr, hexport = local.split(":")
        if state == "0A" and int(hexport, 16) == port:
            found.add(socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
    return found


def served_xml(tree: Path) -> str:
    registry = load_registry()
    return Instance(export_tree(compile_file(tree, registry=registry), registry)).xml()


def test_a_smoke_trial_serves_its_tree_and_changing_statuses_to_a_groot2_client(tmp_path):
    port = free_port()
    err_path = tmp_path / "stderr"
    err = open(err_path, "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "consistnav_bt", "trial", "--tree", "trees/consistnav.yaml", "--suite", "smoke",
         "--out", str(tmp_path / "out"), "--groot2", str(port), "--workers", "2", "--no-progress"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err)
    try:
        assert poll(lambda: "groot2: following" in err_path.read_text()), err_path.read_text()
        assert listening(port) == listening(port + 1) == {"127.0.0.1"}      # REP and PUB, loopback only
        head, xml = ask(port, "T")
        expected = served_xml(ROOT / "trees" / "consistnav.yaml")
        assert xml.decode() == expected and head[:6] == struct.pack("<BBI", 2, ord("T"), 7)
        assert head[6:] == tree_uuid(expected)
        first = ask(port, "S")[1]
        assert len(first) == 3 * expected.count("_uid=")                   # uid and status per node
        changed = poll(lambda: ask(port, "S")[1] != first)                 # the episode is ticking
        assert changed
        board = ask(port, "B", b"consistnav")[1]
        assert b"consistnav" in board and b"/exec/state" in board and b"/obs/pose" in board
        assert proc.wait(timeout=300) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        err.close()
    lines = [line for line in err_path.read_text().splitlines() if line.startswith("groot2:")]
    assert lines[0].startswith(f"groot2: serving consistnav (consistnav.yaml) on tcp://127.0.0.1:{port}")
    assert lines[1].startswith("groot2: following consistnav/apartment-000") and "worker pid" in lines[1]
    assert lines[2].endswith("ended; following the next episode that starts")
    assert listening(port) == set()                                        # it stopped with the trial


TREE_A = "version: 1\nname: a\nroot:\n  sequence: [Success, Success]\n"
TREE_B = "version: 1\nname: b\nroot:\n  selector: [Failure, Success, Success]\n"


def test_the_follower_follows_one_episode_at_a_time_and_an_ablations_next_tree(tmp_path):
    (tmp_path / "a.yaml").write_text(TREE_A)
    (tmp_path / "b.yaml").write_text(TREE_B)
    said = []
    port = free_port()
    with TickFeed() as feed:
        follower = feed.add_listener(Groot2Follower(tmp_path / "a.yaml", port=port, say=said.append))
        assert b'ID="a"' in ask(port, "T")[1]
        address = feed.begin_run("b", tree_path=(tmp_path / "b.yaml").resolve())
        assert feed.idle()
        assert b'ID="b"' in ask(port, "T")[1]                              # the next tree, same port
        idle = ask(port, "S")[1]
        client = FeedClient(address)
        one, two = EpisodeSink(client, "b", "e1"), EpisodeSink(client, "b", "e2")
        nodes = [{"id": i} for i in range(4)]
        one.header({"tree": {"nodes": nodes}})
        two.header({"tree": {"nodes": nodes}})
        one.ticks([{"tick": 0, "status": "SFS.", "changed": {"/x": 1}}])
        two.ticks([{"tick": 0, "status": "FFFF", "changed": {"/y": 2}}])
        assert poll(lambda: feed.idle() and follower.updates == 1)
        assert follower.following == "b/e1" and ask(port, "S")[1] != idle
        assert b"/x" in ask(port, "B", b"b")[1] and b"/y" not in ask(port, "B", b"b")[1]
        feed.finish("b", {"episode_id": "e1", "success": True, "steps": 1}, wait=0)
        three = EpisodeSink(client, "b", "e3")
        three.header({"tree": {"nodes": nodes}})
        assert poll(lambda: feed.idle() and follower.following == "b/e3")   # the next one that starts
        assert b"/x" not in ask(port, "B", b"b")[1]                         # a fresh blackboard
        wrong = EpisodeSink(client, "b", "e4")
        feed.finish("b", {"episode_id": "e3", "success": True, "steps": 0}, wait=0)
        wrong.header({"tree": {"nodes": nodes[:2]}})
        assert poll(lambda: feed.idle() and any("not following b/e4" in s for s in said))
    assert follower.followed == ["b/e1", "b/e3"]
    assert said[0].startswith("groot2: serving b (b.yaml)") and "groot2: following b/e1 (worker pid" in said[1]
