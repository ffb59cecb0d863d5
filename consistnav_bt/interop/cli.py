"""The interop commands: ``export``, ``import``, ``export-log``.

::

    consistnav-bt export trees/consistnav.yaml --format btcpp -o consistnav.xml [--inline]
    consistnav-bt import nav2_tree.xml -o nav2.yaml --placeholders [--leaf-map MAP.yaml]
    consistnav-bt export-log runs/x/snapshots/ep3.snap.jsonl.gz -o ep3.btlog

Exit codes: 0 ok, 1 invalid input (one line per problem, ``FILE:LINE:COL: error[CODE]``),
2 usage. ``docs/interop.md`` is the guide.
"""

from __future__ import annotations

import sys
from pathlib import Path

from consistnav_bt import paths
from consistnav_bt.engine.tree.cli import parse_set
from consistnav_bt.engine.tree.compiler import compile_file
from consistnav_bt.engine.tree.registry import load_registry
from consistnav_bt.outputs import check_output, write_output


def register(subparsers) -> None:
    """Add ``export``, ``import`` and ``export-log`` to the ``consistnav-bt`` parser."""
    p = subparsers.add_parser(
        "export", help="write a tree as a BehaviorTree.CPP v4 XML file (Groot2 opens it)",
        description="Write a tree file (and its subtrees) as BehaviorTree.CPP v4 XML: one "
                    "<BehaviorTree> per subtree, and a <TreeNodesModel> of every leaf type.",
        epilog="example: consistnav-bt export trees/consistnav.yaml --format btcpp -o consistnav.xml")
    p.add_argument("file", metavar="TREE")
    p.add_argument("--format", choices=("btcpp",), default="btcpp", help="the output format (btcpp)")
    p.add_argument("-o", "--output", metavar="OUT", help="write to OUT instead of stdout")
    p.add_argument("--inline", action="store_true", help="one <BehaviorTree>: subtrees written in place")
    p.add_argument("--set", dest="overrides", action="append", type=parse_set, default=[],
                   metavar="NAME=VALUE", help="override a tree param (value read as YAML)")
    p.set_defaults(func=cmd_export)

    p = subparsers.add_parser(
        "import", help="read a BehaviorTree.CPP v3/v4 or Nav2 XML file as tree YAML",
        description="Convert a BehaviorTree.CPP XML file (and its <include>s) into tree YAML: the "
                    "main tree into OUT, each subtree into OUT's folder OUT_subtrees/.",
        epilog="example: consistnav-bt import navigate_to_pose.xml -o nav.yaml --placeholders")
    p.add_argument("file", metavar="FILE.xml")
    p.add_argument("-o", "--output", metavar="OUT.yaml", required=True, help="the main tree's YAML file")
    p.add_argument("--leaf-map", metavar="MAP.yaml",
                   help="map BT.CPP leaf types to our leaves: 'Type: OurLeaf' or "
                        "'Type: {leaf: OurLeaf, params: {...}, ports: {port: param}}'")
    p.add_argument("--placeholders", action="store_true",
                   help="leaves and decorators with no equivalent become Placeholder / placeholder_decorator")
    p.add_argument("--model", metavar="MODELS.xml", action="append", default=[],
                   help="a <TreeNodesModel> file (e.g. Nav2's nav2_tree_nodes.xml): node kinds and ports to check")
    p.add_argument("--main", metavar="ID", help="the <BehaviorTree> to import (default: main_tree_to_execute)")
    p.set_defaults(func=cmd_import)

    p = subparsers.add_parser(
        "export-log", help="write a tick snapshot as a Groot2 log (.btlog, BT.CPP's FileLogger2)",
        description="Write an episode's tick snapshot as a BT.CPP FileLogger2 file, which "
                    "Groot2's log replay opens.",
        epilog="example: consistnav-bt export-log runs/r/snapshots/ep3.snap.jsonl.gz -o ep3.btlog")
    p.add_argument("file", metavar="SNAPSHOT")
    p.add_argument("-o", "--output", metavar="OUT.btlog", required=True)
    p.add_argument("--tick-ms", type=float, default=100.0, metavar="MS",
                   help="time between two ticks on Groot2's timeline (default 100)")
    p.set_defaults(func=cmd_export_log, parser=p)


def cmd_export(args) -> int:
    from consistnav_bt.interop.btcpp_export import export_tree
    registry = load_registry()
    ct = compile_file(paths.resolve("trees", args.file), overrides=dict(args.overrides), registry=registry)
    text = export_tree(ct, registry, inline=args.inline).xml()
    if args.output:
        write_output(args.output, text)
    else:
        sys.stdout.write(text)
    return 0


def cmd_import(args) -> int:
    from consistnav_bt.interop.btcpp_files import read_leaf_map, read_models
    from consistnav_bt.interop.btcpp_import import import_file
    registry = load_registry()
    out = check_output(args.output)
    leaf_map = read_leaf_map(args.leaf_map, registry) if args.leaf_map else None
    models = [m for f in args.model for m in read_models(f)]
    result = import_file(args.file, out, registry, leaf_map=leaf_map, placeholders=args.placeholders,
                         models=models, main=args.main)
    for d in result.warnings:
        print(str(d), file=sys.stderr)
    written = []
    for path, text in result.files.items():
        if path != out:
            path.parent.mkdir(parents=True, exist_ok=True)
        written.append(write_output(path, text))
    compile_file(out, registry=registry)  # what was written must compile (TreeError otherwise)
    extra = f" and {len(written) - 1} subtree file(s) in {written[1].parent}" if len(written) > 1 else ""
    print(f"{args.file}: tree {result.main} -> {out}{extra}")
    return 0


def cmd_export_log(args) -> int:
    from consistnav_bt.interop.btlog import export_log
    if not str(args.output).endswith(".btlog"):
        args.parser.error("-o: Groot2 opens logs named *.btlog; give OUT.btlog")
    if not args.tick_ms > 0:
        args.parser.error("--tick-ms must be above 0")
    check_output(args.output)
    data = export_log(args.file, load_registry(), tick_us=int(round(args.tick_ms * 1000)),
                      on_warning=lambda line: print(line, file=sys.stderr))
    write_output(Path(args.output), data)
    return 0
