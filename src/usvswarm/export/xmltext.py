"""A small XML writer, byte for byte what ``ElementTree.indent(space=" ")`` + ``write`` give.

GPX and KML documents have tens of thousands of identical small elements (track points).
Building and serialising them as ``ElementTree`` objects took about 1 s per file; here the
tree is plain tuples and the repeated elements are formatted in one list comprehension per
column (:class:`Many`), which is what ElementTree would write (held by a property test against
ElementTree itself).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

DECLARATION = "<?xml version='1.0' encoding='UTF-8'?>\n"
INDENT = " "


def escape_text(s: str) -> str:
    """Character data escaping of ElementTree (``&``, ``<``, ``>``)."""
    if "&" in s:
        s = s.replace("&", "&amp;")
    if "<" in s:
        s = s.replace("<", "&lt;")
    if ">" in s:
        s = s.replace(">", "&gt;")
    return s


def escape_attr(s: str) -> str:
    """Attribute escaping of ElementTree (Python 3.11-3.12: also quote, CR, LF, tab)."""
    for a, b in (("&", "&amp;"), ("<", "&lt;"), (">", "&gt;"), ('"', "&quot;"),
                 ("\r", "&#13;"), ("\n", "&#10;"), ("\t", "&#09;")):
        if a in s:
            s = s.replace(a, b)
    return s


@dataclass
class El:
    """An element: tag, attributes (in order), text (leaf) or children."""

    tag: str
    attrs: dict[str, str] = field(default_factory=dict)
    text: str | None = None
    children: list = field(default_factory=list)

    def add(self, tag: str, attrs: dict[str, str] | None = None, text: str | None = None) -> El:
        child = El(tag, dict(attrs or {}), text)
        self.children.append(child)
        return child


@dataclass
class Many:
    """Pre-formatted sibling elements: ``render(level)`` returns each one's text at ``level``."""

    render: Callable[[int], Sequence[str]]


def open_tag(tag: str, attrs: dict[str, str]) -> str:
    return "<" + tag + "".join(f' {k}="{escape_attr(v)}"' for k, v in attrs.items())


def leaf(tag: str, attrs: dict[str, str] | None = None, text: str | None = None) -> str:
    """One element without children, as ElementTree writes it."""
    head = open_tag(tag, attrs or {})
    if not text:
        return head + " />"
    return f"{head}>{escape_text(text)}</{tag}>"


def _render(el: El, level: int, out: list[str]) -> None:
    parts: list = []
    for child in el.children:
        if isinstance(child, Many):
            parts.extend(child.render(level + 1))
        else:
            parts.append(child)
    if not parts:
        out.append(leaf(el.tag, el.attrs, el.text))
        return
    if el.text:
        raise ValueError(f"<{el.tag}>: mixed content (text and children) is not supported")
    out.append(open_tag(el.tag, el.attrs) + ">")
    pad = "\n" + INDENT * (level + 1)
    for part in parts:
        out.append(pad)
        if isinstance(part, str):
            out.append(part)
        else:
            _render(part, level + 1, out)
    out.append("\n" + INDENT * level + f"</{el.tag}>")


def to_bytes(root: El) -> bytes:
    """The document with its XML declaration, UTF-8."""
    out = [DECLARATION]
    _render(root, 0, out)
    return "".join(out).encode("utf-8", "xmlcharrefreplace")
