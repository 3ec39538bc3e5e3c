"""Load a scenario file: YAML text -> validated :class:`~biooc.scenario.schema.Scenario`.

Every failure is one :class:`~biooc.errors.ScenarioError` whose message is a single line
``<file>:<line>:<col>: <field.path>: <message>``. Line and column come from the YAML node
tree (``yaml.compose``), walked along the pydantic error location.

The file is untrusted input, read and parsed by :mod:`biooc.scenario.safe_yaml` (size
limit, UTF-8 text only, safe loader, no object-constructing tags, no alias bombs).
"""

from __future__ import annotations

import difflib
import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError
from yaml.nodes import MappingNode, Node, ScalarNode

from biooc.errors import ScenarioError
from biooc.scenario.located import located_error
from biooc.scenario.overrides import apply_overrides
from biooc.scenario.safe_yaml import (
    construct_data,
    mapping_entry,
    node_where,
    parse_yaml,
    read_text,
)
from biooc.scenario.schema import Scenario

__all__ = ["LoadedScenario", "apply_overrides", "load_scenario", "resolved_yaml"]

Loc = tuple[str | int, ...]

_VARIANT_NAME = re.compile(r"^[A-Za-z0-9_-]+$")


@dataclass(frozen=True)
class LoadedScenario:
    """A validated scenario and where it came from.

    Attributes
    ----------
    spec
        The resolved scenario: the variant merged in, ``variants`` removed,
        ``applied_variant`` and ``output.file`` filled in.
    path
        The file, as given.
    text
        The YAML text as read.
    variant
        The applied variant, or None.
    resolved_yaml
        ``spec`` dumped to YAML with every default filled in; loading it gives ``spec`` again.
    sha256
        Hex SHA-256 of ``resolved_yaml`` (UTF-8).
    available_variants
        Names of the variants the file defines.
    """

    spec: Scenario
    path: Path
    text: str
    variant: str | None
    resolved_yaml: str
    sha256: str
    available_variants: tuple[str, ...] = ()


def load_scenario(
    path: str | Path,
    variant: str | None = None,
    criterion: str | None = None,
    *,
    overrides: dict[str, Any] | None = None,
    text: str | None = None,
    steps: int | None = None,
) -> LoadedScenario:
    """Read, merge and validate a scenario file.

    Parameters
    ----------
    path
        The YAML file.
    variant
        Name of an entry of the file's ``variants`` to deep-merge into the document before
        validation: mappings merge recursively, any other value (lists included) replaces.
    criterion
        Make this criterion the whole objective (weight and options kept from the file when it
        lists it) after merging the file's ``criterion_overrides`` entry for it, if any.
    overrides
        Field path -> value, set after the variant and before the criterion, then validated
        with the rest (see :func:`apply_overrides`), e.g.
        ``{"model.bodies[hand].payload": 0.5}``.
    text
        The file's YAML text, when it is not read from ``path`` (a sweep worker on another
        machine); ``path`` still names it in messages.
    steps
        N, the number of time steps (``--nodes``, a sweep's ``nodes``): set as
        ``problem.steps`` last, so that the schema checks it like the file's own value and the
        resolved scenario stored with a result says the N it was solved at. A fixed duration
        or a fixed dt of the file is kept.

    Returns
    -------
    LoadedScenario

    Raises
    ------
    ScenarioError
        The file is missing or unreadable, is not valid YAML, its top level is not a mapping,
        the variant is unknown, or the document does not validate. The message is one line
        naming file:line:col and, for validation errors, the field path.
    """
    path = Path(path)
    text = read_text(path) if text is None else text
    root, data = parse_yaml(path, text)
    variants = _variant_nodes(path, root)
    if variant is not None:
        root = _apply_variant(path, root, variants, variant)
        data = construct_data(root)
    if overrides:
        root = apply_overrides(path, root, overrides)
        data = construct_data(root)
    if steps is not None:  # on the node tree, so that an error points at the entry
        root, data = _apply_steps(path, root, data, steps)
    if criterion is not None:  # (its objective lives in data only)
        root, data = _apply_criterion(path, root, criterion)
    if steps is not None:  # N wins over a criterion override's
        data["problem"]["steps"] = steps
    from biooc.scenario.osim import expand_osim_model

    data = expand_osim_model(data, path)  # model: {osim: FILE} -> the explicit model
    try:
        spec = Scenario.model_validate(data)
    except ValidationError as exc:
        error = located_error(path, root, data, exc)
        if steps is not None and "problem.steps" in str(error):
            # the value came from the command line or the sweep, not from the file
            detail = str(error).rsplit("problem.steps: ", 1)[-1]
            error = ScenarioError(f"N = {steps} (--nodes, or a sweep's nodes): {detail}",
                                  path=f"{path}: problem.steps")  # fmt: skip
        raise error from None
    output = spec.output
    if output.file is None:
        output = output.model_copy(update={"file": f"results/{spec.name}.h5"})
    applied = variant if variant is not None else spec.applied_variant
    spec = spec.model_copy(update={"variants": {}, "applied_variant": applied, "output": output})
    resolved = resolved_yaml(spec)
    return LoadedScenario(
        spec=spec,
        path=path,
        text=text,
        variant=variant,
        resolved_yaml=resolved,
        sha256=hashlib.sha256(resolved.encode("utf-8")).hexdigest(),
        available_variants=tuple(variants),
    )


def _apply_steps(path: Path, root: Node, data: Any, steps: int) -> tuple[Node, Any]:
    """``problem.steps`` set to ``steps`` (the scenario must have a ``problem`` section)."""
    if not isinstance(data, dict) or "problem" not in data:
        msg = "the scenario has no 'problem' section, so N (--nodes) has nothing to set"
        raise ScenarioError(msg, path=f"{path}: problem")
    root = apply_overrides(path, root, {"problem.steps": steps})
    return root, construct_data(root)


def resolved_yaml(spec: Scenario) -> str:
    """Dump a scenario to YAML with every default filled in and ``variants`` left out.

    Parameters
    ----------
    spec
        The scenario.

    Returns
    -------
    str
        Block-style YAML, lists of numbers in flow style, keys in schema order.
    """
    data = spec.model_dump(mode="json", exclude={"variants"})
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)


# --------------------------------------------------------------------------- variants


def _variant_nodes(path: Path, root: Node) -> dict[str, Node]:
    """The variants the file defines: name -> override mapping node."""
    entry = mapping_entry(root, "variants")
    if entry is None:
        return {}
    value = entry[1]
    if isinstance(value, ScalarNode) and value.tag.endswith(":null"):
        return {}
    if not isinstance(value, MappingNode):
        msg = "variants: expected a mapping of variant name -> overrides"
        raise ScenarioError(msg, path=node_where(path, value))
    out: dict[str, Node] = {}
    for k, v in value.value:
        if not isinstance(k, ScalarNode) or not _VARIANT_NAME.match(k.value):
            name = k.value if isinstance(k, ScalarNode) else "<non-scalar>"
            msg = (
                f"variants: variant name {name!r} may contain only letters, digits, '_' and "
                "'-' (it becomes part of output file names)"
            )
            raise ScenarioError(msg, path=node_where(path, k))
        if not isinstance(v, MappingNode):
            msg = f"variants.{k.value}: expected a mapping of overrides"
            raise ScenarioError(msg, path=node_where(path, v))
        if mapping_entry(v, "variants") is not None:
            msg = f"variants.{k.value}: a variant cannot override 'variants'"
            raise ScenarioError(msg, path=node_where(path, v))
        out[k.value] = v
    return out


def _apply_variant(path: Path, root: Node, variants: dict[str, Node], variant: str) -> Node:
    if variant not in variants:
        if not variants:
            msg = f"unknown variant {variant!r}; known variants: none defined"
        else:
            msg = f"unknown variant {variant!r}; known variants: {', '.join(sorted(variants))}"
            close = difflib.get_close_matches(variant, list(variants), n=1)
            if close:
                msg += f"; did you mean {close[0]!r}?"
        raise ScenarioError(msg, path=str(path))
    assert isinstance(root, MappingNode)  # parse_yaml checked the top level
    return _merge(root, variants[variant])


def _apply_criterion(path: Path, root: Node, criterion: str) -> tuple[Node, dict[str, Any]]:
    """Merge ``criterion_overrides[criterion]`` and make the criterion the objective, unless
    the override sets ``problem.criteria`` itself (a weighted combination, e.g. (7.7))."""
    entry = mapping_entry(root, "criterion_overrides")
    sets_objective = False
    if entry is not None and isinstance(entry[1], MappingNode):
        override = mapping_entry(entry[1], criterion)
        if override is not None:
            if not isinstance(override[1], MappingNode):
                msg = f"criterion_overrides.{criterion}: expected a mapping of overrides"
                raise ScenarioError(msg, path=node_where(path, override[1]))
            problem_override = mapping_entry(override[1], "problem")
            sets_objective = problem_override is not None and (
                mapping_entry(problem_override[1], "criteria") is not None
            )
            if sets_objective:  # replace the objective, do not merge it with the file's
                base_problem = mapping_entry(root, "problem")
                if base_problem is not None and isinstance(base_problem[1], MappingNode):
                    base_problem[1].value = [
                        kv for kv in base_problem[1].value if kv[0].value != "criteria"
                    ]
            root = _merge(root, override[1])
    data = construct_data(root)
    if sets_objective:
        return root, data
    problem = data.get("problem")
    if not isinstance(problem, dict):
        msg = f"criterion {criterion!r} given, but the scenario has no 'problem' section"
        raise ScenarioError(msg, path=str(path))
    criteria = problem.get("criteria") or {}
    problem["criteria"] = (
        {criterion: criteria.get(criterion, 1.0)}
        if isinstance(criteria, dict)
        else {criterion: 1.0}
    )
    return root, data


def _merge(base: Node, override: Node) -> Node:
    """Deep merge of YAML nodes: mappings merge, anything else is replaced.

    Merging nodes rather than constructed data keeps the override's line numbers for errors.
    """
    if not (isinstance(base, MappingNode) and isinstance(override, MappingNode)):
        return override
    pairs = list(base.value)
    index = {k.value: i for i, (k, _) in enumerate(pairs) if isinstance(k, ScalarNode)}
    for k, v in override.value:
        i = index.get(k.value) if isinstance(k, ScalarNode) else None
        if i is None:
            pairs.append((k, v))
        else:
            pairs[i] = (k, _merge(pairs[i][1], v))
    return MappingNode(base.tag, pairs, base.start_mark, base.end_mark, flow_style=base.flow_style)
