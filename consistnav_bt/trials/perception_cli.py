"""The ``perception`` commands: render a training set, train the learned detector, evaluate it.

::

    consistnav-bt perception dataset --suite scenes/suites/train.yaml --out data/perception
    consistnav-bt perception train --data data/perception --out runs/weights
    consistnav-bt perception eval --suite val --episodes 40 [--json] [--detector simulated]

``dataset`` renders :mod:`consistnav_bt.sim.dataset`'s varied frames of every scene of the
suite (one ``.npz`` shard per scene and a ``manifest.json``); ``train`` fits the detector and
the verifier of :mod:`consistnav_bt.stack.perception.learned` on them (seeded, deterministic
on CPU) and writes weights, ``card.json`` and the loss curve; ``eval`` renders the frames a
trial's camera sees on the suite's episodes and scores a detector on them (docs/perception.md).

This module sits in the application layer (it reads suites, builds their scenes through the
episode plan and renders through the simulator), so the stack's learned package imports
nothing of the simulator. torch is imported only inside the commands that need it.
Bad input is one line and exit 1; bad options exit 2.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from consistnav_bt.errors import InputError
from consistnav_bt.outputs import check_output_dir


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def register(subparsers) -> None:
    p = subparsers.add_parser("perception", help="the learned detector: dataset, train, eval "
                                                 "(docs/perception.md)")
    sub = p.add_subparsers(dest="perception_command", metavar="COMMAND")
    p.set_defaults(func=lambda args: _usage(p))

    d = sub.add_parser("dataset", help="render labelled training frames of a suite's apartments")
    d.add_argument("--suite", required=True, metavar="S", help="suite file or name (train)")
    d.add_argument("--out", required=True, metavar="DIR", help="folder for the shards and manifest.json")
    d.add_argument("--frames-per-scene", type=_positive, default=120, metavar="N",
                   help="frames rendered in each apartment (default 120)")
    d.add_argument("--variants", type=_positive, default=3, metavar="K",
                   help="colourings of each apartment (default 3)")
    d.add_argument("--scenes", type=_positive, default=None, metavar="N",
                   help="only the suite's first N apartments")
    d.add_argument("--seed", type=int, default=0, help="seeds poses, lights and colours (default 0)")
    d.set_defaults(func=cmd_dataset)

    t = sub.add_parser("train", help="train the detector and the verifier on a dataset folder")
    t.add_argument("--data", required=True, metavar="DIR", help="a folder written by 'perception dataset'")
    t.add_argument("--out", required=True, metavar="DIR", help="folder for the weights, card.json, loss.png")
    t.add_argument("--seed", type=int, default=0, help="seeds initialisation and batches (default 0)")
    t.add_argument("--detector-steps", type=_positive, default=None, metavar="N",
                   help="detector optimiser steps (default: the training config's)")
    t.add_argument("--verifier-steps", type=_positive, default=None, metavar="N",
                   help="verifier optimiser steps (default: the training config's)")
    t.add_argument("--threads", type=_positive, default=1, metavar="N",
                   help="torch threads (fixed, for reproducibility; default 1: on a shared machine a second thread mostly spin-waits)")
    t.set_defaults(func=cmd_train)

    e = sub.add_parser("eval", help="precision, recall, AP50, confusions, verifier AUC/ECE, ms per frame")
    e.add_argument("--suite", required=True, metavar="S", help="suite file or name (val)")
    e.add_argument("--episodes", type=_positive, default=None, metavar="N",
                   help="only the plan's first N episodes")
    e.add_argument("--detector", choices=("learned", "simulated"), default="learned",
                   help="which detector to score (default learned)")
    e.add_argument("--weights", metavar="DIR", default=None,
                   help="weights folder (default: the shipped weights)")
    e.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    e.add_argument("--card", action="store_true",
                   help="also record the headline figures in the weights folder's card.json "
                        "(metrics.<suite>; the learned detector only)")
    e.set_defaults(func=cmd_eval)


def _usage(parser) -> int:
    parser.print_help(sys.stderr)
    return 2


def git_commit() -> str | None:
    """The checkout's commit (with ``+dirty`` if it has changes), or None outside a checkout."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
                              capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def need_torch(what: str) -> None:
    """One line, exit 1, when torch (the ``learned`` extra) is not installed."""
    import importlib.util

    if importlib.util.find_spec("torch") is None:
        raise InputError(f"{what} needs torch; install it with pip install 'consistnav-bt[learned]'",
                         code="no-torch")


def _suite_scenes(suite):
    """``[(label, spec), ...]`` of the suite's scenes (a bad scene is a bad-suite line)."""
    from consistnav_bt.trials.plan import _build_scene, scene_labels

    return [(label, _build_scene(suite, i)[0]) for i, (label, _) in enumerate(scene_labels(suite))]


def cmd_dataset(args) -> int:
    from consistnav_bt.sim.dataset import render_dataset
    from consistnav_bt.trials.progress import bar
    from consistnav_bt.trials.suite import load_suite

    suite = load_suite(args.suite)
    out = check_output_dir(args.out)
    if (out / "manifest.json").exists():
        raise InputError("already holds a dataset (manifest.json); give --out an empty folder",
                         str(out), code="bad-out")
    scenes = _suite_scenes(suite)[: args.scenes]
    t0 = time.perf_counter()
    with bar(len(scenes) * args.frames_per_scene, "frames") as advance:
        rows = render_dataset(scenes, out, args.frames_per_scene, args.seed, args.variants,
                              progress=advance)
    manifest = {
        "format": 1, "suite": str(suite.path), "suite_name": suite.name, "suite_digest": suite.digest,
        "scene_seeds": [s.seed for _, s in scenes], "frames": sum(r["frames"] for r in rows),
        "frames_per_scene": args.frames_per_scene, "variants": args.variants, "seed": args.seed,
        "renderer": "tiny", "commit": git_commit(), "seconds": round(time.perf_counter() - t0, 1),
        "shards": rows,
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    print(f"{manifest['frames']} frames of {len(rows)} apartments in {out} "
          f"({manifest['seconds']:.0f} s)")
    return 0


def cmd_train(args) -> int:
    from consistnav_bt.stack.perception.learned.train import TrainConfig, train_all
    from consistnav_bt.trials.progress import bar

    need_torch("perception train")
    data = Path(args.data)
    if not (data / "manifest.json").is_file():
        raise InputError("no manifest.json here; give --data a folder written by "
                         "'consistnav-bt perception dataset'", str(data), code="bad-data")
    out = check_output_dir(args.out)
    cfg = TrainConfig(seed=args.seed, threads=args.threads)
    if args.detector_steps:
        cfg.detector_steps = args.detector_steps
    if args.verifier_steps:
        cfg.verifier_steps = args.verifier_steps
    with bar(cfg.detector_steps + cfg.verifier_steps, "steps") as advance:
        card = train_all(data, out, cfg, progress=advance, commit=git_commit())
    from consistnav_bt.trials.perception_eval import (CHECK_MAX_FRAMES, check_episodes, check_summary,
                                                      evaluate)

    card["check"] = check_summary(evaluate(check_episodes(), "learned", str(out), max_frames=CHECK_MAX_FRAMES))
    (out / "card.json").write_text(json.dumps(card, indent=2) + "\n")
    print(f"trained in {card['training']['seconds']:.0f} s: {out / 'detector.pt'}, "
          f"{out / 'verifier.pt'}, {out / 'card.json'}, {out / 'loss.png'}")
    return 0


def cmd_eval(args) -> int:
    from consistnav_bt.trials.perception_eval import evaluate_suite, format_report
    from consistnav_bt.trials.suite import load_suite

    suite = load_suite(args.suite)
    if args.detector == "learned":
        from consistnav_bt.stack.perception.learned.weights import check_weights

        need_torch("perception eval --detector learned")
        check_weights(args.weights)
    report = evaluate_suite(suite, args.episodes, args.detector, args.weights)
    if args.card and args.detector == "learned":
        from consistnav_bt.stack.perception.learned.weights import SHIPPED, read_card
        from consistnav_bt.trials.perception_eval import headline

        folder = Path(args.weights) if args.weights else SHIPPED
        card = read_card(folder)
        card.setdefault("metrics", {})[suite.name] = headline(report)
        (folder / "card.json").write_text(json.dumps(card, indent=2) + "\n")
    if args.json:
        print(json.dumps(report, sort_keys=True))
    else:
        print(format_report(report))
    return 0
