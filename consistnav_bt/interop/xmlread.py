"""XML read with the line and column of every element and attribute, as leniently as BT.CPP.

BT.CPP parses with tinyxml2, which is more forgiving than an XML parser: an ``&`` that does
not start an entity (``a & b``, ``&foo;``) is kept as the character ``&``, a ``<`` inside
an attribute value is kept too (BT.CPP's own example trees write scripts such as
``code="x < 3 && y"``), and a comment may hold ``--``. :func:`parse` reads text the way tinyxml2 does: before handing it to
:mod:`xml.parsers.expat`, those characters are swapped for private-use characters of the
same length (so every line and column stays where it was) and swapped back in the values.
Anything else that is not well-formed is one :class:`XmlError` at its line and column.

>>> root = parse('<root>\\n  <Sequence name="a & b"/>\\n</root>', "t.xml")
>>> e = root.children[0]
>>> e.tag, e.attrs["name"], e.line, e.col
('Sequence', 'a & b', 2, 3)
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from xml.parsers import expat

_AMP, _LT, _DASH = "\ue000", "\ue001", "\ue002"
_ENTITY = re.compile(r"&(?:amp|lt|gt|quot|apos|#[0-9]+|#x[0-9a-fA-F]+);")
_BACK = str.maketrans({_AMP: "&", _LT: "<"})


#: Bounds: a BT.CPP tree file is a few kilobytes and a dozen levels deep.
MAX_BYTES = 8_000_000
MAX_DEPTH = 256


class XmlError(Exception):
    """Text that is not XML: ``file``, 1-based ``line`` and ``col``, a message and a code
    (``xml-syntax``, or ``xml-too-large`` past :data:`MAX_BYTES` or :data:`MAX_DEPTH`)."""

    def __init__(self, file: str, line: int, col: int, message: str, code: str = "xml-syntax"):
        super().__init__(message)
        self.file, self.line, self.col, self.message, self.code = file, line, col, message, code


@dataclass
class XElem:
    """An element: tag, attributes in order, child elements, where it starts."""

    tag: str
    attrs: dict[str, str]
    file: str
    line: int
    col: int
    children: list["XElem"] = field(default_factory=list)
    attr_at: dict[str, tuple[int, int]] = field(default_factory=dict)

    def where(self, attr: str | None = None) -> tuple[int, int]:
        """``(line, col)`` of the element, or of one of its attributes."""
        if attr is not None and attr in self.attr_at:
            return self.attr_at[attr]
        return self.line, self.col


def lenient(text: str) -> str:
    """``text`` with tinyxml2's tolerated ``&`` and in-attribute ``<`` masked (same length)."""
    out = list(text)
    i, n = 0, len(text)
    while i < n:
        if text.startswith("<!--", i):
            j = text.find("-->", i + 4)
            end = n if j < 0 else j
            for k in range(i + 4, end):  # tinyxml2 allows "--" inside a comment, XML does not
                if out[k] == "-" and (k + 1 == end or out[k + 1] == "-"):
                    out[k] = _DASH
            i = n if j < 0 else j + 3
        elif text.startswith("<![CDATA[", i):
            j = text.find("]]>", i)
            i = n if j < 0 else j + 3
        elif text.startswith("<!DOCTYPE", i):
            # tinyxml2 skips a DOCTYPE without reading its entities: blank it (lines kept),
            # so no entity is ever declared, let alone expanded
            j, depth = i, 0
            while j < n and not (text[j] == ">" and depth == 0):
                depth += {"[": 1, "]": -1}.get(text[j], 0)
                j += 1
            for k in range(i, min(j + 1, n)):
                if out[k] != "\n":
                    out[k] = " "
            i = j + 1
        elif text.startswith("<?", i) or text.startswith("<!", i):
            j = text.find(">", i)
            i = n if j < 0 else j + 1
        elif text[i] == "<":
            j, quote = i + 1, None
            while j < n:
                c = text[j]
                if quote:
                    if c == quote:
                        quote = None
                    elif c == "<":
                        out[j] = _LT
                    elif c == "&" and not _ENTITY.match(text, j):
                        out[j] = _AMP
                elif c in "\"'":
                    quote = c
                elif c == ">":
                    break
                j += 1
            i = j + 1
        else:
            if text[i] == "&" and not _ENTITY.match(text, i):
                out[i] = _AMP
            i += 1
    return "".join(out)


def parse(text: str, file: str) -> XElem:
    """The root element of ``text``; raises :class:`XmlError`."""
    if len(text) > MAX_BYTES:
        raise XmlError(file, 1, 1, f"the file is larger than {MAX_BYTES // 1_000_000} MB; a "
                                   f"BT.CPP tree is a few kilobytes", "xml-too-large")
    masked = lenient(text)
    raw = masked.encode("utf-8")
    starts = _line_starts(raw)
    parser = expat.ParserCreate()
    parser.ordered_attributes = True
    stack: list[XElem] = []
    roots: list[XElem] = []

    def start(tag, attrs):
        pos = parser.CurrentByteIndex
        line, col = _line_col(raw, starts, pos)
        values = {attrs[i]: attrs[i + 1].translate(_BACK) for i in range(0, len(attrs), 2)}
        e = XElem(tag.translate(_BACK), values, file, line, col)
        end = raw.find(b">", pos)
        head = raw[pos:end if end > 0 else len(raw)]
        for name in values:
            m = re.search(rb"[\s]" + re.escape(name.encode()) + rb"\s*=", head)
            if m:
                e.attr_at[name] = _line_col(raw, starts, pos + m.start() + 1)
        (stack[-1].children if stack else roots).append(e)
        stack.append(e)
        if len(stack) > MAX_DEPTH:
            raise XmlError(file, line, col, f"elements nested deeper than {MAX_DEPTH} levels",
                           "xml-too-large")

    def end(_tag):
        stack.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        parser.Parse(raw, True)
    except XmlError:
        raise
    except expat.ExpatError as exc:
        line = exc.lineno
        col = _col_of(raw, starts, line, exc.offset)
        raise XmlError(file, line, col, f"not well-formed XML: {expat.ErrorString(exc.code)}") from None
    if not roots:
        raise XmlError(file, 1, 1, "no XML element in the file")
    return roots[0]


def _line_starts(raw: bytes) -> list[int]:
    starts = [0]
    pos = raw.find(b"\n")
    while pos >= 0:
        starts.append(pos + 1)
        pos = raw.find(b"\n", pos + 1)
    return starts


def _line_col(raw: bytes, starts: list[int], pos: int) -> tuple[int, int]:
    import bisect
    i = bisect.bisect_right(starts, pos) - 1
    col = len(raw[starts[i]:pos].decode("utf-8", "replace")) + 1
    return i + 1, col


def _col_of(raw: bytes, starts: list[int], line: int, offset: int) -> int:
    if 1 <= line <= len(starts):
        seg = raw[starts[line - 1]:starts[line - 1] + offset]
        return len(seg.decode("utf-8", "replace")) + 1
    return offset + 1
