"""Expanding a suite into the ordered list of episodes a trial runs.

Each episode is an :class:`EpisodeTask`: an id, its scene, its target, and its own seed.
Three rules make a trial reproducible whatever runs it:

1. **Seeds come from names, not from order.** An episode's seed is
   ``derive_seed(suite_seed, episode_id)`` (a hash), so a worker, a Ray task or a resumed
   run computes the same seed for the same episode, whichever worker picks it up and in
   whatever order. The scene sampler's seed is ``derive_seed(suite_seed, "sample/" + scene)``.
2. **Ids come from the suite.** ``<scene>-e<k>``: the scene's label (``apartment-0003``
   for seed 3 of the ``apartment`` generator; a spec file's stem for ``files:``) and the
   episode's index inside its scene.
3. **The order interleaves scenes.** Episode 0 of every scene, then episode 1 of every
   scene, ...; so ``--episodes N`` takes a prefix that spreads over N scenes instead of
   exhausting the first one.

The plan is built once, in the process that starts the trial; the tasks (with their
``EpisodeSpec``) are what workers receive.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from consistnav_bt.trials.suite import Suite


def derive_seed(suite_seed: int, name: str) -> int:
    """A 32-bit seed from ``(suite_seed, name)``: sha256, first four bytes, big-endian.

    Stable across processes, machines and Python versions (unlike ``hash()``).
    """
    digest = hashlib.sha256(f"{int(suite_seed)}/{name}".encode()).digest()
    return int.from_bytes(digest[:4], "big")


@dataclass(frozen=True)
class EpisodeTask:
    """One episode to run.

    Attributes:
        episode_id: unique within the suite, ``<scene>-e<k>``.
        scene: the scene's label.
        scene_seed: the generator seed of the scene (None for a hand-made spec file).
        target: the target category.
        seed: this episode's seed, ``derive_seed(suite_seed, episode_id)``.
        index: position in the plan (the order records are reported in).
        spec: the scenes module's ``EpisodeSpec`` (start, view points, geodesic, ...);
            opaque to the runner, handed to the episode function.
        scene_spec: the scene's ``SceneSpec`` (walls, objects), for the world and the
            evidence; None for a synthetic plan.
    """

    episode_id: str
    scene: str
    scene_seed: int | None
    target: str
    seed: int
    index: int
    spec: Any = None
    scene_spec: Any = None


#: ``sampler(suite, seed) -> [(scene_label, scene_seed, scene_spec, [EpisodeSpec, ...]), ...]``
Sampler = Callable[[Suite, int], list[tuple[str, Any, Any, list[Any]]]]


def scene_labels(suite: Suite) -> list[tuple[str, int | None]]:
    """``(label, scene_seed)`` for each scene of the suite, in the suite's order."""
    scenes = suite.scenes
    if "generator" in scenes:
        return [(f"{scenes['generator']}-{s:04d}", s) for s in scenes["seeds"]]
    return [(Path(f).stem, None) for f in scenes["files"]]


def default_sampler(suite: Suite, seed: int) -> list[tuple[str, Any, Any, list[Any]]]:
    """Build the suite's scenes and sample ``episodes_per_scene`` episodes in each.

    Uses :func:`consistnav_bt.sim.scenes_from_suite` and
    :func:`consistnav_bt.sim.episodes.sample_episodes`; each scene's sampler seed is
    ``derive_seed(seed, "sample/" + label)``. A problem only building or sampling reveals
    (a generator seed whose rooms cannot be connected, a ``min_start_distance`` a scene
    cannot meet) is a ``bad-suite`` error at its place in the suite file, raised here,
    before the first episode runs.
    """
    from consistnav_bt.errors import InputError
    from consistnav_bt.sim.episodes import StartDistanceError, sample_episodes

    labels = scene_labels(suite)
    out = []
    for i, (label, _) in enumerate(labels):
        spec, scene_seed = _build_scene(suite, i)
        try:
            episodes = sample_episodes(spec, suite.episodes_per_scene,
                                       derive_seed(seed, f"sample/{label}"),
                                       targets=list(suite.targets) if suite.targets else None,
                                       protocol=dict(suite.protocol) or None)
        except StartDistanceError as exc:
            raise suite.error(exc.message, "protocol", "min_start_distance") from None
        except InputError as exc:
            if exc.file is not None:
                raise
            raise suite.error(f"scene {label}: {exc.message}", *_scene_path(suite, i)) from None
        out.append((label, scene_seed, spec, list(episodes)))
    return out


def _scene_path(suite: Suite, i: int) -> tuple:
    """Where scene ``i`` is named in the suite: its seed, or its ``files:`` entry."""
    return ("scenes", "seeds", i) if "generator" in suite.scenes else ("scenes", "files", i)


def _build_scene(suite: Suite, i: int):
    """Scene ``i`` of the suite, ``(spec, scene_seed)``; a generator failure at its seed."""
    from consistnav_bt.errors import InputError
    from consistnav_bt.sim import scenes_from_suite

    scenes = suite.scenes
    one = {**scenes, "seeds": [scenes["seeds"][i]]} if "generator" in scenes \
        else {**scenes, "files": [scenes["files"][i]]}
    try:
        return scenes_from_suite(one, suite.base_dir, str(suite.path))[0]
    except InputError as exc:
        if exc.file is not None and exc.file != str(suite.path):
            raise  # a scene spec file's own error, at its place in that file
        raise suite.error(exc.message, *_scene_path(suite, i)) from None


def interleave(per_scene: list[tuple[str, Any, Any, list[Any]]], seed: int,
               limit: int | None = None) -> list[EpisodeTask]:
    """Order sampled episodes scene-interleaved and give each its id and seed (rules 1-3)."""
    tasks: list[EpisodeTask] = []
    depth = max((len(eps) for *_, eps in per_scene), default=0)
    for k in range(depth):
        for label, scene_seed, scene_spec, episodes in per_scene:
            if k >= len(episodes):
                continue
            spec = episodes[k]
            episode_id = f"{label}-e{k:02d}"
            tasks.append(EpisodeTask(episode_id=episode_id, scene=label, scene_seed=scene_seed,
                                     target=str(getattr(spec, "target", "")),
                                     seed=derive_seed(seed, episode_id), index=len(tasks),
                                     spec=spec, scene_spec=scene_spec))
            if limit is not None and len(tasks) >= limit:
                return tasks
    return tasks


def plan_trial(suite: Suite, seed: int | None = None, limit: int | None = None,
               sampler: Sampler = default_sampler) -> list[EpisodeTask]:
    """The trial's episodes: sample every scene, interleave, keep the first ``limit``.

    ``seed`` defaults to the suite's own ``seed:``.
    """
    seed = suite.seed if seed is None else seed
    return interleave(sampler(suite, seed), seed, limit)
