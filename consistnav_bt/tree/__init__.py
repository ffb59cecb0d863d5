"""The tree engine: YAML tree files compiled to plain py_trees behaviour trees.

The format is TREE_FORMAT.md (documented for users in ``docs/trees.md``). Modules, one
concept each:

- :mod:`~consistnav_bt.tree.source`       YAML read with the line and column of every key and value
                                          (re-exports :mod:`consistnav_bt.yaml_source`)
- :mod:`~consistnav_bt.tree.diagnostics`  :class:`Diagnostic` and :class:`TreeError`, the error codes
- :mod:`~consistnav_bt.tree.registry`     leaf types: py_trees' standard leaves and ``behaviours/`` plugins
- :mod:`~consistnav_bt.tree.builtins`     the leaves ``state:`` and ``transition:`` compile to
- :mod:`~consistnav_bt.tree.compiler`     :func:`compile_file`, :func:`compile_text`
- :mod:`~consistnav_bt.tree.graph`        the state graph and its static analysis
- :mod:`~consistnav_bt.tree.schema`       the JSON Schema of the format, for editors
- :mod:`~consistnav_bt.tree.display`      unicode, dot and png renderings
- :mod:`~consistnav_bt.tree.cli`          ``validate``, ``show``, ``graph``, ``schema``

Typical use::

    from consistnav_bt.tree import compile_file
    ct = compile_file("trees/consistnav.yaml", overrides={"tau_c": 0.2})
    ct.tree.tick()
"""

from consistnav_bt.tree.compiler import CompiledTree, compile_file, compile_text
from consistnav_bt.tree.diagnostics import Diagnostic, TreeError
from consistnav_bt.tree.graph import StateGraph
from consistnav_bt.tree.registry import LeafType, Registry, load_registry

__all__ = ["CompiledTree", "Diagnostic", "LeafType", "Registry", "StateGraph", "TreeError",
           "compile_file", "compile_text", "load_registry"]
