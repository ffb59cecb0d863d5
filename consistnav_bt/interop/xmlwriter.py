"""XML text as BT.CPP's XML printer (tinyxml2's ``XMLPrinter``) writes it.

BT.CPP serialises a tree (``WriteTreeToXML``, which Groot2's ``T`` reply and the
FileLogger2 header carry) with tinyxml2: four spaces of indent per level, one element per
line, ``<tag/>`` for an empty element, ``<tag>text</tag>`` on one line for an element that
holds only text, attribute values with all five XML entities escaped (``& < > " '``), text
with ``& < >`` escaped, and a final newline. Writing the same way makes our text
byte-comparable with BT.CPP's.

>>> print(render(Element("root", [("BTCPP_format", "4")], [Element("Sequence", [("name", "a&b")])])), end="")
<root BTCPP_format="4">
    <Sequence name="a&amp;b"/>
</root>
"""

from __future__ import annotations

from dataclasses import dataclass, field

_ATTR = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&apos;"})
_TEXT = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;"})


@dataclass
class Element:
    """An element: its tag, attributes in order, children and (for a leaf element) text."""

    tag: str
    attrs: list[tuple[str, str]] = field(default_factory=list)
    children: list["Element"] = field(default_factory=list)
    text: str | None = None
    comment: bool = False     # an XML comment: ``text`` is its content


def comment(text: str) -> Element:
    return Element("", text=text, comment=True)


def render(*roots: Element) -> str:
    """The document holding ``roots`` (comments and one root element), as tinyxml2 prints it."""
    lines: list[str] = []
    for root in roots:
        _emit(root, 0, lines)
    return "\n".join(lines) + "\n"


def _emit(e: Element, depth: int, out: list[str]) -> None:
    pad = "    " * depth
    if e.comment:
        out.append(f"{pad}<!--{e.text}-->")
        return
    head = pad + "<" + e.tag + "".join(f' {k}="{str(v).translate(_ATTR)}"' for k, v in e.attrs)
    if not e.children and e.text is None:
        out.append(head + "/>")
    elif not e.children:
        out.append(f"{head}>{e.text.translate(_TEXT)}</{e.tag}>")
    else:
        out.append(head + ">")
        for c in e.children:
            _emit(c, depth + 1, out)
        out.append(f"{pad}</{e.tag}>")
