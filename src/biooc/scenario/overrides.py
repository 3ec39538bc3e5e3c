"""Set scenario fields by path before validation (``load_scenario(..., overrides=...)``):
``model.bodies[hand].payload`` -> the composed YAML node tree with that value, the nodes along
the path copied, so that a value's validation error points at the entry it replaces."""

from __future__ import annotations

import difflib
import re
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from biooc.errors import ScenarioError
from biooc.scenario.safe_yaml import mapping_entry, node_where

__all__ = ["apply_overrides", "override_parts"]


_OVERRIDE_PART = re.compile(r"\.?([A-Za-z_][A-Za-z0-9_]*)|\[([^\]]+)\]")


def override_parts(field: str) -> list[str | int]:
    """Parts of an override path: ``model.bodies[2].payload`` -> ``["model", "bodies", 2,
    "payload"]``; ``[hand]`` (not an integer) selects the list entry named ``hand``.

    Raises
    ------
    ValueError
        If the path is not keys joined by dots with optional ``[index]`` or ``[name]``.
    """
    parts: list[str | int] = []
    pos = 0
    while pos < len(field):
        m = _OVERRIDE_PART.match(field, pos)
        if m is None or (pos == 0 and field.startswith(".")):
            msg = f"bad field path {field!r} at character {pos + 1}; expected e.g. a.b[2].c"
            raise ValueError(msg)
        key, index = m.groups()
        if key is not None:
            parts.append(key)
        else:
            index = index.strip()
            parts.append(int(index) if index.lstrip("-").isdigit() else index)
        pos = m.end()
    if not parts:
        raise ValueError("empty field path")
    return parts


def apply_overrides(path: Path, root: Node, overrides: dict[str, Any]) -> Node:
    """Set fields of a composed scenario by path (copying the nodes along each path).

    A missing mapping key is added (mappings on the way are created), so a default can be
    overridden; the value then goes through validation like the file's own values, and its
    errors point at the overridden entry (or at its mapping when the key was added).

    Raises
    ------
    ScenarioError
        If a path is malformed, indexes past a list, names an unknown list entry, or runs
        into a scalar.
    """
    for field, value in overrides.items():
        try:
            parts = override_parts(field)
        except ValueError as exc:
            raise ScenarioError(str(exc), path=f"{path}: override {field}") from None
        root = _set_node(path, root, parts, value, field)
    return root


def _value_node(value: Any, mark_node: Node) -> Node:
    node = yaml.compose(yaml.safe_dump(value, default_flow_style=True))
    stack = [node]
    while stack:  # locate the value's errors at the entry it replaces
        n = stack.pop()
        n.start_mark, n.end_mark = mark_node.start_mark, mark_node.end_mark
        if isinstance(n, MappingNode):
            stack.extend(x for kv in n.value for x in kv)
        elif isinstance(n, SequenceNode):
            stack.extend(n.value)
    return node


def _set_node(path: Path, node: Node, parts: list, value: Any, field: str) -> Node:
    part, rest = parts[0], parts[1:]
    where = f"{node_where(path, node)}: override {field}"
    if isinstance(node, MappingNode) and isinstance(part, str):
        pairs = list(node.value)
        for i, (k, v) in enumerate(pairs):
            if isinstance(k, ScalarNode) and k.value == part:
                new = _set_node(path, v, rest, value, field) if rest else _value_node(value, v)
                pairs[i] = (k, new)
                break
        else:
            if rest and not isinstance(rest[0], str):
                keys = ", ".join(k.value for k, _ in pairs if isinstance(k, ScalarNode))
                msg = f"no list {part!r} to index here; keys: {keys}"
                close = difflib.get_close_matches(part, [k.value for k, _ in pairs], n=1)
                msg += f"; did you mean {close[0]!r}?" if close else ""
                raise ScenarioError(msg, path=where)
            key = ScalarNode("tag:yaml.org,2002:str", part, node.start_mark, node.end_mark)
            child = MappingNode("tag:yaml.org,2002:map", [], node.start_mark, node.end_mark)
            new = _set_node(path, child, rest, value, field) if rest else _value_node(value, node)
            pairs.append((key, new))
        return MappingNode(node.tag, pairs, node.start_mark, node.end_mark, node.flow_style)
    if isinstance(node, SequenceNode):
        items = list(node.value)
        if isinstance(part, int):
            if not -len(items) <= part < len(items):
                msg = f"index {part} out of range, the list has {len(items)} entries"
                raise ScenarioError(msg, path=where)
            i = part % len(items)
        else:
            named = {}
            for k, item in enumerate(items):
                entry = mapping_entry(item, "name")
                if entry is not None and isinstance(entry[1], ScalarNode):
                    named.setdefault(entry[1].value, k)
            if part not in named:
                msg = f"no entry named {part!r}; known names: {', '.join(named) or 'none'}"
                raise ScenarioError(msg, path=where)
            i = named[part]
        items[i] = (
            _set_node(path, items[i], rest, value, field)
            if rest
            else (_value_node(value, items[i]))
        )
        return SequenceNode(node.tag, items, node.start_mark, node.end_mark, node.flow_style)
    found = "a mapping" if isinstance(node, MappingNode) else "a value"
    expected = "a key" if isinstance(part, str) else "an index"
    msg = f"{part!r} is {expected}, but the entry there is {found}"
    raise ScenarioError(msg, path=where)
