"""The files of an import: BT.CPP XML documents with their includes, node models and leaf maps.

:class:`Documents` reads a BT.CPP file the way BT.CPP's ``XMLParser`` loads it: the root
element must be ``<root>``, ``BTCPP_format`` is 3 or 4 (missing: a warning, version 3's names
accepted), every ``<include path>`` is read too (relative to the including file; ``ros_pkg``,
a missing file and a file that includes itself are refused), each file's
``<TreeNodesModel>`` is collected, and every ``<BehaviorTree>`` is registered by its ID (a
second one with the same ID is refused: BT.CPP would silently keep the last). The tree to
run is ``--main``, ``main_tree_to_execute``, or the only tree.

:func:`read_models` reads a ``--model`` file (Nav2 ships ``nav2_tree_nodes.xml``) and
:func:`read_leaf_map` a ``--leaf-map`` file. Problems are collected as diagnostics at their
place, like the rest of the import.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from consistnav_bt.engine.tree.diagnostics import Diagnostic, Diagnostics, TreeError, did_you_mean
from consistnav_bt.engine.tree.registry import Registry, display_path
from consistnav_bt.engine.tree.source import Map, Scalar
from consistnav_bt.engine.tree.source import parse as parse_yaml
from consistnav_bt.interop import btcpp_model as bm
from consistnav_bt.interop.xmlread import XElem, XmlError, parse


@dataclass
class Doc:
    """One read XML file."""

    file: str
    path: Path
    root: XElem
    version: int
    trees: list[tuple[str, XElem]] = field(default_factory=list)


class Documents:
    """The documents of one import, their trees and models (see the module docstring)."""

    def __init__(self, diags: Diagnostics, main: str | None = None):
        self.diags = diags
        self.main_arg = main
        self.docs: list[Doc] = []
        self.loaded: dict[Path, Doc] = {}
        self.trees: dict[str, tuple[Doc, XElem]] = {}
        self.models = bm.ModelSet()

    def _err(self, e: XElem, code: str, message: str, attr: str | None = None, warning=False) -> None:
        line, col = e.where(attr)
        self.diags.add(e.file, line, col, code, message, "warning" if warning else "error")

    def load(self, path: str | os.PathLike) -> Doc | None:
        """Read ``path`` and its includes; the first document, or None."""
        return self._load(Path(path), display_path(path), None, [])

    def _load(self, path: Path, shown: str, at: XElem | None, chain: list[Path]) -> Doc | None:
        key = path.resolve()
        if key in chain:
            names = " -> ".join(display_path(p) for p in chain + [key])
            self._err(at, "include", f"files include each other: {names}", "path")
            return None
        if key in self.loaded:
            return self.loaded[key]
        try:
            text = path.read_bytes().decode("utf-8-sig")
        except FileNotFoundError:
            if at is None:
                self.diags.add(shown, 0, 0, "file-not-found", f"no such file: {path}")
            else:
                self._err(at, "include", f"<include path> names no file: {path}", "path")
            return None
        except (OSError, UnicodeDecodeError) as exc:
            where = (at.file, *at.where("path")) if at is not None else (shown, 0, 0)
            self.diags.add(*where, "file-not-found", f"cannot read {path}: "
                           f"{getattr(exc, 'strerror', None) or 'not UTF-8 text'}")
            return None
        try:
            root = parse(text, shown)
        except XmlError as exc:
            self.diags.add(exc.file, exc.line, exc.col, exc.code, exc.message)
            return None
        if root.tag != "root":
            self._err(root, "btcpp-structure", f"the XML must have a root element called <root>, "
                                               f"not <{root.tag}>")
            return None
        fmt = root.attrs.get("BTCPP_format")
        if fmt is None:
            self._err(root, "btcpp-format", "no BTCPP_format attribute on <root>: read as version 4, "
                                            "with version 3's names accepted; add BTCPP_format=\"4\"",
                      warning=True)
            version = 3
        elif fmt in ("3", "4"):
            version = int(fmt)
        else:
            self._err(root, "btcpp-format", f"BTCPP_format={fmt!r}: this reads versions 3 and 4",
                      "BTCPP_format")
            return None
        doc = Doc(shown, key, root, version)
        self.loaded[key] = doc
        self.docs.append(doc)
        for inc in [c for c in root.children if c.tag == "include"]:
            rel = inc.attrs.get("path")
            if rel is None:
                self._err(inc, "include", "<include> without a path attribute")
                continue
            if "ros_pkg" in inc.attrs:
                self._err(inc, "include", "<include ros_pkg> needs ROS (BT.CPP built without it "
                                          "refuses it too); give a path relative to this file", "ros_pkg")
                continue
            target = Path(rel) if Path(rel).is_absolute() else path.parent / rel
            self._load(target, display_path(target), inc, chain + [key])
        tnms = [c for c in root.children if c.tag == "TreeNodesModel"]
        if len(tnms) > 1:
            self._err(tnms[1], "btcpp-structure", "only one <TreeNodesModel> is allowed in a file")
        for tnm in tnms[:1]:
            for m in _models_of(tnm):
                self.models.add(m)
        bts = [c for c in root.children if c.tag == "BehaviorTree"]
        count = len(root.children)
        for i, bt_elem in enumerate(bts):
            tid = bt_elem.attrs.get("ID")
            if tid is None:
                if count > 1:
                    self._err(bt_elem, "btcpp-structure", "<BehaviorTree> needs an ID when the file "
                                                          "holds more than one element")
                    continue
                tid = f"BehaviorTree_{i}"
            if tid in self.trees:
                other = self.trees[tid][1]
                self._err(bt_elem, "btcpp-structure", f"a second <BehaviorTree ID=\"{tid}\"> (the first is "
                                                      f"at {other.file}:{other.line}); BT.CPP would keep "
                                                      f"only the last one read", "ID")
                continue
            if len(bt_elem.children) != 1:
                self._err(bt_elem, "btcpp-structure", f"<BehaviorTree ID=\"{tid}\"> must have exactly "
                                                      f"one child, not {len(bt_elem.children)}")
            doc.trees.append((tid, bt_elem))
            self.trees[tid] = (doc, bt_elem)
        return doc

    def main(self, first: Doc) -> str | None:
        """The ID of the tree to import (None, reported, when there is none)."""
        if self.main_arg is not None:
            if self.main_arg not in self.trees:
                self.diags.add("<command line>", 0, 0, "main-tree", f"--main {self.main_arg}: no such "
                               f"<BehaviorTree>{did_you_mean(self.main_arg, self.trees)} (trees: "
                               f"{', '.join(self.trees) or 'none'})")
                return None
            return self.main_arg
        name = first.root.attrs.get("main_tree_to_execute")
        if name is not None:
            if name not in self.trees:
                self._err(first.root, "main-tree", f"main_tree_to_execute=\"{name}\" names no "
                          f"<BehaviorTree>{did_you_mean(name, self.trees)} (trees: "
                          f"{', '.join(self.trees) or 'none'})", "main_tree_to_execute")
                return None
            return name
        if len(self.trees) == 1:
            return next(iter(self.trees))
        if not self.trees:
            self._err(first.root, "main-tree", "no <BehaviorTree> in this file or its includes (a file "
                                               "of node models only? give it with --model)")
            return None
        self._err(first.root, "main-tree", f"{len(self.trees)} trees ({', '.join(self.trees) or 'none'}) "
                                           f"and no main_tree_to_execute on <root>: BT.CPP cannot tell "
                                           f"which to run; add main_tree_to_execute=\"ID\" (or pass --main ID)")
        return None

def read_leaf_map(path: str | os.PathLike, registry: Registry) -> dict[str, dict]:
    """A ``--leaf-map`` file: ``BTCPP_TYPE: OurLeaf`` or ``BTCPP_TYPE: {leaf, params, ports}``."""
    shown = display_path(path)
    diags = Diagnostics()
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise TreeError([Diagnostic(shown, 0, 0, "leaf-map", f"cannot read the leaf map: "
                                                             f"{exc.strerror or exc}")]) from None
    doc = parse_yaml(text, shown, diags)
    out: dict[str, dict] = {}
    if diags.has_errors:
        raise TreeError(list(diags))
    if not isinstance(doc, Map):
        raise TreeError([Diagnostic(shown, 1, 1, "leaf-map", "a leaf map is a mapping of BT.CPP "
                                                             "node type -> our leaf type")])
    for k, v in doc.pairs:
        entry = {"leaf": None, "params": {}, "ports": {}, "at": (shown, k.line, k.col)}
        if isinstance(v, Scalar) and isinstance(v.value, str):
            entry["leaf"], at = v.value, v
        elif isinstance(v, Map) and isinstance(v.get("leaf"), Scalar):
            extra = [kk for kk, _ in v.pairs if kk.value not in ("leaf", "params", "ports")]
            for kk in extra:
                diags.add(shown, kk.line, kk.col, "leaf-map",
                          f"{k.value}: unknown key '{kk.value}'; an entry takes leaf, params, ports")
            at = v.get("leaf")
            entry["leaf"] = at.value
            for part in ("params", "ports"):
                sub = v.get(part)
                if isinstance(sub, Map):
                    entry[part] = {kk.value: vv.plain() for kk, vv in sub.pairs}
                elif sub is not None:
                    diags.add(shown, sub.line, sub.col, "leaf-map", f"{k.value}.{part} is a mapping")
        else:
            diags.add(shown, v.line if v is not None else k.line, v.col if v is not None else k.col,
                      "leaf-map", f"{k.value}: expected our leaf type, or {{leaf: Type, params: "
                                  f"{{...}}, ports: {{btcpp_port: our_param}}}}")
            continue
        lt = registry.get(entry["leaf"])
        if lt is None:
            diags.add(shown, at.line, at.col, "leaf-map", f"{k.value}: no leaf named "
                      f"'{entry['leaf']}'{did_you_mean(str(entry['leaf']), registry.names())}")
            continue
        for pname in list(entry["params"]) + [p for p in entry["ports"].values() if p is not None]:
            if pname not in lt.params:
                diags.add(shown, at.line, at.col, "leaf-map", f"{k.value}: {lt.name} has no param "
                          f"'{pname}'{did_you_mean(str(pname), lt.params)}")
        out[str(k.value)] = entry
    if diags.has_errors:
        raise TreeError(list(diags))
    return out


def read_models(path: str | os.PathLike) -> list[bm.Model]:
    """The node models of a ``--model`` XML file (a ``<TreeNodesModel>``, as Nav2 ships one)."""
    shown = display_path(path)
    try:
        root = parse(Path(path).read_text(encoding="utf-8-sig"), shown)
    except OSError as exc:
        raise TreeError([Diagnostic(shown, 0, 0, "file-not-found", f"cannot read the model file: "
                                                                   f"{exc.strerror or exc}")]) from None
    except XmlError as exc:
        raise TreeError([Diagnostic(exc.file, exc.line, exc.col, exc.code, exc.message)]) from None
    return [m for tnm in _iter(root, "TreeNodesModel") for m in _models_of(tnm)]


def _iter(e: XElem, tag: str):
    if e.tag == tag:
        yield e
    for c in e.children:
        yield from _iter(c, tag)


def _models_of(tnm: XElem) -> list[bm.Model]:
    out = []
    for m in tnm.children:
        if m.tag not in bm.KINDS or "ID" not in m.attrs:
            continue
        ports = []
        for p in m.children:
            direction = {"input_port": "input", "output_port": "output", "inout_port": "inout",
                         "bidirectional_port": "inout"}.get(p.tag)
            if direction and "name" in p.attrs:
                ports.append(bm.Port(p.attrs["name"], direction, p.attrs.get("type"), p.attrs.get("default")))
        out.append(bm.Model(m.attrs["ID"], m.tag, tuple(ports), origin=f"{m.file}:{m.line}"))
    return out


#: BT.CPP 3 names that version 4 renamed.
V3_ALIASES = {"SequenceStar": "SequenceWithMemory", "RetryUntilSuccesful": "RetryUntilSuccessful",
              "SubTreePlus": "SubTree"}
