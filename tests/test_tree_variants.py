"""Variants are the reordering alone: ``extends:`` takes the full tree, a variant replaces one
subtree, and every leaf keeps the full tree's params (issue 8, item 3).

The first tests compile each shipped variant beside the tree it extends and compare every
leaf; the rest are the ``extends`` form itself, one feature per test, trees written inline.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest

from consistnav_bt.tree import TreeError, compile_file

TREES = Path(__file__).resolve().parents[1] / "trees"

#: variant -> (the tree it extends, the subtree it replaces: its documented difference)
VARIANTS = {
    "variants/consistnav_antispin_first.yaml": ("consistnav.yaml", "guards"),
    "variants/consistnav_search_first.yaml": ("consistnav.yaml", "failover"),
}


def leaves(path: Path, **overrides) -> list[tuple[str, str, str]]:
    """Every leaf of the compiled tree, in tick order: (type, name, params as JSON)."""
    root = compile_file(path, overrides=overrides).root
    out = []
    for node in root.iterate():
        if not node.children and hasattr(node, "params") and node.node_type[:1].isupper():
            out.append((node.node_type, node.name, json.dumps(node.params, sort_keys=True)))
    return out


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_a_variant_has_the_full_trees_leaves_and_params_reordered(variant):
    base, _ = VARIANTS[variant]
    mine, full = leaves(TREES / variant), leaves(TREES / base)
    assert Counter(mine) == Counter(full)        # the same leaves with the same params ...
    assert mine != full                          # ... in another order: the documented difference


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_set_changes_a_variant_as_it_changes_the_full_tree(variant):
    base, _ = VARIANTS[variant]
    mine = leaves(TREES / variant, k_s=7, patience=30)
    full = leaves(TREES / base, k_s=7, patience=30)
    assert Counter(mine) == Counter(full)
    assert any('"k_s": 7' in p for _, _, p in mine) and any('"patience": 30' in p for _, _, p in mine)


def test_the_variants_params_are_the_full_trees():
    full = compile_file(TREES / "consistnav.yaml").params
    for variant in VARIANTS:
        assert compile_file(TREES / variant).params == full


# -- the extends form --------------------------------------------------------------------------

def write(tmp_path: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    return tmp_path


BASE = """\
version: 1
name: base
params: {n: 3, what: base}
subtrees: {inner: inner.yaml}
root:
  sequence:
    name: top
    children:
      - subtree: {ref: inner, params: {count: $n}}
      - Running
"""
INNER = """\
version: 1
name: inner
params: {count: 1}
root:
  retry: {num_failures: $count, child: Success}
"""
OTHER = """\
version: 1
name: other
params: {count: 1}
root:
  repeat: {num_success: $count, child: Success}
"""


def test_extends_inherits_params_subtrees_and_root(tmp_path):
    d = write(tmp_path, {"base.yaml": BASE, "inner.yaml": INNER,
                         "v/variant.yaml": "version: 1\nname: variant\nextends: ../base.yaml\n"})
    ct = compile_file(d / "v" / "variant.yaml")
    assert ct.name == "variant" and ct.params == {"n": 3, "what": "base"}
    assert [c.name for c in ct.root.children] == ["Retry", "Running"]
    assert ct.root.children[0].num_failures == 3
    # nodes point where they are written: the base file
    assert ct.root.source[0].endswith("base.yaml")


def test_extends_params_override_the_bases(tmp_path):
    d = write(tmp_path, {"base.yaml": BASE, "inner.yaml": INNER,
                         "variant.yaml": "version: 1\nname: variant\nextends: base.yaml\n"
                                         "params: {n: 5}\n"})
    assert compile_file(d / "variant.yaml").root.children[0].num_failures == 5


def test_extends_subtrees_replace_the_bases_entry(tmp_path):
    d = write(tmp_path, {"base.yaml": BASE, "inner.yaml": INNER, "other.yaml": OTHER,
                         "variant.yaml": "version: 1\nname: variant\nextends: base.yaml\n"
                                         "subtrees: {inner: other.yaml}\n"})
    first = compile_file(d / "variant.yaml").root.children[0]
    assert type(first).__name__ == "Repeat" and first.num_success == 3


def test_extends_root_replaces_the_bases_root_and_keeps_its_params(tmp_path):
    d = write(tmp_path, {"base.yaml": BASE, "inner.yaml": INNER,
                         "variant.yaml": "version: 1\nname: variant\nextends: base.yaml\n"
                                         "root: {subtree: {ref: inner, params: {count: $n}}}\n"})
    assert compile_file(d / "variant.yaml").root.num_failures == 3


def test_extends_an_unknown_param_is_undefined_ref_at_the_variants_key(tmp_path):
    d = write(tmp_path, {"base.yaml": BASE, "inner.yaml": INNER,
                         "variant.yaml": "version: 1\nname: variant\nextends: base.yaml\n"
                                         "params: {nn: 5}\n"})
    with pytest.raises(TreeError) as e:
        compile_file(d / "variant.yaml")
    assert str(e.value).startswith(f"{d / 'variant.yaml'}:4:10: error[undefined-ref]: param 'nn'")
    assert "did you mean 'n'" in str(e.value)


def test_extends_an_unknown_subtree_is_subtree_not_found(tmp_path):
    d = write(tmp_path, {"base.yaml": BASE, "inner.yaml": INNER, "other.yaml": OTHER,
                         "variant.yaml": "version: 1\nname: variant\nextends: base.yaml\n"
                                         "subtrees: {iner: other.yaml}\n"})
    with pytest.raises(TreeError) as e:
        compile_file(d / "variant.yaml")
    assert "error[subtree-not-found]: subtree 'iner' is not declared by" in str(e.value)
    assert "did you mean 'inner'" in str(e.value)


def test_extends_a_missing_base(tmp_path):
    d = write(tmp_path, {"variant.yaml": "version: 1\nname: variant\nextends: nowhere.yaml\n"})
    with pytest.raises(TreeError) as e:
        compile_file(d / "variant.yaml")
    assert f"{d / 'variant.yaml'}:3:10: error[subtree-not-found]: extends: nowhere.yaml does not exist" \
        in str(e.value)


def test_extends_a_cycle(tmp_path):
    d = write(tmp_path, {"a.yaml": "version: 1\nname: a\nextends: b.yaml\n",
                         "b.yaml": "version: 1\nname: b\nextends: a.yaml\n"})
    with pytest.raises(TreeError) as e:
        compile_file(d / "a.yaml")
    assert "error[subtree-cycle]: trees extend each other" in str(e.value)


def test_extends_a_non_string(tmp_path):
    d = write(tmp_path, {"variant.yaml": "version: 1\nname: variant\nextends: [a, b]\n"})
    with pytest.raises(TreeError) as e:
        compile_file(d / "variant.yaml")
    assert "error[param-type]: extends: expected the path of a tree file" in str(e.value)


def test_without_extends_a_root_is_still_required(tmp_path):
    d = write(tmp_path, {"t.yaml": "version: 1\nname: t\n"})
    with pytest.raises(TreeError) as e:
        compile_file(d / "t.yaml")
    assert "error[missing-key]: the tree has no 'root' node" in str(e.value)
