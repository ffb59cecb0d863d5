"""Trees, the public API: compile a YAML tree file into a py_trees tree, and load the leaves.

This is the module a user (or a script) imports for trees; the compiler itself is the
engine's (:mod:`consistnav_bt.engine.tree`: format, loader, builder, registry, state graph)::

    from consistnav_bt.tree import compile_file, TreeError
    ct = compile_file("trees/consistnav.yaml", overrides={"tau_c": 0.2})
    ct.tree.tick()                   # a py_trees.trees.BehaviourTree
    ct.graph.edges                   # the state graph
    ct.sources                       # {path: text} of the file and its subtrees

``docs/trees.md`` is the user's guide to the format.
"""

from consistnav_bt.engine.tree import (CompiledTree, Diagnostic, LeafType, Registry, StateGraph,
                                       TreeError, compile_file, compile_text, load_registry)

__all__ = ["CompiledTree", "Diagnostic", "LeafType", "Registry", "StateGraph", "TreeError",
           "compile_file", "compile_text", "load_registry"]
