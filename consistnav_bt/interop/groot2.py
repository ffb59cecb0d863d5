"""Groot2's live protocol: :class:`Groot2Publisher` serves a running tree to Groot2's monitor.

The protocol is BT.CPP's (``groot2_protocol.h``, ``Groot2Publisher``, version 2), and the
replies here have the same header and payload layout as BT.CPP 4.8.2's for the same exported
tree (``tests/test_interop_groot2.py`` asks both over loopback):

- a ZMQ **REP** socket on ``PORT`` answers multipart requests. A request's first part is 6
  bytes: protocol (``2``), type (one byte), a request id (uint32, little-endian). The reply's
  first part is 22 bytes: the same 6 (protocol 2) and a 16-byte tree id;
- ``T``: the tree, as ``WriteTreeToXML`` prints it (uids, ``_fullpath``, every model);
- ``S``: 3 bytes per node, in BT.CPP's order (each subtree instance's nodes in turn): uid
  (uint16) and status (0 IDLE, 1 RUNNING, 2 SUCCESS, 3 FAILURE; 10 + s for a node that went
  IDLE from status s);
- ``B`` with a second part ``"name;name..."``: the MessagePack of ``{name: blackboard}`` for
  the subtree instances named (the main tree by its ID: our blackboard; a subtree instance:
  null, as BT.CPP sends for an empty one). BT.CPP 4.8.2 sends a boolean entry as the integer
  0/1 (its ``Any`` keeps booleans as integers); JSON booleans are sent here;
- ``r`` (``start``/``stop``) and ``t``: recording, and the transitions since (9 bytes each,
  as in a ``.btlog``); ``D`` (no hooks: ``[]``), ``A`` and ``X`` answer with the header only;
  breakpoints (``I``, ``R``, ``U``) are not supported and answer ``error``, as does a request
  whose header is not 6 bytes;
- a ZMQ **PUB** socket on ``PORT + 1``, where BT.CPP announces breakpoints; bound, silent.

BT.CPP binds every interface (``tcp://*``); this publisher binds ``127.0.0.1`` unless given
another address, so a trial does not expose its tree to the network by default.
``trial --groot2`` feeds one from the trial's tick feed (:mod:`~consistnav_bt.interop.groot2_live`).

Use::

    pub = Groot2Publisher(compiled_tree, port=1667)
    ...                                  # once per tick, after tree.tick():
    pub.update(statuses, blackboard)     # see update()
    pub.reset()                          # the next episode starts
    pub.close()

pyzmq is needed only here; it comes with the ``interop`` extra
(``pip install 'consistnav-bt[interop]'``) and is imported when a publisher starts.
"""

from __future__ import annotations

import hashlib
import threading
import time
from collections import deque
from typing import Any, Iterable, Mapping

from py_trees.common import Status

from consistnav_bt.engine.tree.registry import Registry, load_registry
from consistnav_bt.errors import InputError
from consistnav_bt.interop.btcpp_export import XDoc, export_tree, tree_nodes
from consistnav_bt.interop.msgpack import packb
from consistnav_bt.interop.runtime import Instance, Transitions, View

PROTOCOL = 2
DEFAULT_PORT = 1667
_CHARS = {Status.SUCCESS: "S", Status.FAILURE: "F", Status.RUNNING: "R", Status.INVALID: "I"}


def _zmq():
    try:
        import zmq
    except ImportError:
        raise InputError("the Groot2 publisher needs pyzmq, which is not installed: "
                         "pip install 'consistnav-bt[interop]'", code="missing-dependency") from None
    return zmq


def tree_uuid(xml: str) -> bytes:
    """A 16-byte tree id, the same for the same tree (version and variant bits as BT.CPP sets them)."""
    raw = bytearray(hashlib.md5(xml.encode("utf-8")).digest())
    raw[8] = (raw[8] & 0xBF) | 0x80
    raw[6] = (raw[6] & 0x4F) | 0x40
    return bytes(raw)


class Groot2Publisher:
    """Serve a tree to Groot2 (see the module docstring).

    Args:
        tree: the :class:`~consistnav_bt.tree.CompiledTree` being ticked (or an exported
            :class:`~consistnav_bt.interop.btcpp_export.XDoc` and ``nodes``).
        port: the REP port; PUB is ``port + 1``.
        bind: the address to bind, ``127.0.0.1`` by default (``0.0.0.0`` for every interface).
        registry: the leaf types (for the models in the ``T`` reply); default :func:`load_registry`.
        nodes: with an ``XDoc``, the compiled nodes in pre-order (snapshot node ids).
    """

    def __init__(self, tree, port: int = DEFAULT_PORT, *, bind: str = "127.0.0.1",
                 registry: Registry | None = None, nodes: list | None = None):
        zmq = _zmq()
        if isinstance(tree, XDoc):
            doc, self.nodes = tree, list(nodes or [])
        else:
            registry = registry if registry is not None else load_registry()
            doc, self.nodes = export_tree(tree, registry), tree_nodes(tree.root)
        self.instance = Instance(doc)
        self.xml = self.instance.xml()
        self.tree_id = tree_uuid(self.xml)
        self.port, self.bind = int(port), bind
        self._transitions = Transitions(self.instance)
        self._before: dict = {}
        self._blackboard: dict[str, Any] = {}
        self._lock = threading.Lock()
        self._recording = False
        self._record_start = 0.0
        self._recorded: deque = deque(maxlen=1000)
        self._context = zmq.Context()
        self._server = self._context.socket(zmq.REP)
        self._publisher = self._context.socket(zmq.PUB)
        for s in (self._server, self._publisher):
            s.setsockopt(zmq.LINGER, 0)
        try:
            self._server.bind(f"tcp://{bind}:{self.port}")
            self._publisher.bind(f"tcp://{bind}:{self.port + 1}")
        except zmq.ZMQError as exc:
            self._context.destroy(linger=0)
            raise InputError(f"--groot2 {self.port}: cannot bind {bind}:{self.port} and "
                             f"{self.port + 1} ({exc}); give another port", code="bad-port") from None
        self._running = True
        self._thread = threading.Thread(target=self._serve, name=f"groot2-{self.port}", daemon=True)
        self._thread.start()

    # -- the tick feed ----------------------------------------------------------------------
    def update(self, statuses, blackboard: Mapping[str, Any] | None = None,
               removed: Iterable[str] = ()) -> None:
        """Publish one tick: call it once per tick, after ``tree.tick()``.

        Args:
            statuses: what each node returned this tick, either a snapshot status string
                (one character per node of the compiled tree in pre-order: ``S``, ``F``,
                ``R``, ``I``, ``.`` for a node that did not run; a tick record's ``status``)
                or a mapping ``{node: py_trees Status}`` of the nodes that ran (a py_trees
                visitor's record). BT.CPP's transitions are replayed from it
                (:class:`~consistnav_bt.interop.runtime.Transitions`), so the ``S`` reply
                shows what BT.CPP would.
            blackboard: keys that changed, ``{key: JSON-safe value}`` (a tick record's
                ``changed``; the first call gives them all); merged into what ``B`` sends.
            removed: keys that disappeared.
        """
        if isinstance(statuses, str):
            now = {n: c for n, c in zip(self.nodes, statuses) if c in "SFR"}
        else:
            now = {n: (_CHARS.get(s, s) if isinstance(s, Status) else str(s)) for n, s in statuses.items()}
        with self._lock:
            out = self._transitions.tick(self.instance.statuses(View(now, self._before)))
            self._before = now
            if blackboard:
                self._blackboard.update(blackboard)
            for key in removed:
                self._blackboard.pop(key, None)
            if self._recording:
                t = int((time.time() - self._record_start) * 1_000_000)
                self._recorded.extend((t, uid, s) for uid, s in out)

    def reset(self) -> None:
        """Forget the statuses, the blackboard and the recording: a new episode of the same
        tree starts (every node IDLE, as BT.CPP's tree before its first tick)."""
        with self._lock:
            self._transitions = Transitions(self.instance)
            self._before = {}
            self._blackboard = {}
            self._recorded.clear()

    def status_payload(self) -> bytes:
        """The ``S`` reply's payload for the statuses published so far."""
        with self._lock:
            codes = self._transitions.groot_codes()
        out = bytearray()
        for inst in self.instance.subtrees:
            for r in inst.nodes:
                out += r.uid.to_bytes(2, "little") + bytes([codes[r.uid - 1]])
        return bytes(out)

    def blackboard_payload(self, names: str) -> bytes:
        """The ``B`` reply's payload for ``"name;name..."``."""
        wanted = [n for n in names.split(";") if n]
        instances = {inst.groot_name: i for i, inst in enumerate(self.instance.subtrees)}
        out: dict[str, Any] = {}
        with self._lock:
            for name in wanted:
                if name in instances:
                    out[name] = dict(self._blackboard) if instances[name] == 0 and self._blackboard else None
        return packb(out if out else None)

    # -- serving ----------------------------------------------------------------------------
    def _serve(self) -> None:
        zmq = _zmq()
        poller = zmq.Poller()
        poller.register(self._server, zmq.POLLIN)
        while self._running:
            try:
                if not poller.poll(100):
                    continue
                request = self._server.recv_multipart()
            except zmq.ZMQError:
                break
            try:
                self._server.send_multipart(self._reply(request))
            except zmq.ZMQError:
                break

    def _reply(self, request: list[bytes]) -> list[bytes]:
        head = request[0] if request else b""
        if len(head) != 6:
            return [b"error", b"wrong request header"]
        kind = chr(head[1])
        header = bytes([PROTOCOL, head[1]]) + head[2:6] + self.tree_id
        if kind == "T":
            return [header, self.xml.encode("utf-8")]
        if kind == "S":
            return [header, self.status_payload()]
        if kind == "B":
            if len(request) != 2:
                return [b"error", b"must be 2 parts message"]
            return [header, self.blackboard_payload(request[1].decode("utf-8", "replace"))]
        if kind == "D":
            return [header, b"[]"]
        if kind in "AX":
            return [header]
        if kind == "r":
            if len(request) != 2:
                return [b"error", b"must be 2 parts message"]
            with self._lock:
                if request[1] == b"start":
                    self._recording, self._record_start = True, time.time()
                    self._recorded.clear()
                    return [header, str(int(self._record_start * 1_000_000)).encode()]
                self._recording = False
            return [header]
        if kind == "t":
            with self._lock:
                body = b"".join(t.to_bytes(6, "little") + uid.to_bytes(2, "little") + bytes([s])
                                for t, uid, s in self._recorded)
                self._recorded.clear()
            return [header, body]
        if kind in "IRU":
            return [b"error", b"breakpoints are not supported by the consistnav-bt publisher"]
        return [b"error", b"Request not recognized"]

    def close(self) -> None:
        """Stop serving and release the ports."""
        if not self._running:
            return
        self._running = False
        self._thread.join(timeout=5)
        self._server.close(linger=0)
        self._publisher.close(linger=0)
        self._context.term()

    def __enter__(self) -> "Groot2Publisher":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
