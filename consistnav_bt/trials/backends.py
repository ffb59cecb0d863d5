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

Ray (``--backend ray [--address A]``)
    Each episode is a Ray task (``num_cpus=1``, ``max_retries=0``: a crashed worker is an
    error record, not a silent re-run). Without ``--address`` a local Ray instance with
    ``num_cpus=W`` is started for the run and shut down after it; with an address (``auto``
    or ``ray://host:10001``) the run joins that cluster, whose nodes need this package
    installed.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
from collections import deque
from multiprocessing.connection import wait
from typing import Any, Callable, Iterable

from consistnav_bt.errors import InputError
from consistnav_bt.trials.worker import (EpisodeContext, EpisodeFn, dead_worker_record,
                                         run_guarded, warm_up_worker)

OnResult = Callable[[dict], None]

BACKENDS = ("local", "ray")


def _worker_main(conn: Any, episode_fn: EpisodeFn, context: EpisodeContext) -> None:
    """A pool worker: receive a task, send back its record, until told to stop (None)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    warm_up_worker(episode_fn, context)
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is None:
            return
        conn.send(run_guarded(episode_fn, task, context))


class _Worker:
    def __init__(self, ctx: Any, episode_fn: EpisodeFn, context: EpisodeContext):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, args=(child, episode_fn, context),
                                daemon=True)
        self.proc.start()
        child.close()
        self.task: Any = None

    def send(self, task: Any) -> None:
        self.task = task
        self.conn.send(task)

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass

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


def run_local(tasks: Iterable[Any], episode_fn: EpisodeFn, context: EpisodeContext,
              on_result: OnResult, workers: int = 1, start_method: str = "spawn") -> None:
    """Run ``tasks`` on a pool of ``workers`` processes (see the module docstring)."""
    pending = deque(tasks)
    if not pending:
        return
    ctx = mp.get_context(start_method)
    pool = [_Worker(ctx, episode_fn, context) for _ in range(max(1, min(workers, len(pending))))]
    try:
        for w in pool:
            if pending:
                w.send(pending.popleft())
        while any(w.task is not None for w in pool):
            busy = [w for w in pool if w.task is not None]
            handles = {}
            for w in busy:
                handles[w.conn] = w
                handles[w.proc.sentinel] = w
            for ready in wait(list(handles)):
                w = handles[ready]
                if w.task is None:  # already handled through its other handle
                    continue
                record, dead = None, False
                if w.conn.poll():
                    try:
                        record = w.conn.recv()
                    except (EOFError, OSError):  # the pipe closed: the worker is going
                        dead = True
                        w.proc.join(5.0)
                if record is not None:
                    w.task = None
                    on_result(record)
                elif dead or not w.proc.is_alive():
                    task, w.task = w.task, None
                    w.proc.join(5.0)
                    if w.proc.is_alive():
                        w.proc.kill()
                        w.proc.join()
                    on_result(dead_worker_record(task, context, _death_detail(w.proc)))
                    w.conn.close()
                    pool[pool.index(w)] = w = _Worker(ctx, episode_fn, context)
                else:
                    continue
                if pending:
                    w.send(pending.popleft())
    finally:
        for w in pool:
            w.stop()
        for w in pool:
            w.join()


def _ray_module() -> Any:
    import ray

    return ray


_RAY_WARM: set[str] = set()


def _ray_episode(episode_fn: EpisodeFn, task: Any, context: EpisodeContext) -> dict:
    """A Ray task: warm the worker process up once, then run the episode guarded."""
    key = f"{getattr(episode_fn, '__module__', '')}.{getattr(episode_fn, '__qualname__', '')}"
    if key not in _RAY_WARM:
        warm_up_worker(episode_fn, context)
        _RAY_WARM.add(key)
    return run_guarded(episode_fn, task, context)


def run_ray(tasks: Iterable[Any], episode_fn: EpisodeFn, context: EpisodeContext,
            on_result: OnResult, workers: int = 1, address: str | None = None) -> None:
    """Run ``tasks`` as Ray tasks (see the module docstring)."""
    tasks = list(tasks)
    if not tasks:
        return
    ray = _ray_module()
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                  "configure_logging": False}
        if address:
            kwargs["address"] = address
        else:
            kwargs["num_cpus"] = max(1, workers)
        try:
            ray.init(**kwargs)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise InputError(f"cannot start or join Ray (address {address or 'local'}): "
                             f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}",
                             code="bad-backend") from None
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(_ray_episode)
        fn_ref = ray.put(episode_fn)
        ctx_ref = ray.put(context)
        refs = {remote.remote(fn_ref, task, ctx_ref): task for task in tasks}
        remaining = list(refs)
        while remaining:
            done, remaining = ray.wait(remaining, num_returns=1)
            for ref in done:
                try:
                    record = ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - a crashed Ray worker
                    detail = str(exc).strip().splitlines()
                    record = dead_worker_record(refs[ref], context,
                                                f"{type(exc).__name__}: "
                                                f"{detail[0] if detail else ''}")
                on_result(record)
    finally:
        if started:
            ray.shutdown()


def run_backend(name: str, tasks: Iterable[Any], episode_fn: EpisodeFn,
                context: EpisodeContext, on_result: OnResult, workers: int = 1,
                address: str | None = None) -> None:
    """Dispatch to :func:`run_local` or :func:`run_ray`."""
    if name == "local":
        if address:
            raise InputError("--address goes with --backend ray", code="bad-backend")
        run_local(tasks, episode_fn, context, on_result, workers=workers)
    elif name == "ray":
        run_ray(tasks, episode_fn, context, on_result, workers=workers, address=address)
    else:
        raise InputError(f"unknown backend {name!r}; expected one of {', '.join(BACKENDS)}",
                         code="bad-backend")
