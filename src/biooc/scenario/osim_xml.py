"""A small XML tree that remembers the line of every element, for located OpenSim errors.

:mod:`xml.etree.ElementTree` keeps no line numbers, so :func:`parse_xml` builds its own tree
with :mod:`xml.parsers.expat` (``CurrentLineNumber`` at each start tag). Comments and
processing instructions are skipped; the document is read with expat's defaults, which do
not fetch external entities.
"""

from __future__ import annotations

import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path

from biooc.errors import ScenarioError

MAX_OSIM_BYTES = 50_000_000
"""Largest .osim file read (bytes); OpenSim's full-body models are a few MB."""


@dataclass
class XmlElement:
    """An element: ``tag``, attributes, stripped text of its own, children and the line
    (1-based) of its start tag."""

    tag: str
    attrib: dict[str, str]
    line: int
    children: list[XmlElement] = field(default_factory=list)
    text: str = ""

    @property
    def name(self) -> str:
        """The ``name`` attribute ('' if absent)."""
        return self.attrib.get("name", "")

    def find(self, tag: str) -> XmlElement | None:
        """The first child called ``tag``, or None."""
        return next((c for c in self.children if c.tag == tag), None)

    def findall(self, tag: str) -> list[XmlElement]:
        """The children called ``tag``."""
        return [c for c in self.children if c.tag == tag]

    def describe(self) -> str:
        """``<Tag name="...">`` for messages."""
        return f'<{self.tag} name="{self.name}">' if self.name else f"<{self.tag}>"


def parse_xml(path: str | Path) -> XmlElement:
    """Parse an XML file into :class:`XmlElement` nodes with line numbers.

    Raises
    ------
    ScenarioError
        If the file cannot be read, is too large, or is not well-formed XML (with the line).
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_OSIM_BYTES:
            msg = f"{size} bytes; at most {MAX_OSIM_BYTES} are read"
            raise ScenarioError(msg, path=str(path))
        data = path.read_bytes()
    except OSError as exc:
        msg = f"cannot read the OpenSim model: {exc.strerror or exc}"
        raise ScenarioError(msg, path=str(path)) from None
    parser = xml.parsers.expat.ParserCreate()
    stack: list[XmlElement] = []
    root: list[XmlElement] = []

    def start(tag: str, attrib: dict[str, str]) -> None:
        el = XmlElement(tag, dict(attrib), parser.CurrentLineNumber)
        if stack:
            stack[-1].children.append(el)
        else:
            root.append(el)
        stack.append(el)

    def end(tag: str) -> None:
        el = stack.pop()
        el.text = el.text.strip()

    def chars(text: str) -> None:
        if stack:
            stack[-1].text += text

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = chars
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as exc:
        msg = f"not well-formed XML: {xml.parsers.expat.ErrorString(exc.code)}"
        raise ScenarioError(msg, path=f"{path}:{exc.lineno}:{exc.offset + 1}") from None
    if not root:
        raise ScenarioError("empty XML document", path=str(path))
    return root[0]
