"""The one positioned YAML reader: trees, suites and scene specs, bounded, every value placed.

Every YAML file a user writes goes through two functions:

- :func:`read_source` reads the file's text, refusing what a reader must never wait on or
  swallow: anything that is not a regular file (a character device such as ``/dev/zero``, a
  FIFO, a directory) is refused *without opening it*; a file over :data:`MAX_BYTES` (1 MB)
  is refused after reading at most that much; text that is not UTF-8 is refused at the
  first bad byte.
- :func:`parse` turns the text into three small positioned value types, so a checker can
  point at the exact place of a problem:

  - :class:`Scalar`: a typed value (``int``, ``float``, ``bool``, ``None``, ``str``; YAML
    1.1 rules, as :func:`yaml.safe_load` reads them) and its position;
  - :class:`Seq`: a list of values;
  - :class:`Map`: an ordered list of ``(key, value)`` pairs, keys being string scalars.

Positions are 1-based (``line``, ``col``), as diagnostics print them. Aliases are
legitimate YAML and are expanded, but the reader counts nodes *while* it expands them: past
:data:`MAX_NODES` nodes (a "billion laughs" alias bomb of a few hundred bytes expands to
hundreds of millions) or :data:`MAX_DEPTH` levels of nesting it stops, with
``FILE:LINE:COL: error[yaml-too-large]: ...`` at the place the bound was passed (the
alias being expanded then, outermost first, or the node itself). A
duplicate key in a mapping is reported at the second key (YAML says keys are unique;
PyYAML would silently keep the last one); a key that is not a scalar and a recursive alias
are reported too; invalid YAML is reported at the problem's mark.

Problems are collected in a :class:`~consistnav_bt.diagnostics.Diagnostics` list, never
raised: the caller checks the values it got, adds its own problems, and reports them all.
Each kind of file keeps its documented error codes through a :class:`Codes`
(:data:`TREE_CODES`, :data:`SUITE_CODES`, :data:`SPEC_CODES`).

>>> diags = Diagnostics()
>>> doc = parse("root:\\n  - Perceive\\n", "t.yaml", diags)
>>> item = doc.get("root").items[0]
>>> item.value, item.line, item.col
('Perceive', 2, 5)
>>> parse("a: &a [x, x]\\nb: &b [*a, *a]\\nc: [*b, *b]\\n", "t.yaml", diags, max_nodes=10) is None
True
>>> print(next(iter(diags)))
t.yaml:2:12: error[yaml-too-large]: the file expands to more than 10 YAML nodes (aliases that multiply?); the limit is 10

This module is the base layer: it imports only the standard library, PyYAML and
:mod:`consistnav_bt.diagnostics`.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import yaml
from yaml.constructor import SafeConstructor
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from consistnav_bt.diagnostics import Diagnostics

#: The largest file read (1 MB): a hand-written tree, suite or spec is a few KB.
MAX_BYTES = 1_000_000

#: The most YAML nodes a file may expand to (aliases counted at every use).
MAX_NODES = 100_000

#: The deepest nesting of lists and mappings (aliases inside aliases counted).
MAX_DEPTH = 100

#: The longest piece of a file a message quotes (at most one line of it).
QUOTE_LIMIT = 60


@dataclass(frozen=True)
class Codes:
    """The error codes a reader reports, so each kind of file keeps its documented codes.

    Attributes:
        missing: the file does not exist, is not a regular file, or cannot be read.
        syntax: the text is not YAML, or not UTF-8.
        structure: a mapping key that is a list or a mapping; a recursive alias.
        duplicate: a key written twice in one mapping.
        too_large: a bound of the reader passed (bytes, nodes, depth).
        syntax_prefix: what a YAML syntax message starts with (``"not valid YAML: "``).
    """

    missing: str = "file-not-found"
    syntax: str = "yaml-syntax"
    structure: str = "bad-structure"
    duplicate: str = "bad-structure"
    too_large: str = "yaml-too-large"
    syntax_prefix: str = ""


TREE_CODES = Codes()
SUITE_CODES = Codes(missing="bad-suite", syntax="bad-suite", structure="bad-suite",
                    duplicate="bad-suite", syntax_prefix="not valid YAML: ")
SPEC_CODES = Codes(missing="no-file", syntax="yaml", structure="bad-type", duplicate="duplicate-key",
                   syntax_prefix="YAML syntax: ")


# -- positioned values -----------------------------------------------------------------------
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


# -- reading a file --------------------------------------------------------------------------
def read_source(path: str | os.PathLike, shown: str, diags: Diagnostics, code: str | None = None,
                *, at: tuple[str, int, int] | None = None, codes: Codes = TREE_CODES,
                what: str = "YAML file") -> str | None:
    """A YAML file's text, or None with the problem in ``diags``.

    Args:
        path: the file to read.
        shown: the file as diagnostics name it.
        diags: where problems go.
        code: the code of a missing, unreadable or non-regular file (default ``codes.missing``).
        at: ``(file, line, col)`` of the reference to this file (a ``subtree:`` path, a
            suite's ``files:`` entry); problems of a file that cannot be opened point there.
        codes: the codes of ``syntax`` (not UTF-8) and ``too_large`` problems.
        what: what the file is, for messages (``"tree file"``).

    A non-regular file is refused from its ``stat`` alone (reading ``/dev/zero`` never ends
    and opening a FIFO waits for a writer); a regular file is read up to
    :data:`MAX_BYTES` + 1 bytes, so a huge one costs no more than the limit.
    """
    code = code or codes.missing
    path = Path(path)

    def refuse(message: str) -> None:
        if at is None:
            diags.add(shown, 0, 0, code, message)
        else:
            diags.add(at[0], at[1], at[2], code, message)

    try:
        st = os.stat(path)
    except FileNotFoundError:
        refuse(f"no such file: {path}")
        return None
    except OSError as exc:
        refuse(f"cannot read {path}: {exc.strerror or exc}")
        return None
    if stat.S_ISDIR(st.st_mode):
        refuse(f"{path} is a directory, not a {what}")
        return None
    if not stat.S_ISREG(st.st_mode):
        refuse(f"{path} is {_kind(st.st_mode)}, not a {what}; only regular files are read")
        return None
    try:
        data = _read_at_most(path, MAX_BYTES + 1)
    except _NotRegular as exc:  # replaced between stat and open
        refuse(f"{path} is {exc.args[0]}, not a {what}; only regular files are read")
        return None
    except OSError as exc:
        refuse(f"cannot read {path}: {exc.strerror or exc}")
        return None
    if len(data) > MAX_BYTES:
        line, col = _byte_position(data, MAX_BYTES)
        diags.add(shown, line, col, codes.too_large,
                  f"the file is larger than the {_size(MAX_BYTES)} limit of a {what} "
                  f"({_size(max(st.st_size, len(data)))}); it is read up to here")
        return None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line, col = _byte_position(data, exc.start)
        diags.add(shown, line, col, codes.syntax,
                  f"the file is not UTF-8 text (byte 0x{data[exc.start]:02x}); save it as UTF-8")
        return None


class _NotRegular(OSError):
    pass


def _read_at_most(path: Path, limit: int) -> bytes:
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise _NotRegular(_kind(mode))
        chunks, total = [], 0
        while total < limit:
            chunk = os.read(fd, min(1 << 16, limit - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


def _kind(mode: int) -> str:
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _size(n: int) -> str:
    if n >= 1_000_000:
        return f"{n / 1_000_000:g} MB" if n % 1_000_000 == 0 else f"{n / 1_000_000:.1f} MB"
    return f"{n / 1000:.1f} KB" if n >= 1000 else f"{n} bytes"


def _byte_position(data: bytes, offset: int) -> tuple[int, int]:
    """1-based (line, column in characters) of byte ``offset`` of UTF-8 ``data``."""
    before = data[:offset]
    start = before.rfind(b"\n") + 1
    col = len(before[start:].decode("utf-8", errors="replace")) + 1
    return before.count(b"\n") + 1, col


def quote(text: Any, limit: int = QUOTE_LIMIT) -> str:
    """``text`` quoted for a message: its first line, at most ``limit`` characters.

    What a user wrote can be a whole file (a subtree path that names a text file reads as
    one long string); a message quotes at most one short line of it and says how much more
    there was.

    >>> quote("chair")
    "'chair'"
    >>> quote("first line of a long text\\nsecond line", limit=10)
    "'first line'... (37 characters)"
    """
    s = str(text)
    first = s.splitlines()[0] if s.splitlines() else s
    cut = first[:limit]
    return repr(cut) if cut == s else f"{cut!r}... ({len(s)} characters)"


def describe(value: Value | None) -> str:
    """A short description of a value's kind, for messages (a string quoted by :func:`quote`)."""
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
    return f"the string {quote(v)}"


# -- parsing ---------------------------------------------------------------------------------
class _Bound(Exception):
    """A bound of the reader was passed at ``(line, col)``."""

    def __init__(self, line: int, col: int, message: str):
        super().__init__(message)
        self.line, self.col, self.message = line, col, message


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader, its composer stopped at ``max_depth`` levels (no RecursionError)."""

    def __init__(self, stream: str, max_depth: int):
        super().__init__(stream)
        self._depth = 0
        self._max_depth = max_depth
        #: ``(id(parent), index) -> (line, col)`` of each alias use (PyYAML keeps only the
        #: anchored node's own position); ``index`` is a list position or ``id(key node)``.
        self.alias_sites: dict[tuple[int, int | None], tuple[int, int]] = {}

    def compose_node(self, parent, index):
        if self.check_event(AliasEvent):
            mark = self.peek_event().start_mark
            node = super().compose_node(parent, index)
            self.alias_sites[_site_key(parent, index)] = (mark.line + 1, mark.column + 1)
            return node
        self._depth += 1
        try:
            if self._depth > self._max_depth:
                mark = self.peek_event().start_mark
                raise _Bound(mark.line + 1, mark.column + 1, _too_deep(self._max_depth))
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _site_key(parent: Any, index: Any) -> tuple[int, int | None]:
    if index is None or isinstance(index, int):
        return (id(parent), index)
    return (id(parent), id(index))


def _too_deep(limit: int) -> str:
    return f"the file nests lists and mappings more than {limit} levels deep; the limit is {limit}"


class PositionedReader:
    """Parses YAML text into positioned values under bounds; :attr:`nodes` counts what it built.

    Args:
        file: the file as diagnostics name it.
        diags: where problems go.
        max_nodes: the most nodes the document may expand to (aliases counted at every use).
        max_depth: the deepest nesting (also after expanding aliases).
        codes: the codes to report problems with.

    :func:`parse` is the usual entry point; the class exposes :attr:`nodes` (how many
    nodes were built before the reader finished or stopped at a bound).
    """

    def __init__(self, file: str, diags: Diagnostics, max_nodes: int = MAX_NODES,
                 max_depth: int = MAX_DEPTH, codes: Codes = TREE_CODES):
        self.file = str(file)
        self.diags = diags
        self.max_nodes = int(max_nodes)
        self.max_depth = int(max_depth)
        self.codes = codes
        self.nodes = 0
        self._scalars: dict[int, Any] = {}   # id(node) -> typed value (aliases share nodes)
        self._active: set[int] = set()       # the mappings and lists being expanded
        self._sites: dict[tuple[int, int | None], tuple[int, int]] = {}
        self._expanding: list[tuple[int, int]] = []   # alias uses being expanded, outermost first

    def read(self, text: str) -> Value | None:
        """The document's positioned value; None if it is empty or could not be read."""
        node = self._compose(text)
        if node is None:
            return None
        try:
            return self._convert(node, 1, None)
        except _Bound as exc:
            self.diags.add(self.file, exc.line, exc.col, self.codes.too_large, exc.message)
        except RecursionError:  # a very small interpreter stack: still a diagnostic
            self.diags.add(self.file, 1, 1, self.codes.too_large, _too_deep(self.max_depth))
        return None

    def _compose(self, text: str) -> Node | None:
        loader = None
        try:
            loader = _BoundedLoader(text, self.max_depth)  # reads the text: may raise ReaderError
            self._sites = loader.alias_sites
            return loader.get_single_node()
        except _Bound as exc:
            self.diags.add(self.file, exc.line, exc.col, self.codes.too_large, exc.message)
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
            problem = exc.problem or exc.context or "invalid YAML"
            if exc.context and exc.problem:
                problem = f"{exc.problem} ({exc.context})"
            self.diags.add(self.file, line, col, self.codes.syntax,
                           self.codes.syntax_prefix + _squash(problem))
        except yaml.YAMLError as exc:  # ReaderError: a character YAML does not allow
            line, col = _position_of(text, getattr(exc, "position", 0))
            reason = getattr(exc, "reason", None) or str(exc)
            self.diags.add(self.file, line, col, self.codes.syntax,
                           self.codes.syntax_prefix + _squash(str(reason)))
        except RecursionError:
            self.diags.add(self.file, 1, 1, self.codes.too_large, _too_deep(self.max_depth))
        finally:
            if loader is not None:
                loader.dispose()
        return None

    def _count(self, node: Node) -> tuple[int, int]:
        line, col = node.start_mark.line + 1, node.start_mark.column + 1
        self.nodes += 1
        if self.nodes > self.max_nodes:
            where = self._expanding[0] if self._expanding else (line, col)
            raise _Bound(*where, f"the file expands to more than {self.max_nodes} YAML nodes "
                                    f"(aliases that multiply?); the limit is {self.max_nodes}")
        return line, col

    def _scalar(self, node: ScalarNode) -> Any:
        key = id(node)
        if key not in self._scalars:
            self._scalars[key] = _scalar_value(node)
        return self._scalars[key]

    def _convert(self, node: Node, depth: int, site: tuple[int, int] | None) -> Value:
        """``node`` as a positioned value; ``site`` is where it is used if it is an alias."""
        if site is not None:
            self._expanding.append(site)
        try:
            return self._convert_node(node, depth)
        finally:
            if site is not None:
                self._expanding.pop()

    def _convert_node(self, node: Node, depth: int) -> Value:
        line, col = self._count(node)
        if isinstance(node, ScalarNode):
            return Scalar(self._scalar(node), line, col)
        if depth > self.max_depth:
            where = self._expanding[0] if self._expanding else (line, col)
            raise _Bound(*where, _too_deep(self.max_depth))
        if id(node) in self._active:
            self.diags.add(self.file, line, col, self.codes.structure,
                           "a recursive alias (a node that contains itself)")
            return Scalar(None, line, col)
        self._active.add(id(node))
        try:
            if isinstance(node, SequenceNode):
                return Seq([self._convert(n, depth + 1, self._sites.get((id(node), i)))
                            for i, n in enumerate(node.value)], line, col)
            assert isinstance(node, MappingNode)
            return Map(self._pairs(node, depth), line, col)
        finally:
            self._active.discard(id(node))

    def _pairs(self, node: MappingNode, depth: int) -> list[tuple[Scalar, Value]]:
        pairs: list[tuple[Scalar, Value]] = []
        first: dict[str, Scalar] = {}
        for knode, vnode in node.value:
            kline, kcol = self._count(knode)
            if not isinstance(knode, ScalarNode):
                self.diags.add(self.file, kline, kcol, self.codes.structure,
                               "a mapping key must be a plain name, not a list or a mapping")
                continue
            key = Scalar(str(knode.value), kline, kcol)
            if key.value in first:
                prev = first[key.value]
                self.diags.add(self.file, kline, kcol, self.codes.duplicate,
                               f"duplicate key {quote(key.value)} (first written at line "
                               f"{prev.line}); keys of a mapping must be unique")
                continue
            first[key.value] = key
            site = self._sites.get((id(node), id(knode)))
            pairs.append((key, self._convert(vnode, depth + 1, site)))
        return pairs


def parse(text: str, file: str, diags: Diagnostics, max_nodes: int = MAX_NODES,
          max_depth: int = MAX_DEPTH, codes: Codes = TREE_CODES) -> Value | None:
    """Parse one YAML document into positioned values; problems go to ``diags``.

    Returns None when the text is empty or is not YAML, or when it passes ``max_nodes``
    nodes or ``max_depth`` levels (``codes.too_large`` at the place the bound was passed).
    """
    return PositionedReader(file, diags, max_nodes, max_depth, codes).read(text)


def _scalar_value(node: ScalarNode) -> Any:
    """The typed value of a scalar node, as :func:`yaml.safe_load` would build it."""
    constructor = SafeConstructor()  # fresh: a constructor remembers every node it built
    try:
        return constructor.construct_object(node, deep=True)
    except (yaml.YAMLError, ValueError, TypeError, OverflowError):
        return node.value  # e.g. an out-of-range timestamp: keep the text


def _position_of(text: str, offset: int) -> tuple[int, int]:
    offset = max(0, min(int(offset or 0), len(text)))
    before = text[:offset]
    line = before.count("\n") + 1
    col = offset - (before.rfind("\n") + 1) + 1
    return line, col


def _squash(message: str) -> str:
    return " ".join(str(message).split())
