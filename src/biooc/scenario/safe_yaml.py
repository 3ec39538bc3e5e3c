"""Reading a scenario file as untrusted input: bytes -> checked YAML node tree -> data.

The file is read only up to :data:`~biooc.scenario.limits.MAX_FILE_BYTES`, must be UTF-8 text
(no NUL bytes), is parsed with PyYAML's safe loader, and its node tree is checked before
anything is constructed: only the standard YAML tags (no ``!!python/object``), no recursive
aliases, and at most :data:`~biooc.scenario.limits.MAX_YAML_NODES` nodes with every alias
expanded (an alias bomb is refused in linear time). Duplicate keys are errors. Every failure
is one :class:`~biooc.errors.ScenarioError` naming file:line:col.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from biooc.errors import ScenarioError
from biooc.scenario.limits import MAX_FILE_BYTES, MAX_YAML_NODES

_YAML_TAGS = {
    f"tag:yaml.org,2002:{t}"
    for t in ("str", "int", "float", "bool", "null", "map", "seq", "merge", "timestamp")
}
"""Tags a scenario may use (explicitly or implicitly): plain data, nothing that constructs
objects."""


def read_text(path: Path) -> str:
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
        if len(raw) > MAX_FILE_BYTES:
            msg = (
                f"larger than {MAX_FILE_BYTES // 1000} kB; a scenario is a short YAML "
                "document (the shipped ones are under 10 kB)"
            )
        elif b"\x00" in raw:
            msg = f"binary file (NUL byte at offset {raw.index(0)}), expected YAML text"
        else:
            return raw.decode("utf-8")
    except FileNotFoundError:
        msg = "scenario file not found"
    except IsADirectoryError:
        msg = "is a directory, expected a scenario file"
    except UnicodeDecodeError as exc:
        msg = f"not UTF-8 text ({exc.reason} at byte {exc.start})"
    except OSError as exc:
        msg = f"cannot read scenario file: {exc.strerror or exc}"
    raise ScenarioError(msg, path=str(path))


def one_line(text: str) -> str:
    return " ".join(text.split())


def parse_yaml(path: Path, text: str) -> tuple[Node, dict[str, Any]]:
    """Compose the node tree, check it, and construct the document from it."""
    if len(text) > MAX_FILE_BYTES:
        msg = f"larger than {MAX_FILE_BYTES // 1000} kB; a scenario is a short YAML document"
        raise ScenarioError(msg, path=str(path))
    try:
        # the reader checks the characters as soon as it is created
        loader = yaml.SafeLoader(text)
    except yaml.reader.ReaderError as exc:
        raise _reader_error(path, text, exc) from None
    try:
        root = loader.get_single_node()
        if root is not None:
            _check_tree(path, root)
            _check_duplicate_keys(path, root)
        data = None if root is None else loader.construct_document(root)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        detail = exc.problem or "invalid YAML"
        if exc.context:
            detail += f" ({exc.context})"
        detail = one_line(detail)
        raise ScenarioError(f"YAML syntax error: {detail}", path=where) from None
    except yaml.reader.ReaderError as exc:
        raise _reader_error(path, text, exc) from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"YAML error: {one_line(str(exc))}", path=str(path)) from None
    except RecursionError:
        msg = "the document is nested too deeply to be a scenario"
        raise ScenarioError(msg, path=str(path)) from None
    finally:
        loader.dispose()
    if root is None:
        raise ScenarioError("the file is empty; expected a scenario mapping", path=str(path))
    if not isinstance(data, dict):
        msg = f"the top level must be a mapping of sections, found {type(data).__name__}"
        raise ScenarioError(msg, path=node_where(path, root))
    return root, data


def _reader_error(path: Path, text: str, exc: yaml.reader.ReaderError) -> ScenarioError:
    """A character YAML does not allow (control characters, U+0080-U+009F, ...), located."""
    before = text[: exc.position]
    line, col = before.count("\n") + 1, exc.position - (before.rfind("\n") + 1) + 1
    msg = f"character U+{exc.character:04X} is not allowed in YAML text"
    return ScenarioError(msg, path=f"{path}:{line}:{col}")


def construct_data(root: Node) -> dict[str, Any]:
    loader = yaml.SafeLoader("")
    try:
        return loader.construct_document(root)
    finally:
        loader.dispose()


def node_where(path: Path, node: Node) -> str:
    return f"{path}:{node.start_mark.line + 1}:{node.start_mark.column + 1}"


def mapping_entry(node: Node, key: str) -> tuple[Node, Node] | None:
    """The (key node, value node) pair of ``key`` in a mapping node."""
    if isinstance(node, MappingNode):
        for k, v in node.value:
            if isinstance(k, ScalarNode) and k.value == key:
                return k, v
    return None


def _check_tree(path: Path, root: Node) -> None:
    """Refuse object-constructing tags, recursive aliases and documents that expand (through
    aliases) to more than MAX_YAML_NODES nodes, before anything is constructed.

    The expanded size is counted per distinct node (aliases share nodes), so an alias bomb
    costs time linear in the file, not in its expansion.
    """
    size: dict[int, int] = {}
    active: set[int] = set()

    def walk(node: Node) -> int:
        key = id(node)
        if key in size:
            return size[key]
        if key in active:
            msg = "recursive alias (an anchor used inside itself)"
            raise ScenarioError(msg, path=node_where(path, node))
        if node.tag not in _YAML_TAGS:
            tag = node.tag.replace("tag:yaml.org,2002:", "!!")
            msg = (
                f"tag {tag!r} is not allowed; a scenario is plain YAML data "
                "(mappings, lists, numbers, text)"
            )
            raise ScenarioError(msg, path=node_where(path, node))
        active.add(key)
        n = 1
        if isinstance(node, MappingNode):
            for k, v in node.value:
                n += walk(k) + walk(v)
                if n > MAX_YAML_NODES:
                    break
        elif isinstance(node, SequenceNode):
            for v in node.value:
                n += walk(v)
                if n > MAX_YAML_NODES:
                    break
        active.discard(key)
        if n > MAX_YAML_NODES:
            msg = (
                f"the document expands to more than {MAX_YAML_NODES} YAML nodes "
                "(aliases of aliases: an alias bomb?)"
            )
            raise ScenarioError(msg, path=node_where(path, node))
        size[key] = n
        return n

    walk(root)


def _check_duplicate_keys(path: Path, root: Node) -> None:
    """PyYAML keeps the last of duplicate keys silently; a scenario treats them as errors."""
    seen_nodes: set[int] = set()
    stack: list[Node] = [root]
    while stack:
        node = stack.pop()
        if id(node) in seen_nodes:
            continue
        seen_nodes.add(id(node))
        if isinstance(node, MappingNode):
            keys: dict[str, Node] = {}
            for key, value in node.value:
                if isinstance(key, ScalarNode) and key.value != "<<":
                    if key.value in keys:
                        first = keys[key.value].start_mark.line + 1
                        msg = f"duplicate key {key.value!r} (first on line {first})"
                        raise ScenarioError(msg, path=node_where(path, key))
                    keys[key.value] = key
                stack.append(value)
        elif isinstance(node, SequenceNode):
            stack.extend(node.value)
