"""The sweep file: validation errors located in the file, the task grid, task keys, and
scenario overrides by field path."""

from __future__ import annotations

from pathlib import Path

import pytest

from biooc.errors import ScenarioError
from biooc.scenario.load import load_scenario
from biooc.sweep.spec import load_sweep
from biooc.sweep.tasks import expand_sweep
from tests.sweep.conftest import REACH, SCENARIOS


def _sweep(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


GOOD = f"""biooc_sweep: 1
name: grid
scenarios: [{REACH}, ../../finger_grasp.yaml]
criteria: [effort, jerk]
nodes: [8, 10]
parameters:
  model.bodies[0].shape.radius: [0.04, 0.05]
  solver.tol: [1.0e-8]
seeds: [0, 5]
"""


def test_grid_is_the_product_and_cells_group_the_seeds(tmp_path):
    (tmp_path / "a" / "b").mkdir(parents=True)
    path = tmp_path / "a" / "b" / "s.yaml"
    path.write_text(GOOD.replace("../../finger_grasp.yaml", str(SCENARIOS / "finger_grasp.yaml")))
    spec = load_sweep(path)
    tasks = expand_sweep(spec)
    assert len(tasks) == 2 * 2 * 2 * 2 * 1 * 2
    cells = {}
    for t in tasks:
        cells.setdefault(t.cell, []).append(t.seed)
    assert len(cells) == 16
    assert all(seeds == [0, 5] for seeds in cells.values())
    assert len({t.key for t in tasks}) == len(tasks)
    assert len({t.filename for t in tasks}) == len(tasks)
    t = tasks[0]
    assert t.scenario_path == str(REACH) and t.criterion == "effort" and t.nodes == 8
    assert dict(t.overrides) == {"model.bodies[0].shape.radius": 0.04, "solver.tol": 1e-8}
    # the key is a function of the inputs: the same task expands to the same key again
    assert [x.key for x in expand_sweep(load_sweep(path))] == [x.key for x in tasks]


def test_scenario_paths_are_relative_to_the_sweep_file(tmp_path):
    sub = tmp_path / "sweeps"
    sub.mkdir()
    (tmp_path / "reach.yaml").write_text(REACH.read_text())
    path = sub / "s.yaml"
    path.write_text("biooc_sweep: 1\nname: rel\nscenarios: [../reach.yaml]\n")
    spec = load_sweep(path)
    assert spec.scenarios[0][0] == str(tmp_path / "reach.yaml")
    assert [t.seed for t in expand_sweep(spec)] == [0]
    assert spec.output_dir() == Path("results/sweeps/rel")


@pytest.mark.parametrize(
    ("old", "new", "where", "message"),
    [
        ("seeds: [0, 5]", "seedz: 3", "9:1: seedz", "unknown key 'seedz'"),
        ("seeds: [0, 5]", "seeds: [1, 1]", "9:12: seeds[1]", "seed 1 is listed twice"),
        ("seeds: [0, 5]", "seeds: 0", "9:1: seeds", "at least 1, got 0"),
        ("nodes: [8, 10]", "nodes: [8, 2]", "5:12: nodes[1]", "at least 4, got 2"),
        (
            "solver.tol: [1.0e-8]",
            "solver..tol: [1]",
            "8:3: parameters['solver..tol']",
            "bad field path",
        ),
        (
            "solver.tol: [1.0e-8]",
            "solver.tol: []",
            "8:3: parameters['solver.tol']",
            "at least one value",
        ),
        ("biooc_sweep: 1", "biooc_sweep: 2", "1:1: biooc_sweep", "Input should be 1"),
        ("../../finger_grasp.yaml", "nowhere.yaml", "3:", "cannot read scenario"),
    ],
)
def test_sweep_file_errors_are_located(tmp_path, old, new, where, message):
    assert GOOD.count(old) == 1
    path = _sweep(tmp_path, GOOD.replace(old, new))
    with pytest.raises(ScenarioError) as exc:
        load_sweep(path)
    text = str(exc.value)
    assert text.startswith(f"{path}:{where}"), text
    assert message in text
    assert "\n" not in text


def test_empty_and_missing_sweep_files(tmp_path):
    with pytest.raises(ScenarioError, match="sweep file not found"):
        load_sweep(tmp_path / "none.yaml")
    with pytest.raises(ScenarioError, match="empty; expected a sweep mapping"):
        load_sweep(_sweep(tmp_path, "\n"))


def test_overrides_set_fields_by_path_before_validation():
    loaded = load_scenario(
        REACH,
        overrides={"model.bodies[hand].payload": 0.5, "solver.tol": 1e-6, "problem.steps": 12},
    )
    assert loaded.spec.model.bodies[2].payload == 0.5
    assert loaded.spec.solver.tol == 1e-6
    assert loaded.spec.problem.steps == 12
    assert loaded.sha256 != load_scenario(REACH).sha256
    # the same fields by index: the same resolved scenario
    by_index = load_scenario(
        REACH, overrides={"model.bodies[2].payload": 0.5, "solver.tol": 1e-6, "problem.steps": 12}
    )
    assert by_index.sha256 == loaded.sha256


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"model.bodies[2].payload": -1.0}, "model.bodies[2].payload: must be >= 0"),
        ({"model.bodies[7].payload": 1.0}, "index 7 out of range, the list has 3 entries"),
        ({"model.bodies[hnd].payload": 1.0}, "no entry named 'hnd'; known names: upper_arm"),
        ({"model.bodys[0].payload": 1.0}, "did you mean 'bodies'?"),
        ({"solver.tol.x": 1.0}, "'x' is a key, but the entry there is a value"),
        ({"problem.stepz": 3}, "unknown key 'stepz'"),
    ],
)
def test_bad_overrides_are_one_line_scenario_errors(overrides, message):
    with pytest.raises(ScenarioError) as exc:
        load_scenario(REACH, overrides=overrides)
    assert str(exc.value).startswith(f"{REACH}:")
    assert message in str(exc.value)


@pytest.mark.parametrize("name", ["throw_seeds", "reach_payload"])
def test_shipped_sweep_files_expand_and_their_scenarios_load(name):
    spec = load_sweep(SCENARIOS / "sweeps" / f"{name}.yaml")
    tasks = expand_sweep(spec)
    assert len(tasks) == {"throw_seeds": 8, "reach_payload": 12}[name]
    first = {}
    for t in tasks:  # one task per cell loads (the overrides validate)
        first.setdefault(t.cell, t)
    for t in first.values():
        loaded = load_scenario(
            t.scenario_path, criterion=t.criterion, overrides=dict(t.overrides) or None
        )
        assert loaded.spec.problem is not None
