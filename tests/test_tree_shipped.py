"""Every shipped tree validates, and every tree file validates against the JSON Schema.

Parametrised over the ``trees/`` glob, so trees added later are covered. Files under a
``subtrees/`` folder are fragments: they are compiled as part of the trees that include them
(and checked against the schema on their own).
"""

from __future__ import annotations

from pathlib import Path

import jsonschema
import pytest
import yaml

from consistnav_bt import paths
from consistnav_bt.engine.tree.schema import build_schema
from consistnav_bt.tree import compile_file, load_registry

TREES = paths.builtin("trees")
ALL = sorted(TREES.rglob("*.yaml"))
ROOTS = [p for p in ALL if "subtrees" not in p.relative_to(TREES).parts]


def _id(p: Path) -> str:
    return str(p.relative_to(TREES))


@pytest.fixture(scope="module")
def registry():
    return load_registry()


@pytest.fixture(scope="module")
def validator(registry):
    schema = build_schema(registry)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_there_are_shipped_trees():
    assert ROOTS, "no tree under trees/"


@pytest.mark.parametrize("path", ROOTS, ids=_id)
def test_shipped_tree_validates(path, registry):
    ct = compile_file(path, registry=registry)
    assert ct.root is not None and ct.name
    assert str(path) in ct.sources


@pytest.mark.parametrize("path", ALL, ids=_id)
def test_tree_file_validates_against_the_json_schema(path, validator):
    doc = yaml.safe_load(path.read_text())
    errors = sorted(validator.iter_errors(doc), key=lambda e: list(e.path))
    assert not errors, "\n".join(f"{list(e.path)}: {e.message[:200]}" for e in errors[:5])


@pytest.mark.parametrize("path", ALL, ids=_id)
def test_tree_file_starts_with_a_comment_saying_what_it_is_for(path):
    first = path.read_text().lstrip().splitlines()[0]
    assert first.startswith("#"), f"{_id(path)} should open with a comment saying what it is for"


def test_schema_rejects_what_the_compiler_rejects(validator):
    bad = [{"version": 2, "name": "t", "root": "Success"},
           {"version": 1, "name": "t", "root": "NoSuchLeaf"},
           {"version": 1, "name": "t", "root": {"Periodic": {"n": "three"}}},
           {"version": 1, "name": "t", "root": {"Periodic": {"m": 1}}},
           {"version": 1, "name": "t", "root": {"sequence": []}},
           {"version": 1, "name": "t", "root": {"state": {"is": "NOWHERE", "children": ["Success"]}}},
           {"version": 1, "name": "t", "extra": 1, "root": "Success"}]
    for doc in bad:
        assert not validator.is_valid(doc), doc
    good = {"version": 1, "name": "t", "params": {"k": 2},
            "root": {"sequence": ["Success", {"Periodic": {"n": "$k"}}, {"transition": "SEARCH"},
                                  {"retry": {"num_failures": 2, "child": "Failure"}}, {"inverter": "Success"}]}}
    assert validator.is_valid(good)
