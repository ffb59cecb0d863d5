"""Interoperation with BehaviorTree.CPP v4 and Groot2.

Modules, one concept each:

- :mod:`~consistnav_bt.interop.btcpp_model`   BT.CPP's vocabulary: its built-in node models, type names, port values
- :mod:`~consistnav_bt.interop.xmlwriter`     XML text as BT.CPP (tinyxml2) prints it
- :mod:`~consistnav_bt.interop.btcpp_export`  a compiled tree as a BT.CPP v4 document (``consistnav-bt export``)
- :mod:`~consistnav_bt.interop.xmlread`       XML read with positions, as leniently as BT.CPP reads it
- :mod:`~consistnav_bt.interop.btcpp_files`   the files of an import: documents, includes, node models, leaf maps
- :mod:`~consistnav_bt.interop.btcpp_import`  BT.CPP v3/v4 and Nav2 files as tree YAML (``consistnav-bt import``)
- :mod:`~consistnav_bt.interop.tree_yaml`     tree YAML as the importer writes it
- :mod:`~consistnav_bt.interop.runtime`       the tree as BT.CPP instantiates it: uids, ``WriteTreeToXML``, transitions
- :mod:`~consistnav_bt.interop.btlog`         Groot2's FileLogger2 ``.btlog`` files (``consistnav-bt export-log``)
- :mod:`~consistnav_bt.interop.msgpack`       the MessagePack of BT.CPP's blackboard replies
- :mod:`~consistnav_bt.interop.groot2`        :class:`~consistnav_bt.interop.groot2.Groot2Publisher`, Groot2's live protocol
- :mod:`~consistnav_bt.interop.cli`           ``export``, ``import``, ``export-log``

The user's guide is ``docs/interop.md``.
"""
