"""Property-based tests of the loader: shipped scenarios mutated at random (keys deleted or
renamed, values replaced by other types or odd numbers, lines dropped, bytes inserted) either
load or fail with :class:`ScenarioError`, never with another exception."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from biooc.errors import ScenarioError
from biooc.scenario.load import load_scenario
from tests.conftest import shipped_scenarios

SCENARIOS = {p.stem: p.read_text() for p in shipped_scenarios()}
DOCUMENTS = {name: yaml.safe_load(text) for name, text in SCENARIOS.items()}

SETTINGS = settings(
    max_examples=250,
    deadline=None,
    derandomize=True,  # the same examples on every run of the suite
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e-300, 1e300, 4, 10**9, "ground", "hand", "", "effort"]),
    st.text(max_size=12),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=6,
)


def _paths(node, prefix=()):
    """Every (path to a value) in a document: mapping keys and list indices."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


def _parent(doc, path):
    node = doc
    for part in path[:-1]:
        node = node[part]
    return node


@st.composite
def mutated_documents(draw):
    name = draw(st.sampled_from(sorted(DOCUMENTS)))
    doc = copy.deepcopy(DOCUMENTS[name])
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent, last = _parent(doc, path), path[-1]
        action = draw(st.sampled_from(["delete", "replace", "rename", "wrap", "stringify"]))
        if action == "delete":
            del parent[last]
        elif action == "replace":
            parent[last] = draw(values)
        elif action == "rename" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=10))] = parent.pop(last)
        elif action == "wrap":
            parent[last] = [parent[last]]
        else:
            parent[last] = str(parent[last])
    variant = draw(st.sampled_from([None, *sorted(doc.get("variants") or {})]))
    if isinstance(doc, dict) and not isinstance(doc.get("variants"), dict):
        variant = None
    return doc, variant


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("mutations")


def _load_or_scenario_error(path: Path, variant: str | None = None) -> None:
    try:
        load_scenario(path, variant=variant)
    except ScenarioError as exc:
        assert "\n" not in str(exc)
        assert str(path) in str(exc)


@SETTINGS
@given(case=mutated_documents())
def test_mutated_documents_raise_only_scenario_errors(case, workdir):
    doc, variant = case
    path = workdir / "mutated.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True), encoding="utf-8")
    _load_or_scenario_error(path, variant)


@SETTINGS
@given(
    name=st.sampled_from(sorted(SCENARIOS)),
    where=st.floats(min_value=0, max_value=1),
    drop=st.integers(min_value=0, max_value=3),
    insert=st.binary(max_size=8),
)
def test_mutated_text_raises_only_scenario_errors(name, where, drop, insert, workdir):
    raw = SCENARIOS[name].encode("utf-8")
    at = int(where * len(raw))
    lines = raw[:at].split(b"\n")
    head = b"\n".join(lines[: max(len(lines) - drop, 0)])
    path = workdir / "mutated_text.yaml"
    path.write_bytes(head + insert + raw[at:])
    _load_or_scenario_error(path)
