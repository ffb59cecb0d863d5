"""``trial --groot2``: Groot2's monitor follows the running episodes, one at a time.

A :class:`Groot2Follower` is a listener of the trial's tick feed
(:mod:`consistnav_bt.trials.feed`). It compiles the trial's tree once, in the parent, and
serves it with a :class:`~consistnav_bt.interop.groot2.Groot2Publisher` (``T``, ``S``,
``B``; bound to ``127.0.0.1`` unless told otherwise). Groot2 shows one tree, so it follows
one episode: the first that starts, then, when that one ends, the next one to start (a
line on stderr says which). Each of its ticks is one ``update(status, changed, removed)``:
the tick line's status string (one character per node in pre-order, the order the
publisher's nodes have) and the blackboard keys that changed.

In an ablation each variant is another tree: at the variant's start the follower compiles
it and serves it on the same port (Groot2 sees a new tree id and asks for the tree again).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Callable

from consistnav_bt.errors import InputError
from consistnav_bt.trials.feed import EpisodeFeed, FeedListener, RunInfo, Tick


def _say(line: str) -> None:
    print(line, file=sys.stderr)


class Groot2Follower(FeedListener):
    """Publish the running episodes of ``tree_path`` to Groot2 (see the module docstring).

    Args:
        tree_path: the trial's tree file; ``overrides`` its ``--set`` params.
        port: the REP port (PUB is ``port + 1``); ``bind`` the address.
        say: where the one-line notes go (stderr).

    Raises the publisher's one-line :class:`~consistnav_bt.errors.InputError`: pyzmq missing
    (``missing-dependency``), a port that cannot be bound (``bad-port``), a tree that does
    not compile.
    """

    def __init__(self, tree_path: str | Path, overrides: dict | None = None, port: int = 1667,
                 bind: str = "127.0.0.1", say: Callable[[str], None] = _say):
        self.port, self.bind, self.say = int(port), bind, say
        self.tree_path, self.overrides = str(Path(tree_path).resolve()), dict(overrides or {})
        self.publisher: Any = self._publish(self.tree_path, self.overrides)
        self.following: str | None = None
        self.updates = 0
        self.followed: list[str] = []

    @staticmethod
    def _compile(tree_path: str, overrides: dict) -> tuple[Any, Any]:
        from consistnav_bt.tree import compile_file, load_registry

        registry = load_registry()
        return compile_file(tree_path, overrides=dict(overrides), registry=registry), registry

    def _publish(self, tree_path: str, overrides: dict) -> Any:
        from consistnav_bt.interop.groot2 import Groot2Publisher

        compiled, registry = self._compile(tree_path, overrides)
        return Groot2Publisher(compiled, self.port, bind=self.bind, registry=registry)

    @property
    def endpoint(self) -> str:
        return f"tcp://{self.bind}:{self.port}"

    def on_run(self, run: RunInfo) -> None:
        same = run.tree_path is None or (run.tree_path == self.tree_path and run.overrides == self.overrides)
        if not same:
            if self.publisher is not None:
                self.publisher.close()
                self.publisher = None
            self.following = None
            self.tree_path, self.overrides = run.tree_path, dict(run.overrides)
            try:
                self.publisher = self._publish(self.tree_path, self.overrides)
            except InputError as exc:
                self.say(f"groot2: cannot serve {run.label}'s tree ({exc.message}); Groot2 sees "
                         f"nothing more of this run")
                return
        if self.publisher is not None:
            self.say(f"groot2: serving {run.label} ({Path(self.tree_path).name}) on {self.endpoint} "
                     f"(PUB {self.port + 1}); connect Groot2's monitor to {self.bind} port {self.port}")

    def on_header(self, episode: EpisodeFeed) -> None:
        if self.following is not None or self.publisher is None:
            return
        nodes = len(((episode.header or {}).get("tree") or {}).get("nodes") or ())
        if nodes != len(self.publisher.nodes):
            self.say(f"groot2: not following {episode.key}: its tree has {nodes} nodes, the "
                     f"published one {len(self.publisher.nodes)}")
            return
        self.publisher.reset()
        self.following = episode.key
        self.followed.append(episode.key)
        self.say(f"groot2: following {episode.key} (worker pid {episode.pid})")

    def on_tick(self, episode: EpisodeFeed, tick: Tick) -> None:
        if episode.key != self.following:
            return
        line = tick.line
        self.publisher.update(line["status"], line.get("changed"), line.get("removed", ()))
        self.updates += 1

    def on_end(self, episode: EpisodeFeed) -> None:
        if episode.key != self.following:
            return
        self.following = None
        self.say(f"groot2: {episode.key} ended; following the next episode that starts")

    def close(self) -> None:
        if self.publisher is not None:
            self.publisher.close()
            self.publisher = None
