"""Positioned YAML for tree files: every key and value knows the line and column it is written at.

The reader itself is :mod:`consistnav_bt.yaml_source`, shared by trees, suites and scene
specs (bounded: 1 MB, 100,000 nodes after aliases, 100 levels; see its docstring). This
module re-exports its names under the old path, with the tree format's error codes as the
defaults: invalid YAML is ``yaml-syntax``; a duplicate key, a key that is not a scalar and
a recursive alias are ``bad-structure``; a bound passed is ``yaml-too-large``.

>>> from consistnav_bt.engine.tree.diagnostics import Diagnostics
>>> doc = parse("root:\\n  - Perceive\\n", "t.yaml", Diagnostics())
>>> doc.get("root").items[0].value, doc.get("root").items[0].line, doc.get("root").items[0].col
('Perceive', 2, 5)
"""

from __future__ import annotations

from consistnav_bt.yaml_source import (MAX_BYTES, MAX_DEPTH, MAX_NODES, TREE_CODES, Map,
                                       PositionedReader, Scalar, Seq, Value, describe, parse, quote,
                                       read_source)

__all__ = ["MAX_BYTES", "MAX_DEPTH", "MAX_NODES", "TREE_CODES", "Map", "PositionedReader",
           "Scalar", "Seq", "Value", "describe", "parse", "quote", "read_source"]
