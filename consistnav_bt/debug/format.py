"""The snapshot file format, versions 1 and 2: its name, its status codes and the tree structure.

A snapshot is a gzip file of JSON Lines (see ``docs/snapshots.md``)::

    {"format": "consistnav-bt-snapshot", "version": 1, "tree": {...}, "sources": {...}, "meta": {...}}
    {"tick": 0, "step": 0, "state": "SEARCH", "action": "LEFT", "status": "SS.S..", "changed": {...}}
    {"tick": 1, ...}
    {"end": true, "ticks": 2}

The header holds the tree's structure as a list of nodes in pre-order, so node ``i`` of the
list is character ``i`` of every tick's ``status`` string.

Version 2 (written since the viewer) is version 1 plus: each leaf's ``params``, ``reads`` and
``writes`` in its node entry (:func:`node_details`), a header ``recording`` object, and, when
recorded at the frames level, a ``view`` object on tick lines
(:mod:`consistnav_bt.debug.frames`). Readers read both versions. This module builds that structure
from a py_trees tree and owns the codes; the recorder writes them, the reader checks them.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import py_trees
from py_trees import composites, decorators
from py_trees.common import Status

#: The ``format`` field of every snapshot header.
FORMAT = "consistnav-bt-snapshot"
#: The format version this code writes.
VERSION = 2
#: The format versions this code reads.
VERSIONS = (1, 2)

#: One character per node status in a tick's ``status`` string.
STATUS_CODES: dict[Status, str] = {
    Status.SUCCESS: "S",
    Status.FAILURE: "F",
    Status.RUNNING: "R",
    Status.INVALID: "I",
}
#: The character of a node that did not run this tick.
NOT_TICKED = "."
#: Status names by code (``"F"`` -> ``"FAILURE"``), and ``"."`` -> ``"NOT_TICKED"``.
STATUS_NAMES: dict[str, str] = {code: status.name for status, code in STATUS_CODES.items()}
STATUS_NAMES[NOT_TICKED] = "NOT_TICKED"


def node_kind(node: py_trees.behaviour.Behaviour) -> str:
    """The key of :data:`py_trees.display.unicode_symbols` that draws this node.

    One of ``sequence_with_memory``, ``sequence_without_memory``, ``selector_with_memory``,
    ``selector_without_memory``, ``parallel``, ``decorator``, ``behaviour`` (the same test as
    py_trees' own text renderer, so a replay looks like ``py_trees.display.unicode_tree``).
    """
    if isinstance(node, composites.Parallel):
        return "parallel"
    if isinstance(node, decorators.Decorator):
        return "decorator"
    if isinstance(node, composites.Sequence):
        return "sequence_with_memory" if node.memory else "sequence_without_memory"
    if isinstance(node, composites.Selector):
        return "selector_with_memory" if node.memory else "selector_without_memory"
    return "behaviour"


def tree_nodes(root: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
    """Every node under ``root``, in pre-order (the order of a snapshot's node ids)."""
    out = [root]
    for child in root.children:
        out.extend(tree_nodes(child))
    return out


def tree_structure(root: py_trees.behaviour.Behaviour) -> list[dict[str, Any]]:
    """The header's ``tree.nodes``: one dict per node, in pre-order.

    Each has ``id`` (its index), ``name``, ``type`` (the tree file's type name when the
    compiler set ``node.node_type``, else the class name), ``class`` (module-qualified
    class), ``kind`` (see :func:`node_kind`), ``source`` (``[file, line, col]`` when the
    compiler set ``node.source``, else null) and ``children`` (ids).
    """
    nodes = tree_nodes(root)
    index = {id(n): i for i, n in enumerate(nodes)}
    out = []
    for i, n in enumerate(nodes):
        cls = type(n)
        source = getattr(n, "source", None)
        out.append({
            "id": i,
            "name": str(n.name),
            "type": str(getattr(n, "node_type", None) or cls.__name__),
            "class": f"{cls.__module__}.{cls.__qualname__}",
            "kind": node_kind(n),
            "source": _source(source),
            "children": [index[id(c)] for c in n.children],
        })
    return out


def _source(source: Any) -> list[Any] | None:
    if isinstance(source, (tuple, list)) and len(source) == 3:
        file, line, col = source
        return [str(file), int(line), int(col)]
    return None


def node_details(node: py_trees.behaviour.Behaviour) -> dict[str, Any]:
    """What version 2 adds to a node's header entry: ``params`` (the compiler's resolved
    params, summarised) and the blackboard keys its class ``reads`` and ``writes``; each only
    when the node has them (py_trees' own composites have none)."""
    from consistnav_bt.debug.summary import summarise

    out: dict[str, Any] = {}
    params = getattr(node, "params", None)
    if not isinstance(params, dict) and isinstance(getattr(node, "p", None), SimpleNamespace):
        params = vars(node.p)  # a Leaf built in Python: its resolved params
    if isinstance(params, dict) and params:
        out["params"] = {str(k): summarise(v) for k, v in params.items()}
    for attr, key in (("READS", "reads"), ("WRITES", "writes")):
        keys = getattr(type(node), attr, None)
        if isinstance(keys, (tuple, list)) and keys:
            out[key] = [str(k) for k in keys]
    return out
