"""Benchmark: the time to compile the full shipped tree with its subtrees.

Run::

    .venv/bin/python -m benchmarks.bench_compile [--repeats 30] [--tree PATH]

The tree is ``trees/consistnav.yaml`` when it exists, else the largest shipped tree (the
output says which). The registry (importing the ``behaviours/`` modules) is loaded once,
timed separately, as ``validate`` and the trial runner do; each repeat then reads, checks and
builds the whole tree, subtrees included. Reported: median and best of the repeats, and the
node count.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

from consistnav_bt import paths
from consistnav_bt.tree import compile_file, load_registry


def default_tree() -> Path:
    trees = paths.builtin("trees")
    full = trees / "consistnav.yaml"
    if full.is_file():
        return full
    return max(trees.rglob("*.yaml"), key=lambda p: p.stat().st_size)


def count_nodes(root) -> int:
    return 1 + sum(count_nodes(c) for c in root.children)


def measure(tree: Path, repeats: int) -> dict:
    t0 = time.perf_counter()
    registry = load_registry()
    registry_s = time.perf_counter() - t0
    times = []
    ct = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        ct = compile_file(tree, registry=registry)
        times.append(time.perf_counter() - t0)
    return {"tree": str(tree), "files": len(ct.sources), "nodes": count_nodes(ct.root),
            "registry_ms": registry_s * 1e3, "median_ms": statistics.median(times) * 1e3,
            "best_ms": min(times) * 1e3, "repeats": repeats}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--tree", type=Path, default=None)
    args = ap.parse_args(argv)
    tree = args.tree or default_tree()
    r = measure(tree, args.repeats)
    print(f"machine: nproc={os.cpu_count()} python={platform.python_version()}")
    print(f"tree: {r['tree']} ({r['files']} files, {r['nodes']} nodes)")
    print(f"registry load (first, imports behaviours/): {r['registry_ms']:.1f} ms")
    print(f"compile: median {r['median_ms']:.2f} ms, best {r['best_ms']:.2f} ms over {r['repeats']} repeats")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
