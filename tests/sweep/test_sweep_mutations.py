"""Property-based corpus of sweep files (issue 15): the shipped sweeps mutated at random
(keys deleted or renamed, values replaced by other types, odd or huge numbers, booleans)
either load and pass the preflight budget or fail with one located line (ScenarioError or
BudgetError), never another exception, and never by expanding a grid first."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from biooc.errors import BioocError
from biooc.scenario.budget import BudgetError
from biooc.sweep.runner import preflight
from biooc.sweep.spec import load_sweep
from tests.scenario.test_mutations import SETTINGS, _parent, _paths, values

SWEEPS = Path(__file__).resolve().parents[2] / "scenarios" / "sweeps"


def _absolute(doc: dict) -> dict:
    """The sweep with its scenario paths made absolute, so that it can live elsewhere."""
    doc["scenarios"] = [str((SWEEPS / s).resolve()) for s in doc["scenarios"]]
    return doc


DOCUMENTS = {p.stem: _absolute(yaml.safe_load(p.read_text())) for p in SWEEPS.glob("*.yaml")}
HUGE = st.sampled_from([10**8, 10**12, 10**30, 5001, 10**6, True, False, -1, 0])


@st.composite
def mutated_sweeps(draw):
    name = draw(st.sampled_from(sorted(DOCUMENTS)))
    doc = copy.deepcopy(DOCUMENTS[name])
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent, last = _parent(doc, path), path[-1]
        action = draw(st.sampled_from(["delete", "replace", "rename", "huge", "grid"]))
        if action == "delete":
            del parent[last]
        elif action == "replace":
            parent[last] = draw(values)
        elif action == "rename" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=10))] = parent.pop(last)
        elif action == "huge":
            key = draw(st.sampled_from(["seeds", "nodes", "perturbation"]))
            doc[key] = draw(HUGE)
        elif action == "grid":
            doc["parameters"] = {
                "model.bodies[hand].payload": [0.1] * draw(st.sampled_from([1, 300]))
            }
            doc["seeds"] = draw(st.sampled_from([1, 300, 10**9]))
    return name, doc


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("sweep_mutations")


@SETTINGS
@given(case=mutated_sweeps())
def test_mutated_sweep_files_raise_only_located_errors(case, workdir):
    _, doc = case
    path = workdir / "mutated.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True), encoding="utf-8")
    try:
        spec = load_sweep(path)
        preflight(spec)
    except BudgetError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)
        assert "--max-tasks" in str(exc) or "BIOOC_MAX_MEMORY_GB" in str(exc)
    except BioocError as exc:
        assert "\n" not in str(exc)
        assert str(path) in str(exc)
    else:
        assert spec.n_tasks <= 1000
