"""A compiled tree's structure equals what the file says: types, names, order, params."""

from __future__ import annotations

import random

import yaml
from py_trees.common import Status

from consistnav_bt.engine.behaviour import Leaf, Param
from consistnav_bt.tree import compile_text, load_registry


class Gain(Leaf):
    """A test leaf with two params."""

    PARAMS = {"gain": Param(float, 0.5, "a gain"), "label": Param(str, "x", "a label")}

    def update(self):
        return Status.SUCCESS


REG = load_registry(builtin=False, classes=[Gain])

TEXT = """\
version: 1
name: shape
params: {g: 0.25}
root:
  selector:
    name: top
    children:
      - sequence:
          name: first
          children:
            - Gain: {name: a, gain: $g, label: one}
            - Gain: {name: b, gain: 0.75}
            - inverter: {Gain: {name: c}}
      - parallel:
          name: second
          children: [Success, {Gain: {name: d, label: four}}, Running]
      - Gain: {name: e}
"""

TYPES = {"selector": "Selector", "sequence": "Sequence", "parallel": "Parallel", "inverter": "Inverter"}


def expected(node, params):
    """(type, name, leaf params, children) read straight from the YAML."""
    if isinstance(node, str):
        return (node, node, _defaults(node), [])
    (key, value), = node.items()
    if key in TYPES:
        if key == "inverter":
            return (TYPES[key], "Inverter", None, [expected(value, params)])
        kids = value if isinstance(value, list) else value["children"]
        name = key.capitalize() if isinstance(value, list) else value.get("name", key.capitalize())
        return (TYPES[key], name, None, [expected(c, params) for c in kids])
    args = dict(value or {})
    name = args.pop("name", key)
    leaf_params = _defaults(key)
    leaf_params.update({k: params[v[1:]] if isinstance(v, str) and v.startswith("$") else v
                        for k, v in args.items()})
    return (key, name, leaf_params, [])


def _defaults(type_name):
    lt = REG.get(type_name)
    return {k: p.default for k, p in lt.params.items()} if lt.cls is not None else {}


def actual(b):
    params = dict(vars(b.p)) if isinstance(b, Leaf) else ({} if not b.children else None)
    return (type(b).__name__, b.name, params, [actual(c) for c in b.children])


def test_structure_equals_the_file():
    ct = compile_text(TEXT, registry=REG)
    doc = yaml.safe_load(TEXT)
    assert actual(ct.root) == expected(doc["root"], doc["params"])


def test_reordering_children_in_the_file_reorders_the_tree():
    rng = random.Random(7)
    doc = yaml.safe_load(TEXT)
    for _ in range(5):
        kids = doc["root"]["selector"]["children"]
        rng.shuffle(kids)
        rng.shuffle(kids[[i for i, k in enumerate(kids) if "sequence" in k][0]]["sequence"]["children"])
        text = yaml.safe_dump(doc, sort_keys=False)
        ct = compile_text(text, registry=REG)
        assert actual(ct.root) == expected(doc["root"], doc["params"])
        assert [c.name for c in ct.root.children] == [
            next(iter(k.values()))["name"] if isinstance(next(iter(k.values())), dict) else None
            for k in kids]
