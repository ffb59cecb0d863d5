"""Where episodes run: a local process pool (the default) or a Ray cluster.

Both backends take the episodes still to run, the episode function and the shared
:class:`~consistnav_bt.trials.worker.EpisodeContext`, and call ``on_result(record)`` in the
calling process as each episode finishes (the runner appends it to the store there, so only
one process ever writes ``episodes.jsonl``). Each episode runs through
:func:`~consistnav_bt.trials.worker.run_guarded`, and each episode's seed comes from the
task (``derive_seed(suite_seed, episode_id)``), never from a worker's identity or the order
of completion: the records are the same whatever the backend or the worker count.

Local pool (``--backend local --workers W``)
    W worker processes (``spawn`` start method: a fresh interpreter, no state inherited
    from the parent's threads or native libraries), each fed one episode at a time over its
    own pipe. The parent waits on the pipes *and* the processes' sentinels, so a worker that
    dies mid-episode (``os._exit``, a native crash, a kill) is noticed at once: its episode
    becomes an error record (:func:`~consistnav_bt.trials.worker.dead_worker_record`), a
    new worker takes its place, and the run goes on. (``concurrent.futures``' pool, by
    contrast, marks itself broken and fails every pending episode.) With ``--workers 1`` the
    episodes still run in a child process, so a dying episode cannot take the run with it.

    Each worker tells the parent when it *starts* an episode; from then the episode has
    ``--episode-timeout`` seconds (a worker's first episode includes its warm-up, the
    episode function's ``warm_up``; the start of the process itself, before it can say
    anything, has its own budget of :data:`STARTUP_BUDGET` seconds or the limit, whichever
    is larger, so a slow machine does not cut a short limit at the start). Past
    it, the parent kills the worker (SIGKILL: a stuck C call cannot ignore it), writes the
    episode's ``episode-timeout`` error record (:func:`~consistnav_bt.trials.worker.timeout_record`)
    and starts a fresh worker for the next episode. Workers die with the parent
    (:mod:`~consistnav_bt.trials.parent`) and leave quietly, without a BrokenPipeError
    traceback, if the parent's end of the pipe is gone.

Ray (``--backend ray [--address A]``)
    Each episode is a Ray task (``num_cpus=1``, ``max_retries=0``: a crashed worker is an
    error record, not a silent re-run). Without ``--address`` a *private* local Ray instance
    with ``num_cpus=W`` is started for the run (``ray.init(address="local", ...)``) and shut
    down after it: a Ray cluster already running on the machine, or a stale
    ``/tmp/ray/ray_current_cluster`` left by one, is never joined. With an address (``auto``
    or ``ray://host:10001``) the run joins that cluster and passes no resources (the
    cluster's nodes need this package installed). :func:`ray_init_kwargs` is the rule.

    The time limit works as on the local pool: each task reports its start to a small
    actor (:class:`_StartBoard`, no CPU); an episode that has run ``--episode-timeout``
    seconds since is cancelled with ``ray.cancel(force=True)``, which kills its worker
    process (Ray starts a fresh one for the next task), and gets the same
    ``episode-timeout`` record.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
from collections import deque
from multiprocessing.connection import wait
from typing import Any, Callable, Iterable

from consistnav_bt.errors import InputError
from consistnav_bt.trials.parent import die_with_parent
from consistnav_bt.trials.worker import (EpisodeContext, EpisodeFn, dead_worker_record, run_guarded,
                                         timeout_record, warm_up_worker)

OnResult = Callable[[dict], None]

BACKENDS = ("local", "ray")

#: The default ``--episode-timeout``, in seconds: generous, a guard against hangs only.
DEFAULT_EPISODE_TIMEOUT = 600.0

#: Seconds a fresh local worker may take to start (interpreter, imports, unpickling the
#: episode function) before it says it started its first episode, if the limit is smaller.
STARTUP_BUDGET = 300.0

#: Messages a local worker sends: ``(STARTED, episode_id)``, then ``(RECORD, record)``.
STARTED, RECORD = "started", "record"


def _worker_main(conn: Any, episode_fn: EpisodeFn, context: EpisodeContext,
                 parent_pid: int) -> None:
    """A pool worker: receive a task, say it started, send back its record; until told to
    stop (None) or the parent is gone."""
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    try:
        warm = False
        while True:
            task = conn.recv()
            if task is None:
                return
            conn.send((STARTED, task.episode_id))
            if not warm:  # once, inside the first episode's time limit
                warm_up_worker(episode_fn, context)
                warm = True
            conn.send((RECORD, run_guarded(episode_fn, task, context)))
    except (EOFError, OSError):  # BrokenPipeError, ConnectionResetError: the parent is gone
        return


class _Worker:
    """One pool process, its pipe, its episode and the time by which it must answer."""

    def __init__(self, ctx: Any, episode_fn: EpisodeFn, context: EpisodeContext,
                 limit: float | None):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main,
                                args=(child, episode_fn, context, os.getpid()), daemon=True)
        self.proc.start()
        child.close()
        self.limit = limit
        self.task: Any = None
        self.warm = False          # it has said STARTED once (the process is up)
        self.running = False       # it has started the current task
        # until the first STARTED: the process's start-up budget
        self.deadline = None if limit is None else time.monotonic() + max(limit, STARTUP_BUDGET)

    def _from_now(self) -> float | None:
        return None if self.limit is None else time.monotonic() + self.limit

    def send(self, task: Any) -> None:
        self.task = task
        self.running = False
        if self.warm:
            self.deadline = self._from_now()
        try:
            self.conn.send(task)
        except OSError:  # it died since its last message: its sentinel will say so
            pass

    def on_started(self) -> None:
        self.warm = self.running = True
        self.deadline = self._from_now()

    def overdue(self, now: float) -> bool:
        return self.task is not None and self.deadline is not None and now >= self.deadline

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        self.conn.close()

    def join(self, timeout: float = 5.0) -> None:
        self.proc.join(timeout)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def _death_detail(proc: Any) -> str:
    code = proc.exitcode
    if code is not None and code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name} (pid {proc.pid})"
        except ValueError:
            return f"killed by signal {-code} (pid {proc.pid})"
    return f"exit code {code} (pid {proc.pid})"


def _check_limit(limit: float | None) -> float | None:
    if limit is None:
        return None
    limit = float(limit)
    if not limit > 0:
        raise InputError(f"--episode-timeout must be a positive number of seconds, not {limit:g}",
                         code="bad-option")
    return limit


def run_local(tasks: Iterable[Any], episode_fn: EpisodeFn, context: EpisodeContext,
              on_result: OnResult, workers: int = 1, start_method: str = "spawn",
              episode_timeout: float | None = DEFAULT_EPISODE_TIMEOUT) -> None:
    """Run ``tasks`` on a pool of ``workers`` processes (see the module docstring)."""
    limit = _check_limit(episode_timeout)
    pending = deque(tasks)
    if not pending:
        return
    ctx = mp.get_context(start_method)
    pool = [_Worker(ctx, episode_fn, context, limit)
            for _ in range(max(1, min(workers, len(pending))))]

    def replace(w: _Worker) -> _Worker:
        fresh = _Worker(ctx, episode_fn, context, limit)
        pool[pool.index(w)] = fresh
        return fresh

    def feed(w: _Worker) -> None:
        if pending:
            w.send(pending.popleft())

    try:
        for w in pool:
            feed(w)
        while any(w.task is not None for w in pool):
            busy = [w for w in pool if w.task is not None]
            handles = {}
            for w in busy:
                handles[w.conn] = w
                handles[w.proc.sentinel] = w
            deadlines = [w.deadline for w in busy if w.deadline is not None]
            timeout = max(0.0, min(deadlines) - time.monotonic()) if deadlines else None
            for ready in wait(list(handles), timeout=timeout):
                w = handles[ready]
                if w.task is None or w not in pool:  # handled through its other handle
                    continue
                record, dead = None, False
                try:
                    while record is None and w.conn.poll():
                        kind, payload = w.conn.recv()
                        if kind == STARTED:
                            w.on_started()
                        elif kind == RECORD:
                            record = payload
                except (EOFError, OSError):  # the pipe closed: the worker is going
                    dead = True
                    w.proc.join(5.0)
                if record is not None:
                    w.task = None
                    on_result(record)
                    feed(w)
                elif dead or not w.proc.is_alive():
                    task, w.task = w.task, None
                    w.join(5.0)
                    on_result(dead_worker_record(task, context, _death_detail(w.proc)))
                    feed(replace(w))
            now = time.monotonic()
            for w in [w for w in pool if w.overdue(now)]:
                task, w.task = w.task, None
                pid, running = w.proc.pid, w.running
                w.kill()
                where = "running it" if running else "it was still starting up"
                on_result(timeout_record(task, context, limit,
                                         f"worker pid {pid} killed with SIGKILL while {where}"))
                feed(replace(w))
    finally:
        for w in pool:
            w.stop()
        for w in pool:
            w.join()


def _ray_module() -> Any:
    import ray

    return ray


def ray_init_kwargs(workers: int, address: str | None) -> dict[str, Any]:
    """The arguments of ``ray.init`` for a run (see the module docstring).

    Without an address: a private local instance with ``workers`` CPUs (``address="local"``
    never joins a running cluster). With one: join it, with no resources (Ray refuses
    ``num_cpus`` when joining, and the cluster's resources are the cluster's business).
    """
    quiet = {"log_to_driver": False, "configure_logging": False}
    if address:
        return {"address": address, **quiet}
    return {"address": "local", "num_cpus": max(1, int(workers)), "include_dashboard": False,
            **quiet}


_RAY_WARM: set[str] = set()


class _StartBoard:
    """A Ray actor the episode tasks tell when they start (``episode_id, pid``); the driver
    takes the news at each turn of its loop to start each episode's clock."""

    def __init__(self) -> None:
        self._news: list[tuple[str, int]] = []

    def started(self, episode_id: str, pid: int) -> None:
        self._news.append((episode_id, pid))

    def take(self) -> list[tuple[str, int]]:
        news, self._news = self._news, []
        return news


def _ray_episode(episode_fn: EpisodeFn, task: Any, context: EpisodeContext,
                 board: Any = None) -> dict:
    """A Ray task: say it started, warm the worker process up once (inside the first
    episode's time limit, as on the local pool), run the episode guarded."""
    if board is not None:
        board.started.remote(task.episode_id, os.getpid())
    key = f"{getattr(episode_fn, '__module__', '')}.{getattr(episode_fn, '__qualname__', '')}"
    if key not in _RAY_WARM:
        warm_up_worker(episode_fn, context)
        _RAY_WARM.add(key)
    return run_guarded(episode_fn, task, context)


def run_ray(tasks: Iterable[Any], episode_fn: EpisodeFn, context: EpisodeContext,
            on_result: OnResult, workers: int = 1, address: str | None = None,
            episode_timeout: float | None = DEFAULT_EPISODE_TIMEOUT) -> None:
    """Run ``tasks`` as Ray tasks (see the module docstring)."""
    limit = _check_limit(episode_timeout)
    tasks = list(tasks)
    if not tasks:
        return
    ray = _ray_module()
    started = False
    if not ray.is_initialized():
        try:
            ray.init(**ray_init_kwargs(workers, address))
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise InputError(f"cannot start or join Ray (address {address or 'local'}): "
                             f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}",
                             code="bad-backend") from None
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(_ray_episode)
        board = ray.remote(num_cpus=0)(_StartBoard).remote() if limit is not None else None
        fn_ref = ray.put(episode_fn)
        ctx_ref = ray.put(context)
        refs = {remote.remote(fn_ref, task, ctx_ref, board): task for task in tasks}
        by_id = {task.episode_id: ref for ref, task in refs.items()}
        clock: dict[Any, tuple[float, int]] = {}   # ref -> (start, pid), once it started
        remaining = list(refs)
        poll = None if limit is None else min(0.5, limit / 4)
        while remaining:
            done, remaining = ray.wait(remaining, num_returns=1, timeout=poll)
            for ref in done:
                try:
                    record = ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - a crashed Ray worker
                    detail = str(exc).strip().splitlines()
                    record = dead_worker_record(refs[ref], context,
                                                f"{type(exc).__name__}: "
                                                f"{detail[0] if detail else ''}")
                on_result(record)
            if board is None:
                continue
            now = time.monotonic()
            for episode_id, pid in ray.get(board.take.remote()):
                clock.setdefault(by_id[episode_id], (now, pid))
            for ref in [r for r in remaining if r in clock and now - clock[r][0] >= limit]:
                ray.cancel(ref, force=True)   # kills the worker process running it
                remaining.remove(ref)
                on_result(timeout_record(refs[ref], context, limit,
                                         f"Ray worker pid {clock[ref][1]} killed "
                                         f"(ray.cancel force=True) while running it"))
    finally:
        if started:
            ray.shutdown()


def run_backend(name: str, tasks: Iterable[Any], episode_fn: EpisodeFn,
                context: EpisodeContext, on_result: OnResult, workers: int = 1,
                address: str | None = None,
                episode_timeout: float | None = DEFAULT_EPISODE_TIMEOUT) -> None:
    """Dispatch to :func:`run_local` or :func:`run_ray`."""
    if name == "local":
        if address:
            raise InputError("--address goes with --backend ray", code="bad-backend")
        run_local(tasks, episode_fn, context, on_result, workers=workers,
                  episode_timeout=episode_timeout)
    elif name == "ray":
        run_ray(tasks, episode_fn, context, on_result, workers=workers, address=address,
                episode_timeout=episode_timeout)
    else:
        raise InputError(f"unknown backend {name!r}; expected one of {', '.join(BACKENDS)}",
                         code="bad-backend")
