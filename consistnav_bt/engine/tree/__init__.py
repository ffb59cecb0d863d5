"""The tree engine: YAML tree files compiled to plain py_trees behaviour trees.

The format is TREE_FORMAT.md (documented for users in ``docs/trees.md``). Modules, one
concept each:

- :mod:`~consistnav_bt.engine.tree.source`       YAML read with the line and column of every key and value
                                          (re-exports :mod:`consistnav_bt.yaml_source`)
- :mod:`~consistnav_bt.engine.tree.diagnostics`  :class:`Diagnostic` and :class:`TreeError`, the error codes
- :mod:`~consistnav_bt.engine.tree.format`       the format's vocabulary: keys, keywords, settings
- :mod:`~consistnav_bt.engine.tree.loader`       phase 1: files, headers, params, extends, scopes
- :mod:`~consistnav_bt.engine.tree.builder`      phase 2: nodes and state-graph edges, one lookup per node
- :mod:`~consistnav_bt.engine.tree.forms`        the built-in forms: composites, decorators, subtree, state, transition
- :mod:`~consistnav_bt.engine.tree.controls`     BT.CPP / Nav2 control nodes and the Placeholder leaf
- :mod:`~consistnav_bt.engine.tree.registry`     every kind of node: the forms, py_trees' standard leaves, ``behaviours/`` plugins
- :mod:`~consistnav_bt.engine.tree.builtins`     the leaves ``state:`` and ``transition:`` compile to
- :mod:`~consistnav_bt.engine.tree.compiler`     :func:`compile_file`, :func:`compile_text`: the phases in order
- :mod:`~consistnav_bt.engine.tree.graph`        the state graph and its static analysis
- :mod:`~consistnav_bt.engine.tree.schema`       the JSON Schema of the format, for editors
- :mod:`~consistnav_bt.engine.tree.display`      unicode, dot and png renderings
- :mod:`~consistnav_bt.engine.tree.cli`          ``validate``, ``show``, ``graph``, ``schema``

Typical use::

    from consistnav_bt.tree import compile_file
    ct = compile_file("trees/consistnav.yaml", overrides={"tau_c": 0.2})
    ct.tree.tick()
"""

from consistnav_bt.engine.tree.compiler import CompiledTree, compile_file, compile_text
from consistnav_bt.engine.tree.diagnostics import Diagnostic, TreeError
from consistnav_bt.engine.tree.graph import StateGraph
from consistnav_bt.engine.tree.registry import LeafType, Registry, load_registry

__all__ = ["CompiledTree", "Diagnostic", "LeafType", "Registry", "StateGraph", "TreeError",
           "compile_file", "compile_text", "load_registry"]
