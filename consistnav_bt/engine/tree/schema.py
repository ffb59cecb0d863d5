"""A JSON Schema (draft 2020-12) of the tree format, for editors.

``consistnav-bt schema > tree.schema.json`` and point your editor's YAML plugin at it (for
VS Code's YAML extension: ``# yaml-language-server: $schema=tree.schema.json`` at the top of
a tree file). Every registered leaf type appears with its params, their types, ranges,
choices and descriptions, so the editor completes and checks them as you type.

The schema checks shape and types. What it cannot express — ``$name`` references resolving,
subtree files existing, the state graph — is left to ``consistnav-bt validate``. A param may
always be written as a ``$name`` reference, so each param accepts its declared type or such
a string.
"""

from __future__ import annotations

from typing import Any

from consistnav_bt.algo import states
from consistnav_bt.engine.behaviour import Param
from consistnav_bt.engine.tree.controls import CONTROLS
from consistnav_bt.engine.tree.format import COMPOSITE_SETTINGS, DECORATORS, REF, TREE_NAME
from consistnav_bt.engine.tree.registry import Registry

DIALECT = "https://json-schema.org/draft/2020-12/schema"

_REF_STRING = {"type": "string", "pattern": REF.pattern, "description": "a reference to a tree param"}


def param_schema(spec: Param) -> dict[str, Any]:
    """The schema of one param's value: its declared type, or a ``$name`` reference."""
    typed: dict[str, Any]
    if spec.type is float:
        typed = {"type": "number"}
    elif spec.type is int:
        typed = {"type": "integer"}
    elif spec.type is bool:
        typed = {"type": "boolean"}
    elif spec.type is str:
        typed = {"type": "string"}
    elif spec.type is list:
        typed = {"type": "array"}
        if spec.item is not None:
            typed["items"] = {"anyOf": [param_schema(Param(spec.item, None, "")), _REF_STRING]}
    else:
        typed = {}
    if spec.range is not None:
        lo, hi = spec.range
        if spec.type is list:
            if lo is not None:
                typed["minItems"] = int(lo)
            if hi is not None:
                typed["maxItems"] = int(hi)
        elif spec.type in (int, float):
            if lo is not None:
                typed["minimum"] = lo
            if hi is not None:
                typed["maximum"] = hi
    if spec.choices is not None:
        typed["enum"] = list(spec.choices)
    out: dict[str, Any] = {"description": spec.description}
    if not typed:
        return out  # any value
    out["anyOf"] = [typed, _REF_STRING]
    if spec.default is not None:
        out["default"] = spec.default
    return out


def _one_key(key: str, value: dict[str, Any], description: str) -> dict[str, Any]:
    return {"type": "object", "description": description, "properties": {key: value},
            "required": [key], "additionalProperties": False}


def _settings(params: dict[str, Param], extra: dict[str, Any], required: list[str]) -> dict[str, Any]:
    props = {"name": {"type": "string", "description": "the node's name (default: its type)"}}
    props.update({k: param_schema(p) for k, p in params.items()})
    props.update(extra)
    return {"type": "object", "properties": props, "required": required, "additionalProperties": False}


def build_schema(registry: Registry) -> dict[str, Any]:
    """The JSON Schema of a tree file, for the leaf types of ``registry``."""
    leaf_names = registry.names()
    node_forms: list[dict[str, Any]] = [
        {"type": "string", "enum": leaf_names, "description": "a leaf with default params"}]
    for name in leaf_names:
        lt = registry.get(name)
        params = {k: p for k, p in lt.params.items()}
        body = _settings(params, {}, sorted(lt.required))
        node_forms.append(_one_key(name, {"anyOf": [{"type": "null"}, body],
                                          "description": lt.description},
                                   f"{name}: {lt.description}"))
    children = {"type": "array", "items": {"$ref": "#/$defs/node"}, "minItems": 1,
                "description": "the children, in tick order"}
    for kw, params in COMPOSITE_SETTINGS.items():
        control = CONTROLS.get(kw)
        kids = dict(children)
        if control is not None:
            lo, hi = control.children
            kids["minItems"] = lo
            if hi is not None:
                kids["maxItems"] = hi
        about = (f"{kw}: {control.description}" if control is not None
                 else f"{kw} composite (py_trees.composites.{kw.capitalize()})")
        node_forms.append(_one_key(kw, {"anyOf": [kids, _settings(params, {"children": kids},
                                                                  ["children"])]}, about))
    for kw, d in DECORATORS.items():
        cfg = _settings(d.params, {"child": {"$ref": "#/$defs/node"}}, ["child", *sorted(d.required)])
        forms = [cfg] if d.required else [{"$ref": "#/$defs/node"}, cfg]
        node_forms.append(_one_key(kw, {"anyOf": forms}, f"{kw} decorator: {d.description}"))
    state_enum = {"type": "string", "enum": list(states.STATES)}
    state_value = {"anyOf": [state_enum, _REF_STRING]}
    node_forms.append(_one_key("subtree", {"anyOf": [
        {"type": "string", "description": "a name under subtrees:"},
        {"type": "object", "properties": {
            "ref": {"type": "string", "description": "a name under subtrees:"},
            "params": {"type": "object", "description": "overrides of the subtree's params"},
            "name": {"type": "string"}},
         "required": ["ref"], "additionalProperties": False}]},
        "the root of another tree file, with its own params"))
    node_forms.append(_one_key("state", {
        "type": "object", "properties": {
            "is": {**state_value, "description": "the executive state this branch runs in"},
            "name": {"type": "string"}, "children": children},
        "required": ["is", "children"], "additionalProperties": False},
        "runs its children only while the executive state is 'is'"))
    node_forms.append(_one_key("transition", {"anyOf": [state_value, {
        "type": "object", "properties": {
            "to": {**state_value, "description": "the state to enter"},
            "reason": {"type": "string", "description": "logged in /exec/transitions"},
            "name": {"type": "string"}},
        "required": ["to"], "additionalProperties": False}]},
        "sets the executive state; always SUCCESS"))
    scalar = {"type": ["string", "number", "integer", "boolean", "null"]}
    return {
        "$schema": DIALECT,
        "$id": "https://consistnav-bt/tree.schema.json",
        "title": "ConsistNav-BT tree file, version 1",
        "type": "object",
        "properties": {
            "version": {"const": 1, "description": "the format version; only 1"},
            "name": {"type": "string", "pattern": TREE_NAME.pattern, "description": "the tree's name"},
            "description": {"type": "string", "description": "what the tree is for"},
            "extends": {"type": "string", "description": "a variant: the tree file (relative to this "
                        "file) whose params, subtrees and root it takes; its own params and "
                        "subtrees override the base's of the same names"},
            "params": {"type": "object", "description": "tree params, used as $name",
                       "additionalProperties": {"anyOf": [scalar, {"type": "array", "items": scalar}]}},
            "subtrees": {"type": "object", "description": "name -> path relative to this file",
                         "additionalProperties": {"type": "string"}},
            "root": {"$ref": "#/$defs/node"},
        },
        "required": ["version", "name"],
        "anyOf": [{"required": ["root"]}, {"required": ["extends"]}],
        "additionalProperties": False,
        "$defs": {"node": {"anyOf": node_forms}},
    }
