"""Positioned YAML: every key and value of a tree file knows the line and column it is written at.

PyYAML's :func:`yaml.compose` gives a node graph whose nodes carry ``start_mark`` (0-based
line and column). :func:`parse` turns it into three small value types, so the compiler can
point at the exact place of a problem:

- :class:`Scalar`: a typed value (``int``, ``float``, ``bool``, ``None``, ``str``; YAML 1.1
  rules, as :func:`yaml.safe_load` reads them) and its position;
- :class:`Seq`: a list of values;
- :class:`Map`: an ordered list of ``(key, value)`` pairs, keys being string :class:`Scalar`.

Positions are 1-based (``line``, ``col``), as the diagnostics print them. A duplicate key
in a mapping is ``bad-structure`` at the second key (YAML says keys are unique; PyYAML would
silently keep the last one). A key that is not a scalar, a recursive alias and a file that is
nested too deeply are ``bad-structure`` too; invalid YAML is ``yaml-syntax`` at the problem's
mark.

>>> doc = parse("root:\\n  - Perceive\\n", "t.yaml", Diagnostics())
>>> doc.get("root").items[0].value, doc.get("root").items[0].line, doc.get("root").items[0].col
('Perceive', 2, 5)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Union

import yaml
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from consistnav_bt.tree.diagnostics import Diagnostics


@dataclass(eq=False)
class Scalar:
    """A scalar value and where it is written."""

    value: Any
    line: int
    col: int

    def plain(self) -> Any:
        return self.value


@dataclass(eq=False)
class Seq:
    """A YAML sequence and where it starts."""

    items: list["Value"]
    line: int
    col: int

    def plain(self) -> list:
        return [v.plain() for v in self.items]


@dataclass(eq=False)
class Map:
    """A YAML mapping: ``(key, value)`` pairs in file order, keys being string scalars."""

    pairs: list[tuple[Scalar, "Value"]]
    line: int
    col: int
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self._index = {k.value: i for i, (k, _) in enumerate(self.pairs)}

    def keys(self) -> list[str]:
        return [k.value for k, _ in self.pairs]

    def __contains__(self, key: str) -> bool:
        return key in self._index

    def __len__(self) -> int:
        return len(self.pairs)

    def get(self, key: str, default: Any = None) -> Any:
        i = self._index.get(key)
        return default if i is None else self.pairs[i][1]

    def key(self, key: str) -> Scalar | None:
        """The key scalar itself (its position is where the key is written)."""
        i = self._index.get(key)
        return None if i is None else self.pairs[i][0]

    def plain(self) -> dict:
        return {k.value: v.plain() for k, v in self.pairs}


Value = Union[Scalar, Seq, Map]

def _scalar_value(node: ScalarNode) -> Any:
    """The typed value of a scalar node, as :func:`yaml.safe_load` would build it."""
    constructor = SafeConstructor()  # fresh: a constructor remembers every node it built
    try:
        return constructor.construct_object(node, deep=True)
    except (yaml.YAMLError, ValueError, TypeError, OverflowError):
        return node.value  # e.g. an out-of-range timestamp: keep the text


def parse(text: str, file: str, diags: Diagnostics) -> Value | None:
    """Parse one YAML document into positioned values; problems go to ``diags``.

    Returns None when the text is not YAML (``yaml-syntax``) or is empty.
    """
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
        problem = exc.problem or exc.context or "invalid YAML"
        if exc.context and exc.problem:
            problem = f"{exc.problem} ({exc.context})"
        diags.add(file, line, col, "yaml-syntax", _one_line(problem))
        return None
    except yaml.YAMLError as exc:  # ReaderError: a character YAML does not allow
        line, col = _position_of(text, getattr(exc, "position", 0))
        reason = getattr(exc, "reason", None) or str(exc)
        diags.add(file, line, col, "yaml-syntax", _one_line(str(reason)))
        return None
    except RecursionError:
        diags.add(file, 1, 1, "bad-structure", "the file is nested too deeply to read")
        return None
    if node is None:
        return None
    try:
        return _convert(node, file, diags, set())
    except RecursionError:
        diags.add(file, 1, 1, "bad-structure", "the file is nested too deeply to read")
        return None


def _convert(node: Node, file: str, diags: Diagnostics, active: set[int]) -> Value:
    line, col = node.start_mark.line + 1, node.start_mark.column + 1
    if isinstance(node, ScalarNode):
        return Scalar(_scalar_value(node), line, col)
    if id(node) in active:
        diags.add(file, line, col, "bad-structure", "a recursive alias (a node that contains itself)")
        return Scalar(None, line, col)
    active.add(id(node))
    try:
        if isinstance(node, SequenceNode):
            return Seq([_convert(n, file, diags, active) for n in node.value], line, col)
        assert isinstance(node, MappingNode)
        pairs: list[tuple[Scalar, Value]] = []
        first: dict[str, Scalar] = {}
        for knode, vnode in node.value:
            kline, kcol = knode.start_mark.line + 1, knode.start_mark.column + 1
            if not isinstance(knode, ScalarNode):
                diags.add(file, kline, kcol, "bad-structure", "a mapping key must be a plain name, "
                          "not a list or a mapping")
                continue
            key = Scalar(str(knode.value), kline, kcol)
            if key.value in first:
                prev = first[key.value]
                diags.add(file, kline, kcol, "bad-structure",
                          f"duplicate key '{key.value}' (first written at line {prev.line}); "
                          f"keys of a mapping must be unique")
                continue
            first[key.value] = key
            pairs.append((key, _convert(vnode, file, diags, active)))
        return Map(pairs, line, col)
    finally:
        active.discard(id(node))


def _position_of(text: str, offset: int) -> tuple[int, int]:
    offset = max(0, min(int(offset or 0), len(text)))
    before = text[:offset]
    line = before.count("\n") + 1
    col = offset - (before.rfind("\n") + 1) + 1
    return line, col


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


def describe(value: Value | None) -> str:
    """A short description of a value's kind, for messages."""
    if value is None:
        return "nothing"
    if isinstance(value, Map):
        return "a mapping"
    if isinstance(value, Seq):
        return "a list"
    v = value.value
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return f"the number {v!r}"
    return f"the string {str(v)!r}"
