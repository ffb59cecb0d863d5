"""BehaviorTree.CPP itself (behaviortreepy, BT.CPP 4.8.2) as the reference the interop tests check against.

behaviortreepy's Python nodes cannot declare ports, and BT.CPP refuses any attribute on a
node whose model has no such port. So, as the interop issue prescribes, a document is
loaded the way a BT.CPP program with our leaves compiled in would see it, in three steps:

1. :func:`check_ports` checks every custom node's attributes against the document's own
   ``<TreeNodesModel>`` (known port, value convertible to the port's type), which is what
   BT.CPP would check had the nodes declared those ports;
2. :func:`hide_ports` renames those attributes ``_name`` (BT.CPP keeps attributes that start
   with ``_`` without reading them);
3. :func:`factory` registers a stub for every custom model: actions as stateful actions,
   conditions as simple conditions, decorators as simple decorators with our semantics.
   Each stub returns the statuses scripted for its node *name* (``scripts``), SUCCESS when
   none is left, and logs ``(tick, name, status)`` in ``calls``.

Controls cannot be registered from Python, so a document using Nav2's controls cannot be
loaded here (the tests say so). ``.venv/bin/python tests/btcpp_oracle.py --write-builtins`` rewrites
``consistnav_bt/interop/btcpp_builtins.json`` from this BT.CPP.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from consistnav_bt.interop import btcpp_model as bm

try:
    import behaviortreepy as bt
except ImportError:  # pragma: no cover - the interop extra is part of the test extra
    bt = None

REASON = ("behaviortreepy is not installed: install the interop extra "
          "(pip install -e '.[interop]') to check against BT.CPP")


def require():
    """Skip the calling test, loudly, when behaviortreepy is missing."""
    if bt is None:
        pytest.skip(REASON)
    return bt


def status(name: str):
    return getattr(bt.NodeStatus, name)


_DECORATORS = {
    "FailureIsRunning": lambda s: "RUNNING" if s == "FAILURE" else s,
    "RunningIsFailure": lambda s: "FAILURE" if s == "RUNNING" else s,
    "RunningIsSuccess": lambda s: "SUCCESS" if s == "RUNNING" else s,
}


class Stubs:
    """Scripted statuses by node name, and the log of the calls the stubs received."""

    def __init__(self, scripts: dict[str, list[str]] | None = None, default: str = "SUCCESS"):
        self.scripts = {k: list(v) for k, v in (scripts or {}).items()}
        self.default = default
        self.calls: list[tuple[int, str, str]] = []
        self.tick = 0

    def next(self, node) -> object:
        name = node.name()
        queue = self.scripts.get(name)
        s = queue.pop(0) if queue else self.default
        self.calls.append((self.tick, name, s))
        return status(s)


def models_of(xml_text: str) -> dict[str, bm.Model]:
    root = ET.fromstring(xml_text)
    out = {}
    for tnm in root.iter("TreeNodesModel"):
        for m in tnm:
            ports = tuple(bm.Port(p.get("name"), p.tag.replace("_port", ""), p.get("type"), p.get("default"))
                          for p in m)
            out[m.get("ID")] = bm.Model(m.get("ID"), m.tag, ports)
    return out


def _custom_elements(root, models):
    builtins = bm.builtins()
    for tree in root.iter("BehaviorTree"):
        for e in tree.iter():
            if e.tag in models and e.tag not in builtins:
                yield e


def check_ports(xml_text: str) -> list[str]:
    """What BT.CPP would refuse in the custom nodes' attributes, had they declared their ports."""
    root = ET.fromstring(xml_text)
    models = models_of(xml_text)
    problems = []
    for e in _custom_elements(root, models):
        m = models[e.tag]
        for k, v in e.attrib.items():
            if k == "name" or k.startswith("_"):
                continue
            port = m.port(k)
            if port is None:
                problems.append(f"<{e.tag} name={e.get('name')!r}>: no port {k!r} in its model")
                continue
            why = bm.check_port_text(v, port.type)
            if why:
                problems.append(f"<{e.tag}> port {k}: {why}")
    return problems


def hide_ports(xml_text: str) -> str:
    """The document with the custom nodes' port attributes renamed ``_port``."""
    root = ET.fromstring(xml_text)
    models = models_of(xml_text)
    for e in _custom_elements(root, models):
        for k in [k for k in e.attrib if k != "name" and not k.startswith("_")]:
            e.set("_" + k, e.attrib.pop(k))
    return ET.tostring(root, encoding="unicode")


def factory(xml_text: str, stubs: Stubs, extra: dict[str, str] | None = None):
    """A BT.CPP factory with a stub for every custom model of the document (and ``extra``:
    ``{ID: kind}``, for leaves a document names without modelling them)."""
    require()
    f = bt.BehaviorTreeFactory()
    kinds = {k: m.kind for k, m in models_of(xml_text).items() if k not in bm.builtins()}
    kinds.update(extra or {})
    for id_, kind in sorted(kinds.items()):
        if kind == "Action":
            f.register_simple_stateful_action(id_, stubs.next, stubs.next)
        elif kind == "Condition":
            f.register_simple_condition(id_, stubs.next)
        elif kind == "Decorator":
            f.register_simple_decorator(id_, _decorator(_DECORATORS.get(id_, lambda s: s)))
    return f


def _decorator(rule):
    def tick(child_status, node):
        s = rule(child_status.name)
        if child_status.name in ("SUCCESS", "FAILURE"):
            node.halt_node()  # reset the child, as BT.CPP's own decorators do
        return status(s)
    return tick


def load(xml_text: str, stubs: Stubs, extra=None):
    """The instantiated BT.CPP tree of a document (ports checked and hidden first)."""
    problems = check_ports(xml_text)
    assert not problems, problems
    hidden = hide_ports(xml_text)
    return factory(xml_text, stubs, extra).create_tree_from_text(hidden)


def run(xml_text: str, ticks: int, scripts=None, extra=None) -> tuple[list, list[str]]:
    """Tick a document ``ticks`` times: ``(calls, root status per tick)``."""
    stubs = Stubs(scripts)
    tree = load(xml_text, stubs, extra)
    out = []
    for i in range(ticks):
        stubs.tick = i
        out.append(tree.tick_exactly_once().name)
    return stubs.calls, out


def btlog_of(xml_text: str, ticks: int, scripts=None) -> bytes:
    """What BT.CPP's FileLogger writes for ``ticks`` ticks of a document (stubs as in :func:`run`).

    behaviortreepy's FileLogger writes its transitions from a thread, and deleting it from
    Python does not finish it. So the reference runs in a child process that also counts
    the transitions synchronously (a BT.CPP Groot2Publisher recording them, asked over
    loopback) and waits until the file holds that many records: complete, without relying
    on how long the writer thread takes.
    """
    require()
    work = Path(tempfile.mkdtemp())
    (work / "tree.xml").write_text(xml_text)
    (work / "scripts.json").write_text(json.dumps(scripts or {}))
    out = work / "reference.btlog"
    proc = subprocess.run([sys.executable, __file__, "--btlog", str(work / "tree.xml"),
                           str(work / "scripts.json"), str(ticks), str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return out.read_bytes()


def free_port() -> int:
    """A port P such that P and P + 1 are free on loopback (Groot2 uses both)."""
    import random
    import socket
    for _ in range(200):
        port = random.randint(20000, 60000)
        try:
            for p in (port, port + 1):
                with socket.socket() as s:
                    s.bind(("127.0.0.1", p))
            return port
        except OSError:
            continue
    raise RuntimeError("no free pair of ports")


def ask(port: int, kind: str, extra: bytes | None = None, request_id: int = 77) -> list[bytes]:
    """One Groot2 request over loopback: the reply's parts."""
    import zmq
    ctx = zmq.Context.instance()
    s = ctx.socket(zmq.REQ)
    s.setsockopt(zmq.RCVTIMEO, 20000)
    s.setsockopt(zmq.LINGER, 0)
    s.connect(f"tcp://127.0.0.1:{port}")
    try:
        s.send_multipart([struct.pack("<BBI", 2, ord(kind), request_id)] + ([extra] if extra is not None else []))
        return s.recv_multipart()
    finally:
        s.close()


def _write_btlog(xml_path: str, scripts_path: str, ticks: str, out: str) -> None:
    import time
    stubs = Stubs(json.loads(Path(scripts_path).read_text()))
    tree = load(Path(xml_path).read_text(), stubs)
    logger = bt.FileLogger(tree, out)
    port = free_port()
    counter = bt.Groot2Publisher(tree, port)
    ask(port, "r", b"start")
    for i in range(int(ticks)):
        stubs.tick = i
        tree.tick_exactly_once()
    (head, body) = ask(port, "t")
    expected = len(body) // 9
    assert expected < 1000, "more transitions than the Groot2 recording keeps"
    size = None
    for _ in range(60000):  # until the writer thread has written them all
        logger.flush()
        data = Path(out).read_bytes()
        (n,) = struct.unpack_from("<i", data, 19)
        size = (len(data) - 19 - 4 - n - 8) // 9
        if size >= expected:
            break
        time.sleep(0.001)
    assert size == expected, (size, expected)
    del counter


def builtin_models() -> dict:
    """BT.CPP's built-in models as ``btcpp_builtins.json`` stores them."""
    require()
    xml = '<root BTCPP_format="4"><BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>'
    data = btlog_of(xml, 0)
    n = struct.unpack("<i", data[19:23])[0]
    root = ET.fromstring(data[23:23 + n].decode())
    models = []
    for m in root.find("TreeNodesModel"):
        ports = []
        for p in m:
            port = {"name": p.get("name"), "direction": p.tag[:-len("_port")]}
            for k in ("type", "default"):
                if p.get(k) is not None:
                    port[k] = p.get(k)
            if p.text:
                port["description"] = p.text
            ports.append(port)
        models.append({"id": m.get("ID"), "kind": m.tag, "ports": ports})
    return models


if __name__ == "__main__":  # .venv/bin/python tests/btcpp_oracle.py --write-builtins
    if sys.argv[1:2] == ["--btlog"] and len(sys.argv) == 6:
        _write_btlog(*sys.argv[2:])
        raise SystemExit(0)
    if sys.argv[1:] != ["--write-builtins"]:
        raise SystemExit("usage: .venv/bin/python tests/btcpp_oracle.py --write-builtins")
    target = Path(bm.__file__).with_name("btcpp_builtins.json")
    data = json.loads(target.read_text())
    data["models"] = builtin_models()
    target.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {target}")


def normalize(runtime_xml: str) -> str:
    """A ``WriteTreeToXML`` text with what behaviortreepy cannot reproduce taken out.

    Its stubs have no ports, so BT.CPP writes neither their models' ports nor port
    attributes on their nodes: both are dropped for every non-built-in model. And BT.CPP
    keeps a node's ports in an ``unordered_map``, so their order is not meaningful: they are
    sorted. Everything else (trees, ``_fullpath``, names, uids, built-in ports and models) is
    kept as written.
    """
    root = ET.fromstring(runtime_xml)
    builtins = bm.builtins()
    custom = set()
    models = root.find("TreeNodesModel")
    for m in list(models):
        if m.get("ID") not in builtins:
            custom.add(m.get("ID"))
            for p in list(m):
                m.remove(p)
            m.text = None
    for tree in root.iter("BehaviorTree"):
        for e in tree.iter():
            if e.tag == "BehaviorTree":
                continue
            head = {k: e.attrib[k] for k in ("ID", "name", "_fullpath", "_uid") if k in e.attrib}
            ports = {} if e.tag in custom else {k: v for k, v in e.attrib.items() if k not in head}
            e.attrib.clear()
            e.attrib.update(head)
            e.attrib.update(sorted(ports.items()))
    return ET.tostring(root, encoding="unicode")
