"""The tree commands: ``validate``, ``show``, ``graph``, ``schema``.

::

    consistnav-bt validate trees/consistnav.yaml trees/ablation/*.yaml --set tau_c=0.2
    consistnav-bt show trees/consistnav.yaml                    # py_trees unicode tree
    consistnav-bt show trees/consistnav.yaml --format png -o tree.png
    consistnav-bt graph trees/consistnav.yaml --format dot      # the state graph
    consistnav-bt schema > tree.schema.json                     # for editors

A file given on the command line that does not exist as given is looked up in the
``trees/`` content folders (:func:`consistnav_bt.paths.resolve`), so
``consistnav-bt validate consistnav.yaml`` works from any directory. Exit codes: 0 ok,
1 invalid input, 2 usage.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from consistnav_bt import paths
from consistnav_bt.engine.tree import display
from consistnav_bt.engine.tree.compiler import compile_file
from consistnav_bt.engine.tree.diagnostics import COMMAND_LINE, Diagnostics, TreeError
from consistnav_bt.engine.tree.registry import load_registry
from consistnav_bt.engine.tree.schema import build_schema
from consistnav_bt.outputs import check_output, write_output
from consistnav_bt.yaml_source import parse as parse_yaml


def parse_set(text: str) -> tuple[str, Any]:
    """``k=v`` -> ``(k, v)``, ``v`` read as a YAML scalar (or a flow list)."""
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    value = None
    if raw.strip():
        # the one bounded reader: a flow-style alias bomb on the command line is refused too
        diags = Diagnostics()
        parsed = parse_yaml(raw, COMMAND_LINE, diags, max_nodes=1000)
        if diags.has_errors:
            raise argparse.ArgumentTypeError(f"{text!r}: the value is not a YAML scalar or a "
                                             f"short flat list") from None
        value = parsed.plain() if parsed is not None else None
    if isinstance(value, dict) or (isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value)):
        raise argparse.ArgumentTypeError(f"{text!r}: a param is a scalar or a flat list")
    if not isinstance(value, (str, int, float, bool, list, type(None))):
        value = raw  # dates and the like: as text
    return key, value


def register(subparsers) -> None:
    """Add the tree commands to the ``consistnav-bt`` parser."""
    p = subparsers.add_parser("validate", help="check tree files; print FILE: ok or the problems",
                              description="Check tree files and print one line per problem.")
    p.add_argument("files", nargs="+", metavar="FILE")
    _add_set(p)
    p.set_defaults(func=cmd_validate)

    p = subparsers.add_parser("show", help="print a compiled tree (unicode, dot or png)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--format", choices=("unicode", "dot", "png"), default="unicode")
    p.add_argument("-o", "--output", metavar="OUT", help="write to OUT (required for png)")
    _add_set(p)
    p.set_defaults(func=cmd_show)

    p = subparsers.add_parser("graph", help="print the state graph (text, dot or png)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--format", choices=("text", "dot", "png"), default="text")
    p.add_argument("-o", "--output", metavar="OUT", help="write to OUT (required for png)")
    _add_set(p)
    p.set_defaults(func=cmd_graph)

    p = subparsers.add_parser("schema", help="print the JSON Schema of tree files, for editors")
    p.add_argument("-o", "--output", metavar="OUT", help="write to OUT instead of stdout")
    p.set_defaults(func=cmd_schema)


def _add_set(p) -> None:
    p.add_argument("--set", dest="overrides", action="append", type=parse_set, default=[],
                   metavar="NAME=VALUE", help="override a tree param (value read as YAML)")


def _resolve(file: str) -> Path:
    return paths.resolve("trees", file)


def cmd_validate(args) -> int:
    registry = load_registry()
    printed: set[str] = set()
    failed = False
    for d in registry.problems:  # broken behaviours: once, not once per file
        _say(str(d), printed, sys.stderr)
        failed |= d.is_error
    overrides = dict(args.overrides)
    for file in args.files:
        try:
            ct = compile_file(_resolve(file), overrides=overrides, registry=registry)
        except TreeError as exc:
            failed = True
            for d in exc.diagnostics:
                _say(str(d), printed, sys.stderr)
            continue
        for d in ct.diagnostics:
            _say(str(d), printed, sys.stderr)
        print(f"{file}: ok")
    return 1 if failed else 0


def _say(line: str, printed: set[str], stream) -> None:
    if line not in printed:
        printed.add(line)
        print(line, file=stream)


def _compiled(args):
    return compile_file(_resolve(args.file), overrides=dict(args.overrides))


def _emit(args, text: str, dot_text: str | None = None) -> int:
    if args.format == "png":
        if not args.output:
            print("consistnav-bt: --format png needs -o OUT", file=sys.stderr)
            return 2
        display.render_png(dot_text or text, str(check_output(args.output)))
        return 0
    if args.output:
        write_output(args.output, text)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 0


def cmd_show(args) -> int:
    if args.format == "png" and not args.output:
        print("consistnav-bt: --format png needs -o OUT", file=sys.stderr)
        return 2
    ct = _compiled(args)
    if args.format == "unicode":
        return _emit(args, display.tree_unicode(ct.root))
    dot = display.tree_dot(ct.root)
    return _emit(args, dot, dot)


def cmd_graph(args) -> int:
    if args.format == "png" and not args.output:
        print("consistnav-bt: --format png needs -o OUT", file=sys.stderr)
        return 2
    ct = _compiled(args)
    if args.format == "text":
        return _emit(args, display.graph_text(ct.graph, ct.name))
    dot = display.graph_dot(ct.graph, ct.name)
    return _emit(args, dot, dot)


def cmd_schema(args) -> int:
    registry = load_registry()
    for d in registry.problems:
        print(str(d), file=sys.stderr)
    text = json.dumps(build_schema(registry), indent=2) + "\n"
    if args.output:
        write_output(args.output, text)
    else:
        sys.stdout.write(text)
    return 1 if any(d.is_error for d in registry.problems) else 0
