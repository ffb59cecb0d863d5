"""The trial runner: a tree, a suite, a folder -> ``episodes.jsonl`` and ``summary.json``.

:func:`run_trial` is what ``consistnav-bt trial`` calls::

    from consistnav_bt.trials.runner import run_trial
    result = run_trial("trees/consistnav.yaml", "smoke", "runs/smoke", workers=2)
    print(result.summary["sr"])

It

1. loads the suite (:mod:`~consistnav_bt.trials.suite`), settles the camera (the suite's
   ``camera:`` with ``renderer`` over it: ``config["camera"]``, part of the run hash), asks
   the episode function whether it can run (its ``preflight``: the default one checks
   that EGL works when the renderer is ``egl``) and plans the episodes
   (:mod:`~consistnav_bt.trials.plan`; ``episodes`` keeps the first N);
2. compiles the tree (so a bad tree fails before any worker starts) and builds the run's
   identity from it (:mod:`~consistnav_bt.trials.identity`: every input file's digest,
   the compiled params, the config, the run hash), and stamps the commit of the code
   (:mod:`~consistnav_bt.trials.commit`, not part of the hash);
3. opens and locks the results folder (:mod:`~consistnav_bt.trials.store`): a new run,
   or with ``resume`` the same run's finished records, whose episodes are skipped (a
   resume whose identity changed is refused unless ``force_resume``);
4. runs the rest on a backend (:mod:`~consistnav_bt.trials.backends`), each episode within
   ``episode_timeout`` seconds, appending each record as it arrives and advancing the
   progress bar;
5. writes ``summary.json`` over the planned episodes (:mod:`~consistnav_bt.trials.metrics`).

The episode itself is injectable: ``episode_fn(task, context) -> fields`` (see
:mod:`~consistnav_bt.trials.worker`). The default,
:func:`consistnav_bt.trials.episode.default_episode_fn`, compiles the tree and drives the
pybullet world through the shared stack; ``sampler`` likewise defaults to the scenes
module's episode sampler. Tests and benchmarks pass the synthetic ones
(:mod:`~consistnav_bt.trials.synthetic`).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from consistnav_bt import paths
from consistnav_bt.errors import InputError
from consistnav_bt.trials.record import INPUTS_CHANGED
from consistnav_bt.trials import identity as ident
from consistnav_bt.trials import plan as planning
from consistnav_bt.trials.backends import BACKENDS, DEFAULT_EPISODE_TIMEOUT, run_backend
from consistnav_bt.trials.causes import CauseParams
from consistnav_bt.trials.commit import code_commit, code_version
from consistnav_bt.trials.episode import default_episode_fn
from consistnav_bt.trials.metrics import summarize
from consistnav_bt.trials.progress import TrialProgress
from consistnav_bt.trials.store import ResultStore
from consistnav_bt.trials.suite import RENDERERS, Suite, load_suite
from consistnav_bt.trials.worker import EpisodeContext, EpisodeFn

SNAPSHOT_MODES = ("none", "failures", "all")


@dataclass
class TrialResult:
    """What a trial produced: its folder, its summary and its records in plan order."""

    out_dir: Path
    summary: dict
    records: list[dict]
    ran: int
    seconds: float


def compile_tree(tree_path: Path, overrides: dict) -> tuple[Any, Any]:
    """``(compiled tree, registry)``: the tree compiled with ``overrides`` against the
    registry of this process (built-in and ``--home`` behaviours); a bad tree raises its
    :class:`~consistnav_bt.tree.TreeError`."""
    from consistnav_bt.tree import compile_file, load_registry

    registry = load_registry()
    return compile_file(tree_path, overrides=dict(overrides), registry=registry), registry


def identity(tree_path: Path, suite: Suite, seed: int, overrides: dict, episode_fn: Any,
             options: dict | None = None, config: dict | None = None) -> dict:
    """``run.json``'s identity of a run (:func:`consistnav_bt.trials.identity.build`);
    ``config["camera"]`` defaults to the suite's camera (:meth:`Suite.camera_settings`)."""
    compiled, registry = compile_tree(tree_path, overrides)
    config = {"camera": suite.camera_settings(), **(config or {})}
    return ident.build(tree_path, compiled, registry, suite, seed, overrides, episode_fn,
                       options=options, config=config)


def run_tree_digests(run_id: dict) -> dict[str, str]:
    """``{file label: sha256}`` of the tree files in a run's identity (``inputs`` of kind tree)."""
    return {name: spec["sha256"] for name, spec in (run_id.get("inputs") or {}).items()
            if isinstance(spec, dict) and spec.get("kind") == "tree"}


def run_trial(tree_path: str | Path, suite: Suite | str | Path, out_dir: str | Path, *,
              seed: int | None = None, episodes: int | None = None, workers: int = 1,
              backend: str = "local", address: str | None = None, resume: bool = False,
              force_resume: bool = False,
              episode_timeout: float | None = DEFAULT_EPISODE_TIMEOUT,
              snapshots: str = "none", overrides: dict | None = None,
              episode_fn: EpisodeFn = default_episode_fn,
              sampler: planning.Sampler = planning.default_sampler,
              options: dict | None = None, cause_params: CauseParams | None = None,
              progress: bool = True, label: str | None = None,
              config: dict | None = None, feed: Any = None,
              renderer: str | None = None) -> TrialResult:
    """Run a trial (see the module docstring); returns its :class:`TrialResult`.

    ``episode_timeout``: seconds an episode may run before its worker is killed and it
    becomes an ``episode-timeout`` error record (None: no limit). ``force_resume``: resume
    even though the run's inputs, config or params changed (recorded in ``run.json``).
    ``config``: more settings of the stack, recorded and compared under ``config`` in
    ``run.json`` (:func:`consistnav_bt.trials.identity.config_section`). ``feed``: a
    :class:`~consistnav_bt.trials.feed.TickFeed` the episodes' ticks go to, live (not part
    of the run's identity). ``renderer``: ``tiny`` or ``egl`` over the suite's
    ``camera.renderer`` (``--renderer``); the settled camera is ``config["camera"]``.

    Raises :class:`~consistnav_bt.errors.InputError` (one line) for a bad suite, a missing
    tree, an occupied or locked ``out_dir``, or a ``resume`` of a different run.
    """
    t0 = time.perf_counter()
    tree_path = Path(tree_path)
    if not tree_path.is_file():
        raise InputError(f"tree file '{tree_path}' not found", str(tree_path), code="bad-tree")
    if snapshots not in SNAPSHOT_MODES:
        raise InputError(f"--snapshots must be one of {', '.join(SNAPSHOT_MODES)}, not {snapshots!r}",
                         code="bad-option")
    if backend not in BACKENDS:
        raise InputError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}",
                         code="bad-backend")
    if workers < 1:
        raise InputError(f"--workers must be at least 1, not {workers}", code="bad-option")
    if episodes is not None and episodes < 1:
        raise InputError(f"--episodes must be at least 1, not {episodes}", code="bad-option")
    if episode_timeout is not None and not float(episode_timeout) > 0:
        raise InputError(f"--episode-timeout must be a positive number of seconds, not "
                         f"{episode_timeout}", code="bad-option")
    if renderer is not None and renderer not in RENDERERS:
        raise InputError(f"--renderer must be one of {', '.join(RENDERERS)}, not {renderer!r}",
                         code="bad-option")
    suite = suite if isinstance(suite, Suite) else load_suite(suite)
    seed = suite.seed if seed is None else int(seed)
    overrides = dict(overrides or {})
    config = {**(config or {}), "camera": suite.camera_settings(renderer)}
    preflight = getattr(episode_fn, "preflight", None)
    if preflight is not None:  # a renderer that cannot run fails here, before any folder
        for line in preflight(suite, config, workers):
            print(line, file=sys.stderr)

    run_id = identity(tree_path, suite, seed, overrides, episode_fn, options=options,
                      config=config)
    # provenance, not identity: kept out of the run hash (a docs-only commit changes no
    # episode), stamped into run.json so tables can refuse runs of different commits
    run_id["commit"] = code_commit()
    run_id["code"] = code_version()   # same code across docs-only commits (trials/commit.py)
    # plan before the folder is opened: a suite whose scenes cannot be built or sampled
    # (an unmet min_start_distance, say) fails here and leaves no run.json behind
    tasks = planning.plan_trial(suite, seed, limit=episodes, sampler=sampler)
    store = ResultStore.open(out_dir, run_id, resume=resume, force_resume=force_resume)
    try:
        planned = {t.episode_id for t in tasks}
        done = [r for r in store.records if r["episode_id"] in planned]
        finished = {r["episode_id"] for r in done}
        todo = [t for t in tasks if t.episode_id not in finished]
        feed_at = None if feed is None else feed.begin_run(
            label or run_id["tree"], tree_path=tree_path.resolve(), overrides=overrides)
        context = EpisodeContext(tree_path=str(tree_path.resolve()), overrides=overrides,
                                 suite=suite, out_dir=str(Path(out_dir).resolve()),
                                 snapshots=snapshots, cause_params=cause_params or CauseParams(),
                                 options=dict(options or {}), config=dict(config or {}),
                                 home=str(paths.home()) if paths.home() else None,
                                 feed=feed_at, tree_digests=run_tree_digests(run_id))
        changed: list[str] = []
        with TrialProgress(len(tasks), done, label=label or run_id["tree"],
                           enabled=progress) as bar:
            def on_result(record: dict) -> None:
                if (record.get("error") or {}).get("kind") == INPUTS_CHANGED:
                    changed.append(record["error"]["message"])    # not recorded: --resume runs it
                    return
                store.append(record)
                bar.update(record)
                if feed_at is not None:
                    feed.finish(feed_at.run, record)

            run_backend(backend, todo, episode_fn, context, on_result, workers=workers,
                        address=address, episode_timeout=episode_timeout)
        if changed:
            kept = sum(1 for r in store.records if r["episode_id"] in planned)
            raise InputError(f"{changed[0]}: {len(changed)} episodes were not run, so the run does not "
                             f"mix two trees; the {kept} finished episodes are kept in {out_dir}; "
                             f"restore the file and --resume, or start a new run in another folder",
                             str(tree_path), code="inputs-changed")
        order = {t.episode_id: t.index for t in tasks}
        records = sorted((r for r in store.records if r["episode_id"] in planned),
                         key=lambda r: order[r["episode_id"]])
        summary = summarize(records, run_id["tree"], suite.name)
        store.write_summary(summary)
    finally:
        store.close()
    return TrialResult(out_dir=Path(out_dir), summary=summary, records=records, ran=len(todo),
                       seconds=time.perf_counter() - t0)
