"""The workers' end of the tick feed: an episode's snapshot lines, queued and sent, never waited for.

:mod:`consistnav_bt.trials.feed` describes the feed and holds the parent's end. Here:

- :func:`episode_recorder`: what an episode function calls to get its
  :class:`~consistnav_bt.debug.recorder.SnapshotRecorder` - into ``snapshots/`` with
  ``--snapshots``, to the feed when the context has a
  :class:`~consistnav_bt.trials.feed.FeedAddress` (``--live``, ``--groot2``), both, or
  neither (None);
- :class:`EpisodeSink`: the recorder's sink for one episode, the header, each tick line and
  the end as messages (JSON, ``{"kind": "header"|"tick"|"end", "run", "episode", ...}``);
  after the first dropped tick the rest of the episode's ticks are dropped (ticks are
  deltas: the parent holds a gap-free prefix); ``sent`` and ``dropped`` go in the end;
- :class:`FeedClient`: one per worker process (:func:`client_for`), a queue of at most
  :data:`MAX_QUEUED_BYTES` and a daemon thread that connects
  (:func:`multiprocessing.connection.Client`, HMAC-authenticated) and sends. :meth:`put
  <FeedClient.put>` never blocks; a refused, reset or stuck connection drops the lines and
  counts them; the next episode's header tries again.
"""

from __future__ import annotations

import os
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
    """A worker process's connection to the feed: a bounded queue and a sending thread.

    :meth:`put` never blocks: it queues the bytes, or drops them (counted) when more than
    ``max_bytes`` are waiting or the feed failed. ``failed`` says why the feed failed.
    """

    def __init__(self, address: FeedAddress, max_bytes: int = MAX_QUEUED_BYTES):
        self.address = address
        self.max_bytes = max_bytes
        self.sent = 0
        self.dropped = 0
        self.failed: str | None = None
        self._queue: deque[tuple[bytes, int]] = deque()   # (message, bytes it counts)
        self._bytes = 0                                     # ticks queued or being sent
        self._busy = False
        self._cond = threading.Condition()
        self._thread: threading.Thread | None = None

    def put(self, data: bytes, force: bool = False) -> bool:
        """Queue one message; False (and counted) if it was dropped. ``force``: an episode's
        header and end, which neither count towards nor meet the size limit (one each)."""
        with self._cond:
            size = 0 if force else len(data)
            if self.failed is not None or (size and self._bytes + size > self.max_bytes):
                self.dropped += 1
                return False
            self._queue.append((data, size))
            self._bytes += size
            if self._thread is None:
                self._thread = threading.Thread(target=self._send, name="tick-feed-client", daemon=True)
                self._thread.start()
            self._cond.notify()
            return True

    def revive(self) -> None:
        """After a failure, try the feed again (the next :meth:`put` reconnects)."""
        with self._cond:
            if self.failed is not None and self._thread is None:
                self.failed = None

    def drain(self, timeout: float = DRAIN_SECONDS) -> bool:
        """Wait up to ``timeout`` s for the queue to leave; True if it did."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while (self._queue or self._busy) and self.failed is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return self.failed is None

    def _send(self) -> None:
        conn = None
        try:
            a = self.address
            conn = Client((a.host, a.port), family="AF_INET", authkey=a.authkey)
            while True:
                with self._cond:
                    while not self._queue:
                        self._cond.wait()
                    data, size = self._queue.popleft()
                    self._busy = True
                conn.send_bytes(data)
                with self._cond:
                    self._bytes -= size
                    self._busy = False
                    self.sent += 1
                    self._cond.notify_all()
        except Exception as exc:  # noqa: BLE001 - refused, reset, auth: the feed is gone
            with self._cond:
                self.failed = f"{type(exc).__name__}: {exc}"[:200]
                self.dropped += len(self._queue) + self._busy
                self._queue.clear()
                self._bytes = 0
                self._busy = False
                self._thread = None
                self._cond.notify_all()
        finally:
            if conn is not None:
                conn.close()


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

    def tick(self, line: dict) -> None:
        if self._gap:
            self.dropped += 1
            return
        data = _encoded({"kind": "tick", "run": self.run, "episode": self.episode,
                         "tick": line["tick"], "line": line})
        if data is not None and self.client.put(data):
            self.sent += 1
        else:
            self._gap = True
            self.dropped += 1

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
