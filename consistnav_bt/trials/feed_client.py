"""The workers' end of the tick feed: an episode's snapshot lines, sent, never waited for.

:mod:`consistnav_bt.trials.feed` describes the feed and holds the parent's end. Here:

- :func:`episode_recorder`: what an episode function calls to get its
  :class:`~consistnav_bt.debug.recorder.SnapshotRecorder` - into ``snapshots/`` with
  ``--snapshots``, to the feed when the context has a
  :class:`~consistnav_bt.trials.feed.FeedAddress` (``--live``, ``--groot2``), both, or
  neither (None);
- :class:`EpisodeSink`: the recorder's sink for one episode: the header, the tick lines
  (in the recorder's batches, every 0.1 s or 32 ticks) and the end as messages (JSON,
  ``{"kind": "header"|"ticks"|"end", "run", "episode", ...}``); after the first dropped
  batch the rest of the episode's ticks are dropped (ticks are deltas: the parent holds a
  gap-free prefix); ``sent`` and ``dropped`` (ticks) go in the end;
- :class:`FeedClient`: one per worker process (:func:`client_for`): a buffer of at most
  :data:`MAX_QUEUED_BYTES` of ticks, written to the socket without waiting (non-blocking
  sends from the episode's own thread; a short-lived thread connects,
  :func:`multiprocessing.connection.Client`, HMAC-authenticated). :meth:`put
  <FeedClient.put>` never blocks; a refused, reset or stuck connection drops the lines and
  counts them; the next episode's header tries again.
"""

from __future__ import annotations

import os
import socket
import struct
import threading
import time
from collections import deque
from multiprocessing.connection import Client
from pathlib import Path
from typing import Any

from consistnav_bt.debug.lines import encode
from consistnav_bt.trials.feed import DRAIN_SECONDS, FeedAddress

#: Bytes a worker may have queued for the feed before it drops lines.
MAX_QUEUED_BYTES = 16 << 20


class FeedClient:
    """A worker process's connection to the feed: a bounded buffer, sent without waiting.

    :meth:`put` never blocks. It frames the message (the standard library's
    :class:`~multiprocessing.connection.Connection` framing, which the parent reads with
    ``recv_bytes``), appends it to a buffer and writes what the socket takes at once (a
    non-blocking ``send``: one system call, no thread, so no lock handed between threads at
    every tick); what the socket does not take waits for the next put or :meth:`drain`. A
    message is dropped (counted in ``dropped``) when more than ``max_bytes`` of ticks are
    waiting, or the feed failed (``failed`` says why). Connecting (and the HMAC handshake)
    happens once, in a short-lived thread, so a parent slow to answer costs the episode
    nothing; until then messages wait in the buffer.
    """

    def __init__(self, address: FeedAddress, max_bytes: int = MAX_QUEUED_BYTES):
        self.address = address
        self.max_bytes = max_bytes
        self.sent = 0
        self.dropped = 0
        self.failed: str | None = None
        self._buffer = bytearray()
        self._frames: deque[list[int]] = deque()   # [bytes left, bytes it counts], per message
        self._counted = 0                            # bytes of ticks waiting (the budget)
        self._sock: Any = None
        self._connecting = False
        self._lock = threading.Lock()

    def put(self, data: bytes, force: bool = False) -> bool:
        """Send one message, or buffer it; False (and counted) if it was dropped. ``force``:
        an episode's header and end, which neither count towards nor meet the size limit."""
        with self._lock:
            size = 0 if force else len(data)
            if self.failed is not None or (size and self._counted + size > self.max_bytes):
                self.dropped += 1
                return False
            frame = struct.pack("!i", len(data)) + data
            self._buffer += frame
            self._frames.append([len(frame), size])
            self._counted += size
            if self._sock is not None:
                self._flush()
            elif not self._connecting:
                self._connecting = True
                threading.Thread(target=self._connect, name="tick-feed-connect", daemon=True).start()
            return True

    def revive(self) -> None:
        """After a failure, try the feed again (the next :meth:`put` reconnects)."""
        with self._lock:
            if self.failed is not None and not self._connecting:
                self.failed = None

    def drain(self, timeout: float = DRAIN_SECONDS) -> bool:
        """Try for up to ``timeout`` s to send what waits; True if nothing waits any more."""
        deadline = time.monotonic() + timeout
        while True:
            with self._lock:
                if self._sock is not None:
                    self._flush()
                if self.failed is not None or not self._buffer:
                    return self.failed is None
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.002)

    def _open(self) -> Any:
        """Connect and authenticate (blocking); the socket, non-blocking."""
        a = self.address
        conn = Client((a.host, a.port), family="AF_INET", authkey=a.authkey)
        try:
            sock = socket.socket(fileno=os.dup(conn.fileno()))
        finally:
            conn.close()
        sock.setblocking(False)
        return sock

    def _connect(self) -> None:
        try:
            sock = self._open()
        except Exception as exc:  # noqa: BLE001 - refused, reset, auth: no feed
            with self._lock:
                self._connecting = False
                self._fail(exc)
            return
        with self._lock:
            self._connecting = False
            self._sock = sock
            self._flush()

    def _flush(self) -> None:
        """Write what the socket takes now (holding the lock)."""
        try:
            while self._buffer:
                n = self._sock.send(self._buffer)
                del self._buffer[:n]
                while n and self._frames:
                    head = self._frames[0]
                    took = min(n, head[0])
                    head[0] -= took
                    n -= took
                    if head[0] == 0:
                        self._frames.popleft()
                        self._counted -= head[1]
                        self.sent += 1
        except (BlockingIOError, InterruptedError):
            return
        except Exception as exc:  # noqa: BLE001 - reset, broken pipe: the feed is gone
            self._fail(exc)

    def _fail(self, exc: BaseException) -> None:
        self.failed = f"{type(exc).__name__}: {exc}"[:200]
        self.dropped += len(self._frames)
        self._frames.clear()
        self._buffer.clear()
        self._counted = 0
        if self._sock is not None:
            try:
                self._sock.close()
            except OSError:
                pass
            self._sock = None


_CLIENTS: dict[tuple[str, int], FeedClient] = {}
_CLIENTS_LOCK = threading.Lock()


def client_for(address: FeedAddress) -> FeedClient:
    """This process's :class:`FeedClient` for ``address`` (one connection per worker)."""
    with _CLIENTS_LOCK:
        key = (address.host, address.port)
        client = _CLIENTS.get(key)
        if client is None or client.address.authkey != address.authkey:
            client = _CLIENTS[key] = FeedClient(address)
        return client


class EpisodeSink:
    """A :class:`~consistnav_bt.debug.recorder.SnapshotRecorder` sink sending one episode's
    lines to the feed; ``sent`` and ``dropped`` count its ticks (see the module docstring)."""

    def __init__(self, client: FeedClient, run: str, episode: str):
        self.client, self.run, self.episode = client, run, episode
        self.sent = 0
        self.dropped = 0
        self._gap = False

    def header(self, header: dict) -> None:
        self.client.revive()
        data = _encoded({"kind": "header", "run": self.run, "episode": self.episode,
                         "pid": os.getpid(), "header": header})
        self._gap = data is None or not self.client.put(data, force=True)

    def ticks(self, lines: list[dict]) -> None:
        if self._gap:
            self.dropped += len(lines)
            return
        data = _encoded({"kind": "ticks", "run": self.run, "episode": self.episode,
                         "first": lines[0]["tick"], "lines": lines})
        if data is not None and self.client.put(data):
            self.sent += len(lines)
        else:
            self._gap = True
            self.dropped += len(lines)

    def end(self, end: dict) -> None:
        data = _encoded({"kind": "end", "run": self.run, "episode": self.episode, "end": end,
                         "sent": self.sent, "dropped": self.dropped})
        if data is not None and self.client.put(data, force=True):
            self.client.drain(DRAIN_SECONDS)


def _encoded(message: dict) -> bytes | None:
    try:
        return encode(message)
    except (TypeError, ValueError, OverflowError):
        return None


def episode_recorder(context: Any, task: Any, compiled: Any, frames: bool | None = None) -> Any:
    """The episode's :class:`~consistnav_bt.debug.recorder.SnapshotRecorder`, attached: into
    ``snapshots/`` with ``--snapshots``, to the feed when the context has one (both, or one
    of them); None with neither. ``frames`` defaults to the ``frames`` option."""
    address = getattr(context, "feed", None)
    keep = getattr(context, "snapshots", "none") != "none"
    if not keep and address is None:
        return None
    from consistnav_bt.debug.recorder import SnapshotRecorder

    if frames is None:
        frames = bool((getattr(context, "options", None) or {}).get("frames"))
    sink = None if address is None else EpisodeSink(client_for(address), address.run, task.episode_id)
    path = Path(context.snapshots_dir) / f"{task.episode_id}.snap.jsonl.gz" if keep else None
    recorder = SnapshotRecorder(path, compiled, meta={"episode": task.episode_id, "seed": task.seed,
                                                      "scene": task.scene, "target": task.target},
                                post_tick=False, frames=frames, sink=sink)
    return recorder.attach()
