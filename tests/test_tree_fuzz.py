"""Fuzz: random YAML documents and random mutations of the shipped trees never raise anything
but TreeError, and the CLI never prints a traceback.

The example counts come from the hypothesis profile (tests/conftest.py): ``ci`` runs well over
2000 examples in total, ``dev`` a quick pass.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from consistnav_bt import cli, paths
from consistnav_bt.engine.tree.format import KEYWORDS
from consistnav_bt.tree import TreeError, compile_text, load_registry

TREES = paths.builtin("trees")
SHIPPED = sorted(p for p in TREES.rglob("*.yaml") if "subtrees" not in p.relative_to(TREES).parts)
TEXTS = {p: p.read_text() for p in SHIPPED}
REGISTRY = load_registry()

WORDS = sorted({*KEYWORDS, *REGISTRY.names(), "version", "name", "root", "params", "subtrees",
                "children", "child", "is", "to", "ref", "reason", "memory", "policy", "num_failures",
                "num_success", "duration", "n", "variable_name", "value", "operator", "SEARCH",
                "SUCCESS", "FAILOVER", "VERIFY", "$x", "$$y", "$dwell", "description", "success_on_one"})

scalars = st.one_of(st.none(), st.booleans(), st.integers(-5, 2 ** 70), st.floats(allow_nan=True),
                    st.sampled_from(WORDS), st.text(max_size=8))
keys = st.one_of(st.sampled_from(WORDS), st.text(max_size=6))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=4)), max_leaves=25)
documents = st.fixed_dictionaries(
    {}, optional={"version": st.one_of(st.just(1), scalars), "name": st.one_of(st.just("t"), scalars),
                  "params": values, "subtrees": values, "root": values, "description": scalars})
tokens = st.lists(st.sampled_from(["version: 1\n", "name: t\n", "root:", "\n", "  ", "- ", "[", "]",
                                   "{", "}", ":", ",", "&a ", "*a", "!!python/object ", "'", '"',
                                   "? ", "|", ">", "#", "---\n", "\t", *WORDS]), max_size=40).map("".join)


def _must_be_tree_error(text, **kw):
    try:
        compile_text(text, registry=REGISTRY, **kw)
    except TreeError as exc:
        assert exc.diagnostics, "a TreeError always carries its diagnostics"
        for d in exc.diagnostics:
            assert "\n" not in str(d)


@given(st.one_of(documents.map(lambda d: yaml.safe_dump(d, sort_keys=False)), tokens,
                 st.text(max_size=200)))
def test_random_yaml_documents_raise_only_tree_errors(text):
    _must_be_tree_error(text)


@st.composite
def mutated(draw):
    path = draw(st.sampled_from(SHIPPED))
    lines = TEXTS[path].splitlines(keepends=True)
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "indent", "dedent", "word",
                                   "char", "truncate"]))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "indent":
            lines[i] = draw(st.sampled_from(["  ", "    ", "\t", " "])) + lines[i]
        elif op == "dedent":
            lines[i] = lines[i][min(2, len(lines[i]) - len(lines[i].lstrip(" "))):]
        elif op == "word":
            parts = lines[i].split(" ")
            k = draw(st.integers(0, len(parts) - 1))
            parts[k] = draw(st.one_of(st.sampled_from(WORDS), st.text(max_size=5)))
            lines[i] = " ".join(parts)
        elif op == "char":
            k = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:k] + draw(st.sampled_from(list(":-[]{},'\"&*!|>#$ \t") + ["\x00"])) + lines[i][k:]
        else:
            lines = lines[:i]
    return path, "".join(lines)


@given(mutated())
def test_mutations_of_shipped_trees_raise_only_tree_errors(case):
    path, text = case
    _must_be_tree_error(text, path=str(path), base_dir=path.parent)


@settings(max_examples=max(20, settings().max_examples // 3))
@given(mutated())
def test_cli_never_prints_a_traceback(tmp_path_factory, case):
    path, text = case
    target = tmp_path_factory.mktemp("fuzz") / path.name
    target.write_text(text)
    for sub in TREES.glob("**/*.yaml"):  # subtree paths are relative: keep them resolvable
        if sub.parent != path.parent and sub.is_file() and "subtrees" in sub.parts:
            dest = target.parent / sub.relative_to(path.parent) if sub.is_relative_to(path.parent) else None
            if dest is not None:
                dest.parent.mkdir(parents=True, exist_ok=True)
                dest.write_text(sub.read_text())
    for sib in path.parent.glob("*.yaml"):
        if sib != path:
            (target.parent / sib.name).write_text(TEXTS.get(sib) or sib.read_text())
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["validate", str(target)])
    assert code in (0, 1)
    assert "Traceback" not in err.getvalue() and "internal error" not in err.getvalue()
