"""``consistnav-bt scenes ...``: look at scenes, check specs, see what the agent sees.

::

    consistnav-bt scenes list
    consistnav-bt scenes check scenes/specs/studio.yaml
    consistnav-bt scenes show studio -o top.png                 # top-down, episode 0
    consistnav-bt scenes show --suite scenes/suites/val.yaml --seed 103 --episode 2 -o top.png
    consistnav-bt scenes render apartment:7 -o frame.png        # RGB | depth | segmentation
    consistnav-bt scenes render studio --pose 2.5 2.0 90 -o frame.png
    consistnav-bt scenes render apartment:7 --renderer egl --size 640 480 -o frame.png

A scene is a spec path or built-in name, ``apartment:SEED``, or ``--suite S --seed K``
(the generator seed of a generator suite, or the index into a ``files:`` suite). Only the
suite's ``scenes:``, ``episodes_per_scene``, ``targets`` and ``protocol`` are read here.
Episodes are sampled with ``--episode-seed`` (default 0); the trial runner derives its own.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from consistnav_bt.errors import InputError
from consistnav_bt.outputs import check_output
from consistnav_bt.sim.egl import DEFAULT_RENDERER, RENDERERS


def register(subparsers) -> None:
    """Add ``scenes`` and its subcommands to the top-level parser."""
    p = subparsers.add_parser("scenes", help="show, render and check scenes (top-down maps, agent views)",
                              description="Look at scenes: top-down maps, agent camera frames, spec checks.")
    sub = p.add_subparsers(dest="scenes_command", metavar="SUBCOMMAND", parser_class=type(p))
    p.set_defaults(func=lambda args: _usage(p))

    def scene_args(q):
        q.add_argument("spec", nargs="?", metavar="SPEC",
                       help="a scene spec path or built-in name (e.g. studio), or apartment:SEED")
        q.add_argument("--suite", metavar="S", help="take the scene from this suite's scenes: block")
        q.add_argument("--seed", type=int, metavar="K",
                       help="with --suite: the generator seed (default: the first), or the index into files:")
        q.add_argument("--episode", type=int, default=0, metavar="I", help="which sampled episode (default 0)")
        q.add_argument("--episode-seed", type=int, default=0, metavar="N", help="episode sampler seed (default 0)")
        q.add_argument("--target", metavar="CATEGORY", help="sample episodes for this target category only")
        q.add_argument("-o", "--out", required=True, metavar="PNG", help="the picture to write")

    show = sub.add_parser("show", help="top-down map: rooms, labelled objects, start, view points, shortest path")
    scene_args(show)
    show.add_argument("--grid", action="store_true", help="shade the navigable cells of the ground-truth grid")
    show.set_defaults(func=cmd_show)

    render = sub.add_parser("render", help="the agent's RGB, depth and segmentation side by side")
    scene_args(render)
    render.add_argument("--pose", type=float, nargs=3, metavar=("X", "Y", "THETA_DEG"),
                        help="camera pose instead of the episode start (theta in degrees)")
    render.add_argument("--size", type=_image_side, nargs=2, default=(320, 240), metavar=("W", "H"),
                        help="image size, each side 16..2048 (default 320 240)")
    render.add_argument("--renderer", choices=RENDERERS, default=DEFAULT_RENDERER,
                        help="tiny (pybullet's TinyRenderer, default) or egl (OpenGL through EGL "
                             "and Mesa; docs/scenes.md, 'Renderers')")
    render.set_defaults(func=cmd_render)

    check = sub.add_parser("check", help="load a spec (or generate a scene) and report problems")
    check.add_argument("spec", metavar="SPEC", help="a scene spec path or built-in name, or apartment:SEED")
    check.set_defaults(func=cmd_check)

    lst = sub.add_parser("list", help="the built-in scene specs")
    lst.set_defaults(func=cmd_list)


def _usage(parser) -> int:
    parser.print_help(sys.stderr)
    return 2


def _read_suite(path: str) -> dict:
    """The minimal suite reading this command needs (the trial engine owns the full format),
    through the bounded positioned reader (:mod:`consistnav_bt.yaml_source`)."""
    from consistnav_bt import paths
    from consistnav_bt.diagnostics import DiagnosticInputError, Diagnostics
    from consistnav_bt.yaml_source import SUITE_CODES, parse, read_source

    p = paths.find_suite(path)
    diags = Diagnostics(DiagnosticInputError)
    text = read_source(p, str(p), diags, "no-file", codes=SUITE_CODES, what="suite file")
    doc = parse(text, str(p), diags, codes=SUITE_CODES) if text is not None else None
    diags.raise_if_errors()
    data = doc.plain() if doc is not None else None
    if not isinstance(data, dict) or "scenes" not in data:
        raise InputError("a suite needs a 'scenes:' block", str(p), code="bad-suite")
    data["_path"] = p
    return data


def load_scene(args):
    """``(spec, episodes_per_scene, targets, protocol)`` from the command's scene arguments."""
    from consistnav_bt.sim.catalog import parse_scene_ref, scenes_from_suite
    from consistnav_bt.sim.generator import generate

    if (args.spec is None) == (args.suite is None):
        raise InputError("give a scene spec (SPEC or apartment:SEED) or --suite S, not both", code="usage")
    if args.spec is not None:
        if args.seed is not None:
            raise InputError("--seed goes with --suite (for a generated scene write apartment:SEED)", code="usage")
        spec, _ = parse_scene_ref(args.spec)
        return spec, 1, None, None
    suite = _read_suite(args.suite)
    scenes = suite["scenes"]
    file = str(suite["_path"])
    if isinstance(scenes, dict) and "files" in scenes:
        files = scenes.get("files") or []
        k = 0 if args.seed is None else args.seed
        if not isinstance(files, list) or not 0 <= k < len(files):
            raise InputError(f"--seed {k} is not an index into the suite's {len(files)} scene files", file,
                             code="usage")
        spec, _ = scenes_from_suite({"files": [files[k]]}, suite["_path"].parent, file)[0]
    else:
        if not isinstance(scenes, dict):
            raise InputError("'scenes' must be a mapping", file, code="bad-suite")
        seeds = scenes.get("seeds") or []
        seed = args.seed if args.seed is not None else (seeds[0] if seeds else None)
        if seed is None:
            raise InputError("the suite lists no seeds; pass --seed K", file, code="usage")
        spec, _ = scenes_from_suite({**scenes, "seeds": [seed]}, suite["_path"].parent, file)[0]
        del generate  # the generator runs inside scenes_from_suite
    return spec, int(suite.get("episodes_per_scene") or 1), suite.get("targets"), suite.get("protocol")


def _episode(spec, args, n, targets, protocol):
    from consistnav_bt.sim.episodes import sample_episodes

    if args.target:
        targets = [args.target]
    if args.episode < 0:
        raise InputError(f"--episode must be >= 0, got {args.episode}", code="usage")
    eps = sample_episodes(spec, max(n, args.episode + 1), args.episode_seed, targets=targets, protocol=protocol)
    if not eps:
        raise InputError(f"scene '{spec.name}' has none of the target categories {targets or 'any'}",
                         spec.source, code="no-target")
    return eps[args.episode]


def _check_out(out: str) -> Path:
    p = Path(out)
    if p.suffix.lower() != ".png":
        raise InputError(f"the output must be a .png file, got '{out}'", out, code="bad-out")
    return check_output(p)


def cmd_show(args) -> int:
    from consistnav_bt.sim.grid import NavGrid
    from consistnav_bt.sim.topdown import save_topdown

    out = _check_out(args.out)
    spec, n, targets, protocol = load_scene(args)
    ep = _episode(spec, args, n, targets, protocol)
    grid = NavGrid.from_spec(spec)
    path = None
    if ep.feasible:
        vp = np.asarray(ep.view_points)
        field = grid.geodesic_from(ep.start[:2])
        i, j = grid.cells(vp)
        path = grid.path(ep.start[:2], vp[int(np.argmin(field[i, j]))])
    save_topdown(spec, out, episode=ep, path=path, grid=grid if args.grid else None)
    print(f"wrote {out} ({spec.name}, episode {ep.episode_id}: find {ep.target}, geodesic "
          f"{ep.geodesic:.2f} m{'' if ep.feasible else ', infeasible'})")
    return 0


def seg_colors(seg: np.ndarray) -> np.ndarray:
    """A stable colour per instance id (structure -1 dark grey): ``uint8[H, W, 3]``."""
    ids = seg.astype(np.int64)
    rgb = np.stack([(ids * 67 + 40) % 200 + 55, (ids * 131 + 90) % 200 + 55, (ids * 197 + 10) % 200 + 55], -1)
    rgb[ids < 0] = 40
    return rgb.astype(np.uint8)


def _image_side(text: str) -> int:
    """``--size`` W and H: an integer in 16..2048 (else a usage error, exit 2)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not 16 <= v <= 2048:
        raise argparse.ArgumentTypeError(f"width and height must be 16..2048, got {v}")
    return v


def cmd_render(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from consistnav_bt.interfaces import CameraSpec
    from consistnav_bt.sim.world import PyBulletWorld

    out = _check_out(args.out)
    w, h = args.size
    spec, n, targets, protocol = load_scene(args)
    if args.pose is not None:
        pose = (args.pose[0], args.pose[1], math.radians(args.pose[2]))
        label = f"pose ({pose[0]:.2f}, {pose[1]:.2f}, {args.pose[2]:.0f} deg)"
    else:
        ep = _episode(spec, args, n, targets, protocol)
        pose = ep.start
        label = f"start of {ep.episode_id} (find {ep.target})"
    with PyBulletWorld(spec, CameraSpec(width=w, height=h), renderer=args.renderer) as world:
        world.set_start(pose)
        obs = world.reset()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    try:
        axes[0].imshow(obs.rgb)
        axes[0].set_title("RGB")
        im = axes[1].imshow(np.ma.masked_invalid(obs.depth), cmap="viridis", vmin=0.0, vmax=5.0)
        axes[1].set_facecolor("black")
        axes[1].set_title("depth (m; invalid black)")
        fig.colorbar(im, ax=axes[1], fraction=0.035, pad=0.02)
        axes[2].imshow(seg_colors(obs.seg))
        for iid in sorted(set(np.unique(obs.seg)) - {-1}):
            ys, xs = np.nonzero(obs.seg == iid)
            if len(xs) > 40:
                o = world.instances[int(iid)]
                axes[2].text(float(np.median(xs)), float(np.median(ys)), f"{o.category} #{iid}", fontsize=7,
                             ha="center", va="center", bbox=dict(boxstyle="round,pad=0.1", fc="white", alpha=0.7))
        axes[2].set_title("segmentation (instance ids)")
        for ax in axes:
            ax.set_xticks([])
            ax.set_yticks([])
        fig.suptitle(f"{spec.name}: {label}, {w}x{h}, {args.renderer} renderer", fontsize=10)
        fig.tight_layout()
        fig.savefig(out, dpi=110)
    finally:
        plt.close(fig)
    print(f"wrote {out}")
    return 0


def cmd_check(args) -> int:
    from consistnav_bt.sim.catalog import parse_scene_ref
    from consistnav_bt.sim.grid import NavGrid, unreachable_rooms

    spec, _ = parse_scene_ref(args.spec)
    grid = NavGrid.from_spec(spec)
    bad = unreachable_rooms(spec, grid)
    cats = ", ".join(spec.categories()) or "none"
    print(f"{spec.name}: {len(spec.rooms)} rooms, {len(spec.wall_segments())} walls, {len(spec.doors)} doors, "
          f"{len(spec.objects)} objects ({cats}); hash {spec.hash()}")
    if bad:
        print(f"warning: rooms cut off from the main free space: {', '.join(bad)} "
              "(episodes there are flagged infeasible)")
    return 0


def cmd_list(args) -> int:
    from consistnav_bt.sim.catalog import builtin_specs

    for name in builtin_specs():
        print(name)
    return 0
