"""Watching a run: the ``--live`` and ``--groot2`` options of ``trial`` and ``ablate``.

::

    consistnav-bt trial --tree trees/consistnav.yaml --suite smoke --out runs/s --live
    consistnav-bt trial ... --live 9000 --live-bind 0.0.0.0      # widened: a warning
    consistnav-bt trial ... --groot2                             # Groot2 on 127.0.0.1:1667
    consistnav-bt ablate --suite val --out runs/abl --workers 2 --live

:func:`watching` starts the tick feed (:class:`~consistnav_bt.trials.feed.TickFeed`) and its
listeners before the run - the viewer's :class:`~consistnav_bt.viewer.live.LiveServer`,
Groot2's :class:`~consistnav_bt.interop.groot2_live.Groot2Follower` - so a port in use is one
error line (``bad-port``, exit 1) before anything runs, and closes them when the run ends,
however it ends: the servers stop with the trial. The page's address (and Groot2's) is
printed on stderr when the first run starts, after its inputs were checked.
"""

from __future__ import annotations

import argparse
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from consistnav_bt.trials.feed import FeedListener, RunInfo, TickFeed

#: ``--live`` without a port.
LIVE_PORT = 8765
#: ``--groot2`` without a port (BT.CPP's Groot2Publisher default).
GROOT2_PORT = 1667


def _port(low: int, high: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a port number, got {text!r}") from None
        if not low <= v <= high:
            raise argparse.ArgumentTypeError(f"expected a port in {low}..{high}, got {v}")
        return v
    return parse


def add_options(p: argparse.ArgumentParser) -> None:
    """``--live [PORT]``, ``--live-bind``, ``--groot2 [PORT]``, ``--groot2-bind``."""
    g = p.add_argument_group("watching the run live (docs/viewer.md, docs/interop.md)")
    g.add_argument("--live", nargs="?", const=LIVE_PORT, type=_port(0, 65535), metavar="PORT",
                   help=f"serve the viewer page of the episodes being run at http://127.0.0.1:PORT/ "
                        f"(default {LIVE_PORT}; 0: any free port)")
    g.add_argument("--live-bind", metavar="ADDR",
                   help="with --live: listen on ADDR instead of 127.0.0.1 (e.g. 0.0.0.0: every "
                        "interface, no authentication; a warning is printed)")
    g.add_argument("--groot2", nargs="?", const=GROOT2_PORT, type=_port(1, 65534), metavar="PORT",
                   help=f"publish the running tree to Groot2's monitor on PORT and PORT+1 "
                        f"(default {GROOT2_PORT}, as BT.CPP)")
    g.add_argument("--groot2-bind", metavar="ADDR",
                   help="with --groot2: bind ADDR instead of 127.0.0.1 (a warning is printed)")


def check_options(args: argparse.Namespace) -> None:
    """Usage errors (exit 2): a ``--*-bind`` without its option."""
    for opt, bind in (("live", "live_bind"), ("groot2", "groot2_bind")):
        if getattr(args, bind, None) is not None and getattr(args, opt, None) is None:
            print(f"consistnav-bt {args.command}: error: --{opt}-bind goes with --{opt}", file=sys.stderr)
            raise SystemExit(2)


def wants_feed(args: argparse.Namespace) -> bool:
    return getattr(args, "live", None) is not None or getattr(args, "groot2", None) is not None


def _warn_if_wide(option: str, bind: str, port: int, what: str) -> None:
    from consistnav_bt.viewer.live import is_loopback

    if not is_loopback(bind):
        print(f"warning: --{option}-bind {bind}: {what} is served without authentication to "
              f"every host that can reach port {port}; the default, 127.0.0.1, keeps it on this "
              f"machine", file=sys.stderr)


class _Announce(FeedListener):
    """Prints the live page's address when the first run starts."""

    def __init__(self, url: str):
        self.url = url
        self.done = False

    def on_run(self, run: RunInfo) -> None:
        if not self.done:
            self.done = True
            print(f"live: the episodes of this trial at {self.url} (stops with the trial)", file=sys.stderr)


@contextmanager
def watching(args: argparse.Namespace, tree: Path | None, title: str) -> Iterator[TickFeed | None]:
    """The run's tick feed with the listeners ``args`` ask for, or None (see the module
    docstring); ``tree`` is the (first) tree Groot2 serves."""
    check_options(args)
    if not wants_feed(args):
        yield None
        return
    feed = TickFeed()
    try:
        if args.groot2 is not None:
            from consistnav_bt.interop.groot2_live import Groot2Follower

            bind = args.groot2_bind or "127.0.0.1"
            _warn_if_wide("groot2", bind, args.groot2, "the running tree and its blackboard")
            feed.add_listener(Groot2Follower(tree, dict(args.overrides), port=args.groot2, bind=bind))
        if args.live is not None:
            from consistnav_bt.viewer.live import LiveServer

            bind = args.live_bind or "127.0.0.1"
            server = LiveServer(feed, port=args.live, bind=bind, title=title)
            _warn_if_wide("live", bind, server.port,
                          "the live page (the tree, its blackboard and, with --frames, the camera frames)")
            feed.add_listener(server)
            feed.add_listener(_Announce(server.url))
        yield feed
    finally:
        feed.close()
