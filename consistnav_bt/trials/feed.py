"""The tick feed: every episode's snapshot lines, from the workers to the trial's parent, live.

One hook serves every live view of a trial: ``trial --live`` (the viewer page,
:mod:`consistnav_bt.viewer.live`) and ``trial --groot2`` (Groot2's monitor,
:mod:`consistnav_bt.interop.groot2_live`) are two *listeners* of the same feed, and a third
is a class with four methods (below). What travels is what the snapshot recorder makes
anyway: the episode's header, one line per tick (``docs/snapshots.md``; the viewer's tick
record), and the end.

How it runs
    The parent of the trial makes a :class:`TickFeed`: a
    :class:`multiprocessing.connection.Listener` on ``127.0.0.1`` (a free port; each
    connection passes the standard library's HMAC challenge with a random key, in its own
    thread, so a stray client cannot hold the others up; messages are bytes, never
    unpickled). :func:`run_trial <consistnav_bt.trials.runner.run_trial>` passes its :class:`FeedAddress` to the workers in
    :attr:`EpisodeContext.feed <consistnav_bt.trials.worker.EpisodeContext>` - not in
    ``options`` or ``config``, which the run hash covers: watching a run does not change
    it. Both backends' workers run on this machine (the local pool; Ray's private local
    instance), so both reach it; workers of a remote Ray cluster cannot, and their ticks
    are dropped (counted) while their episodes run as usual.

    In a worker (:mod:`consistnav_bt.trials.feed_client`), ``episode_recorder`` gives the
    episode a :class:`~consistnav_bt.debug.recorder.SnapshotRecorder` whose *sink* is an
    ``EpisodeSink`` (and, with ``--snapshots``, its file as before; with neither, no
    recorder at all). The recorder hands the sink its tick lines every 0.1 s or 32 ticks;
    each batch is one JSON message, written by the process's ``FeedClient`` to its socket
    without waiting (non-blocking). So:

    - the episode never waits for the feed: a full buffer (more than
      ``MAX_QUEUED_BYTES`` waiting) or a feed that cannot be reached drops the message and
      counts its ticks. Ticks are deltas (the blackboard's changed keys), so after the first
      drop the rest of that episode's ticks are dropped too: a listener always holds a
      gap-free *prefix* of an episode's ticks, and the end says how many were sent and dropped;
    - at the episode's end the worker waits at most :data:`DRAIN_SECONDS` for its buffer to
      leave (on a healthy feed: microseconds), so the end reaches the parent before the
      record does;
    - a feed that failed is tried again at the next episode's header, once.

    In the parent one thread per worker connection reads the messages, in order. The feed
    keeps each episode's lines (:class:`EpisodeFeed`: running ones, and the last
    ``keep_finished`` finished ones; older finished episodes keep their record only) and
    calls the listeners. The runner hands it each record as it arrives
    (:meth:`TickFeed.finish`): that is the episode's end for the listeners, with its success,
    failure cause and steps, also for an episode whose worker died or was killed at the
    time limit (it never sent an end).

Writing a listener
    Subclass :class:`FeedListener` and override what you need; add it with
    :meth:`TickFeed.add_listener`::

        class Printer(FeedListener):
            def on_tick(self, episode, tick):
                print(episode.key, tick.index, tick.line["state"])   # tick.raw: the JSON bytes
            def on_end(self, episode):
                print(episode.key, episode.record["failure_cause"])

        feed = TickFeed()
        feed.add_listener(Printer())
        run_trial("trees/consistnav.yaml", "smoke", "runs/x", workers=2, feed=feed)
        feed.close()

    ``on_run(run)`` (a trial, or one variant of an ablation, starts: :class:`RunInfo`),
    ``on_header(episode)``, ``on_tick(episode, tick)``, ``on_end(episode)`` and ``close()``.
    They are called in order, one at a time, from the feed's dispatching thread (the feed
    queues the events: a slow listener delays the other listeners, never the trial or an
    episode). A listener that raises is removed, with one warning line on stderr. A listener
    may instead read the feed's state as it changes, like the live page's server: the
    episodes under :attr:`TickFeed.lock`, waiting on :attr:`TickFeed.changed`.
"""

from __future__ import annotations

import os
import queue
import secrets
import socket
import sys
import threading
import time
from dataclasses import dataclass, field
from multiprocessing.connection import Listener, answer_challenge, deliver_challenge
from typing import Any, Union

import msgspec

#: Seconds a worker waits, at an episode's end, for its queued lines to leave.
DRAIN_SECONDS = 1.0
#: Finished episodes whose lines the parent keeps (older ones keep their record only).
KEEP_FINISHED = 32


@dataclass(frozen=True)
class FeedAddress:
    """Where the workers of one run send their lines (pickled into the episode context)."""

    host: str
    port: int
    authkey: bytes = field(repr=False)
    run: str


@dataclass(frozen=True)
class RunInfo:
    """One run on the feed: a trial, or one variant of an ablation."""

    label: str
    tree_path: str | None = None
    overrides: dict = field(default_factory=dict)


class Tick:
    """One tick line as received: ``index``, ``raw`` (its JSON bytes) and ``line`` (decoded
    on first use, so listeners that only pass the bytes on never pay for it)."""

    __slots__ = ("index", "raw", "_line")

    def __init__(self, index: int, raw: bytes):
        self.index = index
        self.raw = raw
        self._line: dict | None = None

    @property
    def line(self) -> dict:
        if self._line is None:
            self._line = msgspec.json.decode(self.raw)
        return self._line


@dataclass
class EpisodeFeed:
    """What the parent holds of one episode (read it under :attr:`TickFeed.lock`)."""

    key: str
    run: str
    episode: str
    seq: int
    pid: int | None = None
    header: dict | None = None
    ticks: list | None = field(default_factory=list)   # [Tick]; None once trimmed
    end: dict | None = None          # the recorder's end line, plus "sent" and "dropped"
    record: dict | None = None       # the trial's record (finished)
    connected: bool = False

    @property
    def finished(self) -> bool:
        return self.record is not None

    def summary(self) -> dict:
        """A JSON-able line for a picker: who, where, how far, how it ended."""
        meta = (self.header or {}).get("meta") or {}
        out = {"key": self.key, "run": self.run, "episode": self.episode, "seq": self.seq, "pid": self.pid,
               "target": meta.get("target"), "tree": meta.get("tree"),
               "ticks": None if self.ticks is None else len(self.ticks),
               "finished": self.finished, "held": self.ticks is not None and self.header is not None,
               "dropped": (self.end or {}).get("dropped", 0)}
        if self.record is not None:
            r = self.record
            out.update(success=r.get("success"), failure_cause=r.get("failure_cause"),
                       steps=r.get("steps"), final_state=r.get("final_state"),
                       error=(r.get("error") or {}).get("message"))
        return out


class FeedListener:
    """Base of a feed listener: override what you need (see the module docstring)."""

    def on_run(self, run: RunInfo) -> None:
        """A run starts (a trial, or an ablation's next variant)."""

    def on_header(self, episode: EpisodeFeed) -> None:
        """An episode started: ``episode.header`` is its snapshot header."""

    def on_tick(self, episode: EpisodeFeed, tick: Tick) -> None:
        """The episode's next tick (in order, no gaps)."""

    def on_end(self, episode: EpisodeFeed) -> None:
        """The episode finished: ``episode.record`` is its record (maybe an error record)."""

    def close(self) -> None:
        """The feed is closing (the trial ended)."""


# -- the wire: one msgspec-encoded message per send_bytes ------------------------------------
class _Header(msgspec.Struct, tag_field="kind", tag="header"):
    run: str
    episode: str
    pid: int
    header: dict


class _Ticks(msgspec.Struct, tag_field="kind", tag="ticks"):
    run: str
    episode: str
    first: int
    lines: list[msgspec.Raw]


class _End(msgspec.Struct, tag_field="kind", tag="end"):
    run: str
    episode: str
    end: dict
    sent: int = 0
    dropped: int = 0


_DECODER = msgspec.json.Decoder(Union[_Header, _Ticks, _End])


# -- the parent -------------------------------------------------------------------------------
class TickFeed:
    """The parent's end of the feed (see the module docstring). ``with TickFeed() as feed:``."""

    def __init__(self, keep_finished: int = KEEP_FINISHED, host: str = "127.0.0.1"):
        self.keep_finished = keep_finished
        #: Guards everything below (held briefly: listeners are not called under it).
        self.lock = threading.RLock()
        #: Notified whenever anything below changes.
        self.changed = threading.Condition(self.lock)
        #: Grows whenever an episode starts or finishes (pickers poll it).
        self.version = 0
        self.runs: list[RunInfo] = []
        self.episodes: dict[str, EpisodeFeed] = {}
        self.listeners: list[FeedListener] = []
        self.messages = 0
        self.rejected = 0
        self._seq = 0
        self._closed = False
        self._events: queue.SimpleQueue = queue.SimpleQueue()
        self._queued = 0
        self._handled = 0
        self._idle = threading.Condition()
        self._dispatcher = threading.Thread(target=self._deliver, name="tick-feed-listeners", daemon=True)
        self._dispatcher.start()
        self._authkey = secrets.token_bytes(32)
        self._listener = Listener((host, 0), family="AF_INET")  # the challenge: in _read
        self.host, self.port = self._listener.address[:2]
        self._conns: list[Any] = []
        self._threads: list[threading.Thread] = []
        self._accepter = threading.Thread(target=self._accept, name="tick-feed", daemon=True)
        self._accepter.start()

    # -- what the runner calls --------------------------------------------------------------
    def add_listener(self, listener: FeedListener) -> FeedListener:
        with self.lock:
            self.listeners.append(listener)
        return listener

    def begin_run(self, label: str, tree_path: str | os.PathLike | None = None,
                  overrides: dict | None = None) -> FeedAddress:
        """Announce a run; returns the address its workers send to (``label`` made unique)."""
        with self.lock:
            taken = {r.label for r in self.runs}
            unique, k = label, 2
            while unique in taken:
                unique, k = f"{label}#{k}", k + 1
            run = RunInfo(unique, None if tree_path is None else str(tree_path), dict(overrides or {}))
            self.runs.append(run)
            self._dispatch("on_run", run)
        return FeedAddress(self.host, self.port, self._authkey, unique)

    def finish(self, run: str, record: dict, wait: float = DRAIN_SECONDS) -> EpisodeFeed:
        """The record of an episode of ``run`` arrived: its end for the listeners.

        Waits up to ``wait`` seconds for the worker's end line if its connection is open
        (it is sent before the record, on another channel), so listeners see every tick
        before the end.
        """
        with self.changed:
            ep = self._episode(run, str(record.get("episode_id")))
            deadline = time.monotonic() + wait
            while ep.end is None and ep.connected and not self._closed:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self.changed.wait(left)
            ep.record = record
            self.version += 1
            self._dispatch("on_end", ep)
            self._trim()
            self.changed.notify_all()
            return ep

    def idle(self, timeout: float = 10.0) -> bool:
        """Wait up to ``timeout`` s until the listeners had every event so far; True if so."""
        with self._idle:
            target = self._queued
            return self._idle.wait_for(lambda: self._handled >= target, timeout=timeout)

    def get(self, key: str) -> EpisodeFeed | None:
        with self.lock:
            return self.episodes.get(key)

    def summaries(self) -> list[dict]:
        """Every episode's :meth:`EpisodeFeed.summary`, running ones first (in start order),
        then finished ones, the latest first."""
        with self.lock:
            eps = list(self.episodes.values())
            running = sorted((e for e in eps if not e.finished), key=lambda e: e.seq)
            done = sorted((e for e in eps if e.finished), key=lambda e: -e.seq)
            return [e.summary() for e in running + done]

    def close(self) -> None:
        """Stop receiving, close the listeners. Idempotent."""
        with self.changed:
            if self._closed:
                return
            self._closed = True
            self.changed.notify_all()
        self._events.put(None)  # after the events queued so far
        self._dispatcher.join(timeout=5.0)
        with self.lock:
            listeners, self.listeners = self.listeners, []
        for listener in listeners:
            try:
                listener.close()
            except Exception as exc:  # noqa: BLE001 - closing must go on
                _warn(f"tick feed: closing {type(listener).__name__} failed: {exc}")
        try:  # wake the accepting thread up (closing a socket does not), then close
            socket.create_connection((self.host, self.port), timeout=1.0).close()
        except OSError:
            pass
        self._accepter.join(timeout=2.0)
        try:
            self._listener.close()
        except OSError:
            pass
        # reader threads end when their worker goes (the trial has ended: EOF); daemons
        for t in self._threads:
            t.join(timeout=0.2)

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> "TickFeed":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- receiving --------------------------------------------------------------------------
    def _accept(self) -> None:
        while not self._closed:
            try:
                conn = self._listener.accept()
            except Exception:  # noqa: BLE001 - the listener closed under it
                return
            if self._closed:
                conn.close()
                return
            t = threading.Thread(target=self._read, args=(conn,), name="tick-feed-conn", daemon=True)
            with self.lock:
                self._conns.append(conn)
                self._threads.append(t)
            t.start()

    def _read(self, conn: Any) -> None:
        mine: set[str] = set()
        try:
            try:
                deliver_challenge(conn, self._authkey)
                answer_challenge(conn, self._authkey)
            except Exception:  # noqa: BLE001 - not one of our workers
                with self.lock:
                    self.rejected += 1
                return
            while not self._closed:
                data = conn.recv_bytes()
                try:
                    msg = _DECODER.decode(data)
                except msgspec.DecodeError:
                    with self.lock:
                        self.rejected += 1
                    continue
                with self.changed:
                    if not self._closed:
                        self._handle(msg, mine)
        except (EOFError, OSError):
            pass
        finally:
            conn.close()
            with self.changed:
                for key in mine:
                    ep = self.episodes.get(key)
                    if ep is not None:
                        ep.connected = False
                self.changed.notify_all()

    def _handle(self, msg: Any, mine: set[str]) -> None:
        self.messages += 1
        if type(msg) is _Ticks:
            ep = self.episodes.get(_key(msg.run, msg.episode))
            if ep is None or ep.ticks is None or ep.header is None or msg.first != len(ep.ticks):
                self.rejected += 1
                return
            for i, raw in enumerate(msg.lines, msg.first):
                tick = Tick(i, bytes(raw))
                ep.ticks.append(tick)
                self._dispatch("on_tick", ep, tick)
        elif type(msg) is _Header:
            ep = self._episode(msg.run, msg.episode)
            if ep.header is not None:  # run labels are unique: an episode starts once
                self.rejected += 1
                return
            ep.pid, ep.header, ep.connected = msg.pid, msg.header, not ep.finished
            mine.add(ep.key)
            self.version += 1
            self._dispatch("on_header", ep)
        else:
            ep = self.episodes.get(_key(msg.run, msg.episode))
            if ep is not None:
                ep.end = {**msg.end, "sent": msg.sent, "dropped": msg.dropped}
        self.changed.notify_all()

    def _episode(self, run: str, episode: str) -> EpisodeFeed:
        key = _key(run, episode)
        ep = self.episodes.get(key)
        if ep is None:
            self._seq += 1
            ep = self.episodes[key] = EpisodeFeed(key, run, episode, self._seq)
        return ep

    def _trim(self) -> None:
        held = sorted((e for e in self.episodes.values()
                       if e.finished and e.ticks is not None and e.header is not None), key=lambda e: e.seq)
        for ep in held[:max(0, len(held) - self.keep_finished)]:
            ep.ticks = None

    def _dispatch(self, method: str, *args: Any) -> None:
        """Queue an event for the listeners (called holding the lock: events keep its order);
        none if no listener overrides ``method`` (the live page's server reads the state)."""
        if not any(_overrides(listener, method) for listener in self.listeners):
            return
        with self._idle:
            self._queued += 1
        self._events.put((method, args))

    def _deliver(self) -> None:
        """The dispatching thread: each event to each listener, in order."""
        while True:
            event = self._events.get()
            if event is None:
                return
            method, args = event
            with self.lock:
                listeners = [x for x in self.listeners if _overrides(x, method)]
            for listener in listeners:
                try:
                    getattr(listener, method)(*args)
                except Exception as exc:  # noqa: BLE001 - a listener must not stop the feed
                    with self.lock:
                        if listener in self.listeners:
                            self.listeners.remove(listener)
                    _warn(f"tick feed: {type(listener).__name__}.{method} raised "
                          f"{type(exc).__name__}: {exc}; that listener is removed, the trial goes on")
            with self._idle:
                self._handled += 1
                self._idle.notify_all()


def _overrides(listener: FeedListener, method: str) -> bool:
    return getattr(type(listener), method, None) is not getattr(FeedListener, method)


def _key(run: str, episode: str) -> str:
    return f"{run}/{episode}"


def _warn(line: str) -> None:
    print(line, file=sys.stderr)
