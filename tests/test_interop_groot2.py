"""Groot2's live protocol: our publisher answers like BT.CPP's Groot2Publisher.

Both publishers serve the same exported tree (ours fed the py_trees statuses of each tick,
BT.CPP's ticking the same tree with stubs returning the same statuses); a pyzmq client on
loopback asks both ``T``, ``S`` and ``B`` and compares header and payload layout: the status
reply byte for byte, the blackboard reply byte for byte, the tree reply as XML (but for what
behaviortreepy's port-less stubs cannot write, see ``oracle.normalize``).
"""

from __future__ import annotations

import struct
import sys
import xml.etree.ElementTree as ET

import btcpp_oracle as oracle
import py_trees
import pytest

from consistnav_bt.engine.tree.controls import Placeholder
from consistnav_bt.errors import InputError
from consistnav_bt.interop import btcpp_model as bm
from consistnav_bt.interop.btcpp_export import export_tree, tree_nodes
from consistnav_bt.interop.groot2 import Groot2Publisher
from consistnav_bt.tree import compile_file, load_registry

REGISTRY = load_registry(builtin=False, classes=[Placeholder])

SUB = """version: 1
name: leg
root:
  sequence: [{Placeholder: {name: l1, type: Act, sequence: [RUNNING, SUCCESS]}}, {inverter: {Placeholder: {name: l2, type: Cond, kind: Condition, status: FAILURE}}}]
"""
TREE = """version: 1
name: main
subtrees: {leg: leg.yaml}
root:
  selector:
    - Placeholder: {name: c, type: Cond, kind: Condition, sequence: [FAILURE, FAILURE, FAILURE], status: SUCCESS}
    - sequence:
        memory: true
        children:
          - subtree: leg
          - parallel:
              policy: success_on_one
              children:
                - Placeholder: {name: p1, type: Act, sequence: [RUNNING, RUNNING]}
                - Placeholder: {name: p2, type: Act, sequence: [RUNNING, SUCCESS]}
"""


class Seen(py_trees.visitors.VisitorBase):
    def __init__(self):
        super().__init__(full=False)
        self.seen = {}

    def initialise(self):
        self.seen = {}

    def run(self, behaviour):
        self.seen[behaviour] = behaviour.status


@pytest.fixture
def pair(tmp_path):
    """(our publisher, its compiled tree, its visitor, BT.CPP's tree, stubs, BT.CPP's port)."""
    oracle.require()
    (tmp_path / "leg.yaml").write_text(SUB)
    (tmp_path / "main.yaml").write_text(TREE)
    ct = compile_file(tmp_path / "main.yaml", registry=REGISTRY, check_state_graph=False)
    scripts = {n.name: list(n.p.sequence) + [n.p.status] * 20 for n in tree_nodes(ct.root)
               if isinstance(n, Placeholder)}
    stubs = oracle.Stubs(scripts)
    theirs = oracle.load(export_tree(ct, REGISTRY).xml(), stubs)
    their_port = oracle.free_port()
    reference = oracle.bt.Groot2Publisher(theirs, their_port)
    ours = Groot2Publisher(ct, oracle.free_port(), registry=REGISTRY)
    seen = Seen()
    ct.tree.visitors.append(seen)
    yield ours, ct, seen, theirs, stubs, their_port
    ours.close()
    del reference


def test_status_replies_equal_bt_cpps_tick_after_tick(pair):
    ours, ct, seen, theirs, stubs, their_port = pair
    initial = oracle.ask(their_port, "S")
    assert oracle.ask(ours.port, "S")[1] == initial[1]           # all IDLE, BT.CPP's node order
    for i in range(6):
        stubs.tick = i
        theirs.tick_exactly_once()
        ct.tree.tick()
        ours.update(dict(seen.seen))
        a, b = oracle.ask(their_port, "S", request_id=i), oracle.ask(ours.port, "S", request_id=i)
        assert b[1] == a[1], f"tick {i}"
        assert len(a[0]) == len(b[0]) == 22 and a[0][:6] == b[0][:6] == struct.pack("<BBI", 2, ord("S"), i)
    assert any(code >= 10 for code in a[1][2::3])                # IDLE-from codes after completions


def test_a_snapshot_status_string_feeds_the_publisher_like_the_statuses(pair, tmp_path):
    ours, ct, seen, *_ = pair
    from consistnav_bt.debug import format as fmt
    twin = Groot2Publisher(ct, oracle.free_port(), registry=REGISTRY)
    try:
        nodes = tree_nodes(ct.root)
        for _ in range(5):
            ct.tree.tick()
            ours.update(dict(seen.seen))
            twin.update("".join(fmt.STATUS_CODES[seen.seen[n]] if n in seen.seen else fmt.NOT_TICKED
                                for n in nodes))
            assert twin.status_payload() == ours.status_payload()
    finally:
        twin.close()


def test_the_tree_reply_is_bt_cpps_write_tree_to_xml(pair):
    ours, *_rest, their_port = pair
    a, b = oracle.ask(their_port, "T"), oracle.ask(ours.port, "T")
    assert oracle.normalize(b[1].decode()) == oracle.normalize(a[1].decode())
    for header in (a[0], b[0]):                                  # tree ids: version 4, variant 10
        assert (header[6 + 6] & 0xF0) == 0x40 and (header[6 + 8] & 0xC0) == 0x80
    uids = [int(e.get("_uid")) for e in ET.fromstring(b[1]).iter() if e.get("_uid")]
    assert sorted(uids) == list(range(1, len(uids) + 1))


def test_the_blackboard_reply_is_the_same_msgpack(pair):
    ours, ct, seen, theirs, stubs, their_port = pair
    values = {"count": 3, "big": 70000, "neg": -100, "half": 0.5, "tenth": 0.1, "name": "chair"}
    board = theirs.root_blackboard()
    for k, v in values.items():
        {int: board.set_int, float: board.set_double, str: board.set_string}[type(v)](k, v)
    ours.update("." * len(tree_nodes(ct.root)), values)
    leg = ours.instance.subtrees[1].groot_name
    assert leg == "leg::4"                                         # BT.CPP's instance name
    names = f"main;{leg};nothing".encode()
    a, b = oracle.ask(their_port, "B", names), oracle.ask(ours.port, "B", names)
    assert b[1] == a[1] and a[1].startswith(b"\x82\xa6leg::4\xc0\xa4main\x86")  # leg (empty): nil; main: its 6 keys
    assert oracle.ask(ours.port, "B", b"nothing")[1] == oracle.ask(their_port, "B", b"nothing")[1] == b"\xc0"


def test_errors_are_answered_like_bt_cpp(pair):
    ours, *_rest, their_port = pair
    import zmq
    for port in (ours.port, their_port):
        s = zmq.Context.instance().socket(zmq.REQ)
        s.setsockopt(zmq.RCVTIMEO, 20000)
        s.connect(f"tcp://127.0.0.1:{port}")
        s.send(b"bad")
        assert s.recv_multipart() == [b"error", b"wrong request header"]
        s.close(linger=0)
    assert oracle.ask(ours.port, "B")[0] == oracle.ask(their_port, "B")[0] == b"error"


def test_recording_returns_the_transitions_since_it_started(pair):
    ours, ct, seen, *_ = pair
    assert len(oracle.ask(ours.port, "r", b"start")) == 2
    ct.tree.tick()
    ours.update(dict(seen.seen))
    body = oracle.ask(ours.port, "t")[1]
    assert body and len(body) % 9 == 0
    uids = {int.from_bytes(body[i + 6:i + 8], "little") for i in range(0, len(body), 9)}
    assert 1 in uids
    assert oracle.ask(ours.port, "t")[1] == b""                   # taken once


def test_it_binds_loopback_unless_told_otherwise(tmp_path):
    (tmp_path / "t.yaml").write_text("version: 1\nname: t\nroot: Success\n")
    ct = compile_file(tmp_path / "t.yaml", registry=REGISTRY)
    import zmq
    with Groot2Publisher(ct, oracle.free_port(), registry=REGISTRY) as pub:
        assert pub._server.getsockopt(zmq.LAST_ENDPOINT).decode() == f"tcp://127.0.0.1:{pub.port}"
        assert pub._publisher.getsockopt(zmq.LAST_ENDPOINT).decode() == f"tcp://127.0.0.1:{pub.port + 1}"
        with pytest.raises(InputError) as taken:
            Groot2Publisher(ct, pub.port, registry=REGISTRY)
        assert taken.value.code == "bad-port"


def test_without_pyzmq_the_error_is_one_line(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "zmq", None)
    (tmp_path / "t.yaml").write_text("version: 1\nname: t\nroot: Success\n")
    with pytest.raises(InputError) as err:
        Groot2Publisher(compile_file(tmp_path / "t.yaml", registry=REGISTRY), 1667, registry=REGISTRY)
    assert "pip install 'consistnav-bt[interop]'" in str(err.value) and "\n" not in str(err.value)


def test_the_builtin_models_we_ship_are_bt_cpps():
    oracle.require()
    assert [(m.id, m.kind, [(p.name, p.direction, p.type, p.default, p.description) for p in m.ports])
            for m in bm.builtins().values()] == \
        [(m["id"], m["kind"], [(p["name"], p["direction"], p.get("type"), p.get("default"), p.get("description", ""))
                               for p in m["ports"]]) for m in oracle.builtin_models()]
