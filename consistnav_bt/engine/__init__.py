"""The behaviour-tree engine: leaves, the blackboard, the episode loop and the tree compiler.

- :mod:`~consistnav_bt.engine.behaviour`   :class:`Leaf` and :class:`Param`: what a leaf declares
  (params, blackboard keys, forced state edges) and how it reads and writes
- :mod:`~consistnav_bt.engine.blackboard`  the key namespaces, every core key's documentation,
  ``reset`` and the transition log
- :mod:`~consistnav_bt.engine.loop`        one episode: tick the tree, step the world, until STOP
  or the budget
- :mod:`~consistnav_bt.engine.tree`        YAML tree files to py_trees trees: format, loader,
  builder, built-in forms, registry, state graph, schema, CLI

Users import the public faces of this layer: :mod:`consistnav_bt.leaves` to write a leaf,
:mod:`consistnav_bt.tree` to compile a tree.
"""
