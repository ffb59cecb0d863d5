"""What a worker does with one episode, whatever the backend: run it, guarded, and finish it.

An *episode function* has the signature ``episode_fn(task, context) -> dict``: it runs the
:class:`~consistnav_bt.trials.plan.EpisodeTask` and returns the record's fields (see
:mod:`consistnav_bt.trials.record`), everything but ``failure_cause``. It may carry a
``warm_up(context)`` attribute, which each worker calls once before its first episode
(:func:`warm_up_worker`; imports and caches that should not be billed to an episode), and a
``preflight(suite, config, workers) -> [warning lines]`` attribute, which the runner calls
in the parent before anything runs (raise a one-line error there for a run that cannot
work on this machine, such as ``--renderer egl`` without Mesa). The default one,
:func:`consistnav_bt.trials.episode.default_episode_fn`, compiles the tree and drives the
pybullet world; tests and benchmarks inject their own (it must be a module-level function
so that worker processes and Ray can import it).

:func:`run_guarded` is the only thing a backend calls. It

- turns an exception into an error record carrying the message and the traceback, so one
  bad episode never stops a run;
- assigns the failure cause with the rules of :mod:`consistnav_bt.trials.causes`, so every
  episode function gets the same diagnosis;
- adds ``timings.total`` and ``timings.pid`` (timings are the only fields allowed to
  differ between two runs of the same episode).

A worker that dies outright (``os._exit``, a segfault in a native library, the OOM killer)
cannot report anything; the backend notices the dead process and writes the error record
itself (:func:`dead_worker_record`). An episode that runs past ``--episode-timeout`` cannot
report either: the backend kills its worker and writes :func:`timeout_record`.
"""

from __future__ import annotations

import os
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from consistnav_bt.trials.causes import CauseParams, assign_cause
from consistnav_bt.trials.record import (EPISODE_TIMEOUT, EXCEPTION, INPUTS_CHANGED, RECORD_FIELDS,
                                         WORKER_DIED, error_record, jsonable)


@dataclass(frozen=True)
class EpisodeContext:
    """What every episode of a trial shares; sent to each worker once.

    Attributes:
        tree_path: the tree file (resolved).
        overrides: ``--set`` tree-param overrides, ``{name: value}``.
        suite: the :class:`~consistnav_bt.trials.suite.Suite`.
        out_dir: the results folder (episode functions write ``traces/`` and
            ``snapshots/`` there).
        snapshots: ``none``, ``failures`` or ``all``.
        cause_params: thresholds of the failure-cause rules.
        options: free-form settings for an injected episode function (the synthetic
            episode of :mod:`consistnav_bt.trials.synthetic` reads its work size and
            fault injection from here).
        home: the user's content folder (``--home``), re-applied in each worker process.
        config: extra settings of the stack (``run_trial(config=...)``, recorded under
            ``config`` in ``run.json`` and compared on resume), e.g. a renderer choice.
        feed: where to send the episodes' snapshot lines live, a
            :class:`~consistnav_bt.trials.feed.FeedAddress` (``trial --live``, ``--groot2``),
            or None. Not part of the run's identity: watching a run does not change it.
        tree_digests: ``{file label: sha256}`` of the tree files as the run read them when
            it started (``run.json``'s tree inputs). Each episode compiles the tree from
            disk and checks it against these (:func:`check_tree_unchanged`): a tree edited
            during a run would otherwise give one run the episodes of two trees.
    """

    tree_path: str
    overrides: dict = field(default_factory=dict)
    suite: Any = None
    out_dir: str = "."
    snapshots: str = "none"
    cause_params: CauseParams = field(default_factory=CauseParams)
    options: dict = field(default_factory=dict)
    home: str | None = None
    config: dict = field(default_factory=dict)
    feed: Any = None
    tree_digests: dict = field(default_factory=dict)

    @property
    def max_steps(self) -> int:
        return self.suite.max_steps if self.suite is not None else 500

    @property
    def traces_dir(self) -> Path:
        return Path(self.out_dir) / "traces"

    @property
    def snapshots_dir(self) -> Path:
        return Path(self.out_dir) / "snapshots"


EpisodeFn = Callable[[Any, EpisodeContext], dict]


class TreeChanged(Exception):
    """A tree file differs from the one the run started with (see ``tree_digests``)."""


def check_tree_unchanged(compiled: Any, context: EpisodeContext) -> None:
    """Raise :class:`TreeChanged` naming the first tree file whose text differs from the
    run's (a file the run read that this compile did not, or the other way round, too)."""
    if not context.tree_digests:
        return
    from consistnav_bt.trials.identity import tree_inputs

    now = {k: v["sha256"] for k, v in tree_inputs(compiled).items()}
    for name in sorted(set(now) | set(context.tree_digests)):
        if now.get(name) != context.tree_digests.get(name):
            raise TreeChanged(f"{name} changed since the run started")


def warm_up_worker(episode_fn: EpisodeFn, context: EpisodeContext) -> None:
    """Call ``episode_fn.warm_up(context)`` if it exists; a failure there is left for the
    first episode to report (it will fail the same way, with its traceback in the record)."""
    hook = getattr(episode_fn, "warm_up", None)
    if hook is None:
        return
    try:
        hook(context)
    except Exception:  # noqa: BLE001 - reported by the episodes themselves
        pass


def finish_record(task: Any, fields: dict, context: EpisodeContext) -> dict:
    """A complete record from an episode function's fields: identity from the task, the
    failure cause from the rules, fields in :data:`RECORD_FIELDS` order."""
    record = {k: None for k in RECORD_FIELDS}
    record.update({"candidates": {}, "evidence": {}, "state_steps": {}, "transitions": [],
                   "timings": {}})
    record.update(fields)
    record.update(episode_id=task.episode_id, scene=task.scene, scene_seed=task.scene_seed,
                  target=task.target, seed=task.seed)
    if record.get("max_steps") is None:
        record["max_steps"] = context.max_steps
    record["error"] = None
    record["failure_cause"] = assign_cause(record, context.cause_params)
    return jsonable({k: record[k] for k in RECORD_FIELDS})


def run_guarded(episode_fn: EpisodeFn, task: Any, context: EpisodeContext) -> dict:
    """Run one episode; always return a record (an error record if anything raised)."""
    t0 = time.perf_counter()
    try:
        fields = episode_fn(task, context)
        record = finish_record(task, fields, context)
    except TreeChanged as exc:
        record = error_record(task, str(exc), "", max_steps=context.max_steps, kind=INPUTS_CHANGED)
    except Exception as exc:  # noqa: BLE001 - an episode's failure must not end the run
        record = error_record(task, f"{type(exc).__name__}: {exc}", traceback.format_exc(),
                              max_steps=context.max_steps, kind=EXCEPTION)
    timings = dict(record.get("timings") or {})
    timings["total"] = time.perf_counter() - t0
    timings["pid"] = os.getpid()
    record["timings"] = jsonable(timings)
    return record


def dead_worker_record(task: Any, context: EpisodeContext, detail: str) -> dict:
    """The error record of an episode whose worker process died while running it."""
    message = f"worker died while running episode {task.episode_id}"
    return error_record(task, message,
                        f"{message}: {detail}\n(no Python traceback: the process ended without raising; "
                        f"run the episode alone with --episodes and --workers 1 to investigate)",
                        max_steps=context.max_steps, kind=WORKER_DIED)


def timeout_record(task: Any, context: EpisodeContext, limit: float, detail: str) -> dict:
    """The error record of an episode that ran past ``--episode-timeout`` (``limit`` seconds).

    ``error.kind`` is ``episode-timeout`` and the message starts with it, so both a program
    and a person reading ``episodes.jsonl`` see it; ``detail`` (the killed worker) goes to
    the traceback field, keeping the message the same on every backend.
    """
    message = (f"{EPISODE_TIMEOUT}: episode {task.episode_id} ran longer than "
               f"--episode-timeout {limit:g} s; its worker was killed and replaced")
    return error_record(task, message,
                        f"{message}: {detail}\n(no Python traceback: the episode was still "
                        f"running; a leaf that blocks, or a budget too small for the episode)",
                        max_steps=context.max_steps, kind=EPISODE_TIMEOUT)
