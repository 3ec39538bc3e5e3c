"""Validation errors of a scenario file located in the YAML text: the first pydantic error as
one :class:`~biooc.errors.ScenarioError` ``<file>:<line>:<col>: <field.path>: <message>``, the
line and column from the YAML node tree walked along the error's location, an unknown key
compared with the known ones ("did you mean"). Used by the scenario loader, the sweep file
and the examples' files.
"""

from __future__ import annotations

import difflib
import types
import typing
from pathlib import Path
from typing import Any

from pydantic import BaseModel, RootModel, Tag, ValidationError
from yaml.nodes import MappingNode, Node, SequenceNode

from biooc.errors import ScenarioError
from biooc.scenario.safe_yaml import (
    mapping_entry,
    node_where,
    one_line,
)
from biooc.scenario.schema import Scenario, field_path

Loc = tuple[str | int, ...]


def located_error(
    path: Path, root: Node, data: Any, exc: ValidationError, schema: type[BaseModel] = Scenario
) -> ScenarioError:
    """One ScenarioError for the first pydantic error, located in the YAML file; ``schema``
    is the top-level model validated (for the keys an unknown key is compared with)."""
    errors = exc.errors(include_url=False)
    err = errors[0]
    ctx = err.get("ctx") or {}
    raw: Loc = tuple(err["loc"])
    if err["type"] == "biooc_field":
        raw = (*raw, *ctx["loc"])
        message = str(ctx["detail"])
    else:
        message = _message(err, raw, schema)
    loc = _strip_tags(data, raw)
    if err["type"] == "union_tag_invalid":
        loc = (*loc, "kind")
    where = node_where(path, find_node(root, loc))
    more = len(errors) - 1
    if more:
        message += f" (and {more} more error{'s' if more > 1 else ''})"
    fpath = field_path(loc) or "<top level>"
    return ScenarioError(one_line(message), path=f"{where}: {fpath}")


def _message(err: Any, raw: Loc, schema: type[BaseModel] = Scenario) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    if kind == "extra_forbidden":
        key = str(raw[-1])
        known = _known_keys(raw[:-1], schema)
        if known is None:
            return f"unknown key {key!r}"
        msg = f"unknown key {key!r}; allowed keys: {', '.join(known)}"
        close = difflib.get_close_matches(key, known, n=1)
        return msg + (f"; did you mean {close[0]!r}?" if close else "")
    if kind == "missing":
        return f"missing required key {raw[-1]!r}" if raw else "missing required key"
    if kind == "union_tag_invalid":
        tag = str(ctx.get("tag"))
        expected = [t.strip("'\" ") for t in str(ctx.get("expected_tags", "")).split(",")]
        msg = f"unknown kind {tag!r}; expected one of: {', '.join(expected)}"
        close = difflib.get_close_matches(tag, expected, n=1)
        return msg + (f"; did you mean {close[0]!r}?" if close else "")
    if kind == "literal_error":
        found = err.get("input")
        return f"{err['msg']}, found {found!r}"
    got = f" (got {_shown(err.get('input'))})" if "input" in err else ""
    for op, key in ((">", "gt"), (">=", "ge"), ("<", "lt"), ("<=", "le")):
        if key in ctx and kind.startswith(("greater_than", "less_than")):
            bound = ctx[key]
            shown = f"{bound:g}" if isinstance(bound, float | int) else str(bound)
            return f"must be {op} {shown}{got}"
    if kind in _EXPECTED:
        return f"expected {_EXPECTED[kind]}{got}"
    if kind == "string_pattern_mismatch":
        return f"may contain only letters, digits, '_' and '-'{got}"
    msg = str(err["msg"])
    return msg if "(got " in msg else msg + got


_EXPECTED = {
    "finite_number": "a finite number",
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "string_type": "text",
    "list_type": "a list",
    "tuple_type": "a list",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
}
"""pydantic error types whose message becomes "expected ... (got ...)"."""


def _shown(value: Any) -> str:
    """A short, one-line rendering of an offending input value."""
    if isinstance(value, dict):
        return f"a mapping with keys {', '.join(map(str, list(value)[:5]))}"[:80]
    if isinstance(value, list | tuple):
        if len(value) > 6:
            return f"a list of {len(value)} items"
        return one_line(repr(list(value)))[:80]
    if isinstance(value, str):
        return repr(value if len(value) <= 60 else value[:57] + "...")
    return one_line(repr(value))[:80]


def _strip_tags(data: Any, loc: Loc) -> Loc:
    """Drop union tags (``cylinder``, ``table``) that pydantic inserts into a location.

    Walking the validated input alongside: a string that is not a key of the current mapping
    (and not the last element, which may name a missing key) is a tag.
    """
    out: list[str | int] = []
    current = data
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(current, dict):
            if part in current:
                current = current[part]
                out.append(part)
            elif not last and isinstance(part, str):
                continue
            else:
                out.append(part)
                current = None
        elif isinstance(current, list | tuple) and isinstance(part, int):
            current = current[part] if 0 <= part < len(current) else None
            out.append(part)
        elif isinstance(part, str) and not last and current is not None:
            continue  # a tag in front of a scalar member
        else:
            out.append(part)
            current = None
    return tuple(out)


def find_node(root: Node, loc: Loc) -> Node:
    """The node at ``loc``, or its nearest existing ancestor.

    When the whole of ``loc`` is found and ends at a mapping entry, the key node is returned:
    that is where the entry starts.
    """
    node = root
    key: Node | None = None
    for part in loc:
        key = None
        if isinstance(node, MappingNode):
            entry = mapping_entry(node, str(part))
            if entry is None:
                return node
            key, node = entry
        elif isinstance(node, SequenceNode) and isinstance(part, int):
            if not 0 <= part < len(node.value):
                return node
            node = node.value[part]
        else:
            return node
    return key if key is not None else node


def _unwrap(tp: Any) -> Any:
    """Strip Annotated and Optional from a type."""
    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) != 1:
                return tp
            tp = args[0]
        else:
            return tp


def _tag_of(member: Any) -> str | None:
    if typing.get_origin(member) is typing.Annotated:
        for meta in typing.get_args(member)[1:]:
            if isinstance(meta, Tag):
                return meta.tag
        member = typing.get_args(member)[0]
    if isinstance(member, type) and issubclass(member, BaseModel) and "kind" in member.model_fields:
        default = member.model_fields["kind"].default
        return default if isinstance(default, str) else None
    return None


def _known_keys(loc: Loc, schema: type[BaseModel] = Scenario) -> list[str] | None:
    """Field names of the schema model at ``loc`` (a raw pydantic location), if found."""
    tp: Any = schema
    for part in loc:
        tp = _unwrap(tp)
        origin = typing.get_origin(tp)
        if isinstance(tp, type) and issubclass(tp, RootModel):
            tp = tp.model_fields["root"].annotation
            tp = _unwrap(tp)
            origin = typing.get_origin(tp)
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            field = tp.model_fields.get(str(part))
            if field is None:
                return None
            tp = field.annotation
        elif origin in (typing.Union, types.UnionType):
            members = [m for m in typing.get_args(tp) if _tag_of(m) == part]
            if not members:
                return None
            tp = members[0]
        elif origin in (list, dict, tuple):
            args = typing.get_args(tp)
            if origin is tuple:
                tp = args[part] if isinstance(part, int) and part < len(args) else args[0]
            else:
                tp = args[-1]
        else:
            return None
    tp = _unwrap(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return list(tp.model_fields)
    return None
