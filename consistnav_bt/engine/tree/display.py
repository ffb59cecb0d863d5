"""Renderings of a compiled tree and of its state graph: unicode text, Graphviz dot, png.

The tree itself is drawn by py_trees (:func:`py_trees.display.unicode_tree`,
:func:`py_trees.display.dot_tree`), so ``consistnav-bt show`` looks like every other py_trees
tool. The state graph is drawn here: one node per state (a bold box for states that have a
``state:`` branch), solid edges for ``transition:`` nodes and dashed ones for edges a leaf
can force (its ``FORCES``), each labelled with the nodes that create it.

PNG goes through Graphviz's ``dot`` program; without it, :func:`render_png` raises
:class:`GraphvizMissing` with one line saying how to install it.
"""

from __future__ import annotations

import shutil
import subprocess

import py_trees

from consistnav_bt.algo import states
from consistnav_bt.engine.tree.graph import FORCED, TRANSITION, StateGraph
from consistnav_bt.errors import ConsistNavError


class GraphvizMissing(ConsistNavError):
    """Graphviz's ``dot`` is not installed (PNG output needs it)."""


def tree_unicode(root: py_trees.behaviour.Behaviour) -> str:
    """The tree in py_trees' unicode style."""
    return py_trees.display.unicode_tree(root, show_status=False)


def tree_dot(root: py_trees.behaviour.Behaviour) -> str:
    """The tree as Graphviz dot text (py_trees' own export)."""
    return py_trees.display.dot_tree(root).to_string()


def graph_text(graph: StateGraph, name: str = "") -> str:
    """The state graph, one edge per line, with where each edge comes from."""
    if not graph.has_states:
        return f"{name or 'this tree'} has no state: branches, so no state graph\n"
    lines = [f"states with a branch: {', '.join(s for s in states.STATES if s in graph.states_with_branches)}"]
    for edge in _ordered(graph.edges):
        parts = []
        for kind in (TRANSITION, FORCED):
            nodes = _origin_names(graph, edge, kind)
            if nodes:
                word = "transition" if kind == TRANSITION else "forced by"
                parts.append(f"{word} {', '.join(nodes)}")
        lines.append(f"{edge[0]} -> {edge[1]}   [{'; '.join(parts)}]")
    return "\n".join(lines) + "\n"


def graph_dot(graph: StateGraph, name: str = "states") -> str:
    """The state graph as Graphviz dot text (solid: transition, dashed: forced by a leaf)."""
    out = [f'digraph "{_esc(name)}" {{', "  rankdir=LR;", '  node [shape=box, fontname="Helvetica"];',
           '  edge [fontname="Helvetica", fontsize=10];']
    used = {s for e in graph.edges for s in e} | graph.states_with_branches | {states.INITIAL}
    for s in states.STATES:
        if s not in used:
            continue
        style = "bold" if s in graph.states_with_branches else "dashed"
        extra = ", peripheries=2" if s == states.SUCCESS else ""
        out.append(f'  "{s}" [style={style}{extra}];')
    for edge in _ordered(graph.edges):
        for kind in (TRANSITION, FORCED):
            nodes = _origin_names(graph, edge, kind)
            if not nodes:
                continue
            label = _esc(", ".join(nodes))
            style = "solid" if kind == TRANSITION else "dashed"
            color = "black" if kind == TRANSITION else "firebrick"
            out.append(f'  "{edge[0]}" -> "{edge[1]}" [label="{label}", style={style}, color={color}];')
    out.append("}")
    return "\n".join(out) + "\n"


def render_png(dot_text: str, out: str) -> None:
    """Render dot text to a PNG file with Graphviz's ``dot``."""
    exe = shutil.which("dot")
    if exe is None:
        raise GraphvizMissing("png output needs Graphviz's 'dot' program: install it with "
                              "'apt-get install graphviz', or use --format dot")
    proc = subprocess.run([exe, "-Tpng", "-o", out], input=dot_text.encode(), capture_output=True)
    if proc.returncode != 0:
        why = " ".join(proc.stderr.decode(errors="replace").split()) or f"exit {proc.returncode}"
        raise ConsistNavError(f"dot could not render {out}: {why}")


def _ordered(edges):
    rank = {s: i for i, s in enumerate(states.STATES)}
    return sorted(edges, key=lambda e: (rank.get(e[0], 99), rank.get(e[1], 99)))


def _origin_names(graph: StateGraph, edge, kind: str) -> list[str]:
    names: list[str] = []
    for o in graph.origins.get(edge, []):
        if o.kind == kind and o.node not in names:
            names.append(o.node)
    return names


def _esc(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')
