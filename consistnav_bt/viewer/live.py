"""``trial --live``: the viewer page for the episodes being run, pushed tick by tick.

A :class:`LiveServer` is a listener of the trial's tick feed
(:mod:`consistnav_bt.trials.feed`): the standard library's
:class:`http.server.ThreadingHTTPServer` in a thread, pushing with Server-Sent Events (the
browser's ``EventSource``; no other protocol, no dependency). It reads what the feed holds,
so a page opened late, reloaded, or switched to another episode gets the episode from its
first tick. It serves:

``GET /``
    the page: the static viewer's script and style (``static/viewer.js``, ``panels.js``,
    ``map.js``) and ``static/live.js``, which builds a viewer from an episode's header and
    calls ``appendTick`` for each tick pushed, ``renderTick`` while the reader follows the
    last tick; a picker of the episodes running now (one per worker) and the ones finished
    (success, failure cause, steps).
``GET /episodes``
    ``{"title", "version", "episodes": [summary, ...]}`` (:meth:`EpisodeFeed.summary
    <consistnav_bt.trials.feed.EpisodeFeed.summary>`).
``GET /events?episode=KEY``
    the event stream: ``episodes`` (the list, whenever an episode starts or ends), then for
    ``KEY``: ``header`` (its snapshot header), ``tick`` (each tick line as the recorder made
    it, ``id`` = ticks sent), ``end`` (its summary and the recorder's end line) or ``gone``
    (the feed no longer holds its ticks). A reconnecting ``EventSource`` sends
    ``Last-Event-ID`` and resumes after it. ``bye`` when the trial ends.

Security: it binds ``127.0.0.1`` unless told otherwise (``--live-bind``), answers GET only,
sends no CORS headers, and on a loopback bind refuses requests whose ``Host`` is not a
loopback name (a page on another site cannot reach it through DNS rebinding). The page
holds the tree, its blackboard and, with ``--frames``, the camera frames: widening the bind
serves them to anyone who can reach the port, without authentication.
"""

from __future__ import annotations

import errno
import html
import ipaddress
import socket
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, urlsplit

from consistnav_bt.errors import InputError
from consistnav_bt.trials.feed import EpisodeFeed, FeedListener, TickFeed
from consistnav_bt.viewer.page import SCRIPTS, embed_json, static_text

DEFAULT_PORT = 8765
#: Seconds between keep-alive comments on an idle event stream.
KEEPALIVE_SECONDS = 15.0

PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="consistnav-bt trial --live">
<title>{title}</title>
<style>
{css}
</style>
</head>
<body>
<div id="live" class="live"></div>
<div id="app" class="app"><p class="loading">Waiting for the first episode...</p></div>
<noscript><p class="banner">This page draws the episodes with JavaScript; enable it to see them.</p></noscript>
<script type="application/json" id="live-data">{data}</script>
<script>
{js}
</script>
<script>
ConsistNavLive.start(document.getElementById("live"), document.getElementById("app"),
                     JSON.parse(document.getElementById("live-data").textContent));
</script>
</body>
</html>
"""

CSP = ("default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
       "img-src data:; connect-src 'self'")


def live_page(title: str) -> str:
    """The live page's HTML (everything inline but the data, which the stream brings)."""
    return PAGE.format(title=html.escape(title), css=static_text("viewer.css") + static_text("live.css"),
                       js="\n".join(static_text(n) for n in SCRIPTS + ("live.js",)),
                       data=embed_json({"title": title}))


def is_loopback(bind: str) -> bool:
    """Whether ``bind`` is a loopback address (``127.0.0.1``, ``::1``, ``localhost``)."""
    if bind == "localhost":
        return True
    try:
        return ipaddress.ip_address(bind).is_loopback
    except ValueError:
        return False


def sse(event: str, data: bytes, event_id: int | None = None) -> bytes:
    """One Server-Sent Event (``data`` is one line of JSON: no newline inside)."""
    head = f"event: {event}\n" + (f"id: {event_id}\n" if event_id is not None else "")
    return head.encode() + b"data: " + data + b"\n\n"


def _json(obj: Any) -> bytes:
    return embed_json(obj).encode("utf-8")


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    live: "LiveServer"


class LiveServer(FeedListener):
    """Serve the live page for ``feed`` on ``bind:port`` (see the module docstring).

    ``port`` 0 picks a free one (:attr:`port` says which). A port that cannot be bound is
    an :class:`~consistnav_bt.errors.InputError` (``bad-port``, one line). Stop it with
    :meth:`close`; the feed closes it with the trial.
    """

    def __init__(self, feed: TickFeed, port: int = DEFAULT_PORT, bind: str = "127.0.0.1",
                 title: str = "consistnav-bt live"):
        self.feed = feed
        self.title = title
        self.loopback = is_loopback(bind)
        self.stopping = False
        self.streams = 0
        self._page = live_page(title).encode("utf-8")
        try:
            self.httpd = _Server((bind, int(port)), _Handler)
        except OSError as exc:
            reason = getattr(exc, "strerror", None) or str(exc)
            if isinstance(exc, socket.gaierror) or exc.errno == errno.EADDRNOTAVAIL:
                fix = "give --live-bind an address of this machine (127.0.0.1, the default, or 0.0.0.0)"
            else:
                fix = "give another port (--live PORT, or --live 0 for any free one) or stop what uses it"
            raise InputError(f"--live {port}: cannot listen on {bind}:{port} ({reason}); {fix}",
                             code="bad-port") from None
        self.httpd.live = self
        self.host, self.port = self.httpd.server_address[:2]
        self._thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.2},
                                        name=f"live-{self.port}", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def allowed_host(self, host: str | None) -> bool:
        """On a loopback bind, only loopback names may ask (the ``Host`` header)."""
        if not self.loopback:
            return True
        host = (host or "").strip().lower()
        name = host[:host.find("]") + 1] if host.startswith("[") else host.split(":")[0]
        return name in ("127.0.0.1", "localhost", "[::1]")

    def close(self) -> None:
        """Say ``bye`` on every stream, stop serving, release the port. Idempotent."""
        if self.stopping:
            return
        with self.feed.changed:
            self.stopping = True
            self.feed.changed.notify_all()
            self.feed.changed.wait_for(lambda: self.streams == 0, timeout=2.0)
        self.httpd.shutdown()
        self.httpd.server_close()
        self._thread.join(timeout=2.0)


class _Handler(BaseHTTPRequestHandler):
    server: _Server
    server_version = "consistnav-bt-live"

    def log_message(self, format: str, *args: Any) -> None:  # quiet: stderr is the trial's
        pass

    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        live = self.server.live
        if not live.allowed_host(self.headers.get("Host")):
            self._send(403, b"this server answers requests for 127.0.0.1 and localhost only\n", "text/plain")
            return
        url = urlsplit(self.path)
        if url.path == "/":
            self._send(200, live._page, "text/html; charset=utf-8", {"Content-Security-Policy": CSP})
        elif url.path == "/episodes":
            with live.feed.lock:
                body = {"title": live.title, "version": live.feed.version,
                        "episodes": live.feed.summaries()}
            self._send(200, _json(body), "application/json")
        elif url.path == "/events":
            query = parse_qs(url.query)
            key = (query.get("episode") or [None])[0]
            resume = self.headers.get("Last-Event-ID")
            start = int(resume) if resume and resume.isdigit() else 0
            self._stream(live, key, start, resumed=resume is not None)
        else:
            self._send(404, b"not found\n", "text/plain")

    def _send(self, code: int, body: bytes, kind: str, extra: dict | None = None) -> None:
        self.send_response(code)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        for k, v in (extra or {}).items():
            self.send_header(k, v)
        self.end_headers()
        self.wfile.write(body)

    def _stream(self, live: LiveServer, key: str | None, start: int, resumed: bool) -> None:
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        feed = live.feed
        with feed.changed:
            live.streams += 1
        state = _StreamState(start, header_sent=resumed)
        try:
            while True:
                with feed.changed:
                    feed.changed.wait_for(lambda: live.stopping or state.news(feed, key),
                                          timeout=KEEPALIVE_SECONDS)
                    out = b"" if live.stopping else state.take(feed, key)
                    stopping = live.stopping
                if stopping:
                    self.wfile.write(sse("bye", b"{}"))
                    self.wfile.flush()
                    return
                self.wfile.write(out or b": keep-alive\n\n")
                self.wfile.flush()
        except (BrokenPipeError, ConnectionResetError, OSError):
            return
        finally:
            with feed.changed:
                live.streams -= 1
                feed.changed.notify_all()


class _StreamState:
    """What one event stream has sent: the list's version, the episode's ticks, its end."""

    def __init__(self, start: int, header_sent: bool):
        self.version = -1
        self.sent = start
        self.header_sent = header_sent
        self.end_sent = False

    def news(self, feed: TickFeed, key: str | None) -> bool:
        if feed.version != self.version:
            return True
        ep = feed.episodes.get(key) if key else None
        if ep is None or self.end_sent:
            return False
        if ep.ticks is None:
            return True  # gone
        return ((not self.header_sent and ep.header is not None) or len(ep.ticks) > self.sent
                or ep.finished)

    def take(self, feed: TickFeed, key: str | None) -> bytes:
        """The events due (called holding the feed's lock)."""
        out = []
        if feed.version != self.version:
            self.version = feed.version
            out.append(sse("episodes", _json({"version": feed.version, "episodes": feed.summaries()})))
        ep: EpisodeFeed | None = feed.episodes.get(key) if key else None
        if ep is None or self.end_sent:
            return b"".join(out)
        if ep.ticks is None or ep.header is None and ep.finished:
            reason = "trimmed" if ep.ticks is None else "never"   # or no tick ever came
            out.append(sse("gone", _json({"key": ep.key, "summary": ep.summary(), "reason": reason})))
            self.end_sent = True
            return b"".join(out)
        if not self.header_sent and ep.header is not None:
            out.append(sse("header", _json({"key": ep.key, "summary": ep.summary(), "header": ep.header})))
            self.header_sent = True
        if self.header_sent:
            ticks = ep.ticks
            for i in range(self.sent, len(ticks)):
                out.append(sse("tick", ticks[i].raw, i + 1))
            self.sent = max(self.sent, len(ticks))
            if ep.finished:
                out.append(sse("end", _json({"key": ep.key, "summary": ep.summary(), "end": ep.end})))
                self.end_sent = True
        return b"".join(out)

