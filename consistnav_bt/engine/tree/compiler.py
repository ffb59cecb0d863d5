"""The compiler: a YAML tree file (and its subtrees) to a plain ``py_trees.trees.BehaviourTree``.

:func:`compile_file` and :func:`compile_text` read a file in the format of TREE_FORMAT.md
and build the tree out of py_trees' own composites and decorators and the registered
leaves, in phases, as BehaviorTree.CPP separates loading, verifying and instantiating:

1. :mod:`~consistnav_bt.engine.tree.loader`: files, headers, params, ``extends``, subtree
   includes and the scope of every node;
2. :mod:`~consistnav_bt.engine.tree.builder`: one py_trees node per tree node, each built
   by the kind the :class:`~consistnav_bt.engine.tree.registry.Registry` finds for its key
   (a built-in :mod:`~consistnav_bt.engine.tree.forms` form or a leaf type), with the
   state graph's branches and edges;
3. the ``state-graph`` analysis (:mod:`~consistnav_bt.engine.tree.graph`), once the rest
   of the tree is free of errors (a half-built graph would give spurious findings).

The vocabulary every phase shares is :mod:`~consistnav_bt.engine.tree.format`. Nothing of
the compiler stays in the tick path: the result is the tree a user would have built by
hand. Each node carries plain attributes for snapshots and replay, read at no cost while
ticking:

``node.source``     ``(file, line, col)`` where the node is written
``node.node_type``  the leaf type (``"AntiSpin"``) or the keyword (``"sequence"``, ``"state"``, ...)
``node.params``     a leaf's resolved params (a dict)

Every problem of a run, in any phase, is collected as a
:class:`~consistnav_bt.engine.tree.diagnostics.Diagnostic` at the place it is written, and
all of them are raised together as one :class:`~consistnav_bt.engine.tree.diagnostics.TreeError`.

Params and their precedence, weakest first, for each file: the file's ``params:``; the
``params:`` of the ``subtree:`` node including it (resolved in the including file's scope);
``--set`` overrides (``overrides=``) of a name the file defines. An override of a name that
no loaded file defines is ``undefined-ref``, reported against
:data:`~consistnav_bt.engine.tree.diagnostics.COMMAND_LINE`.

>>> ct = compile_text("version: 1\\nname: t\\nroot: {sequence: [Success, Success]}\\n")
>>> [c.name for c in ct.root.children]
['Success', 'Success']
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees

from consistnav_bt.engine.tree.builder import Builder, Ctx
from consistnav_bt.engine.tree.diagnostics import Diagnostics, TreeError
from consistnav_bt.engine.tree.graph import StateGraph, analyse
from consistnav_bt.engine.tree.loader import Loader, in_file_order, read_text
from consistnav_bt.engine.tree.registry import Registry, load_registry


@dataclass
class CompiledTree:
    """A compiled tree and what the compiler learnt about it.

    Attributes:
        tree: the :class:`py_trees.trees.BehaviourTree`.
        root: its root behaviour.
        graph: the :class:`~consistnav_bt.engine.tree.graph.StateGraph`.
        sources: ``{path: text}`` of the root file and every subtree file.
        params: the root file's resolved params.
        name, description: from the root file.
        path: the root file as given.
        diagnostics: warnings (a compiled tree has no errors).
    """

    tree: py_trees.trees.BehaviourTree
    root: py_trees.behaviour.Behaviour
    graph: StateGraph
    sources: dict[str, str]
    params: dict[str, Any]
    name: str
    description: str
    path: str
    diagnostics: list = field(default_factory=list)



def compile_file(path: str | os.PathLike, overrides: dict[str, Any] | None = None,
                 registry: Registry | None = None, *, check_state_graph: bool = True) -> CompiledTree:
    """Compile a tree file; raises :class:`TreeError` with every problem found.

    Args:
        path: the tree file (subtree paths are relative to it).
        overrides: ``--set`` values, ``{param: value}``.
        registry: the leaf types; default :func:`load_registry` ``()``.
        check_state_graph: run the ``state-graph`` analysis (tests of single node forms, and
            tools looking at a fragment of an executive, turn it off).
    """
    path_str = str(path)
    diags = Diagnostics()
    text = read_text(Path(path), path_str, diags, code="file-not-found")
    if text is None:
        raise TreeError(diags)
    return compile_text(text, path=path_str, base_dir=Path(path).parent, overrides=overrides,
                        registry=registry, check_state_graph=check_state_graph, _diags=diags)


def compile_text(text: str, path: str = "<inline>.yaml", base_dir: str | os.PathLike | None = None,
                 overrides: dict[str, Any] | None = None, registry: Registry | None = None,
                 *, check_state_graph: bool = True, _diags: Diagnostics | None = None) -> CompiledTree:
    """Compile a tree given as text (``path`` names it in diagnostics; subtrees are
    relative to ``base_dir``, default the working directory)."""
    registry = registry if registry is not None else load_registry()
    diags = _diags if _diags is not None else Diagnostics()
    compiler = Compiler(registry, dict(overrides or {}), diags)
    compiler.check_state_graph = check_state_graph
    try:
        return compiler.run(text, str(path), Path(base_dir) if base_dir is not None else Path("."))
    except RecursionError:
        diags.add(str(path), 1, 1, "bad-structure", "the tree is nested too deeply to compile")
        raise TreeError(diags) from None



class Compiler:
    """One compile run: the loader, then the builder, then the state-graph analysis."""

    def __init__(self, registry: Registry, overrides: dict[str, Any], diags: Diagnostics):
        self.registry = registry
        self.loader = Loader(overrides, diags)
        self.builder = Builder(registry, self.loader)
        self.diags = diags
        self.check_state_graph = True

    def run(self, text: str, shown: str, base: Path) -> CompiledTree:
        key = (base / Path(shown).name).resolve() if shown else base.resolve()
        root_file = self.loader.load_text(text, shown, key, base)
        built = None
        scope = None
        if root_file.ok:
            scope = self.loader.scope(root_file, {}, {})
            self.loader.stack.append(root_file)
            built = self.builder.node(root_file.root, scope, Ctx())
            self.loader.stack.pop()
        self.loader.check_overrides(root_file)
        self.diags.extend(self.registry.problems)
        if self.check_state_graph and not self.diags.has_errors:
            for f in analyse(self.builder.graph):
                self.diags.add(f.file, f.line, f.col, "state-graph", f.message)
        if self.diags.has_errors or built is None or scope is None:
            if not self.diags.has_errors:  # cannot happen, but never return a half tree
                self.diags.add(shown, 1, 1, "bad-structure", "the tree could not be built")
            raise TreeError(in_file_order(self.diags))
        tree = py_trees.trees.BehaviourTree(root=built.node)
        return CompiledTree(tree=tree, root=built.node, graph=self.builder.graph, sources=dict(self.loader.sources),
                            params=dict(scope.params), name=root_file.name,
                            description=root_file.description, path=shown,
                            diagnostics=list(self.diags))

