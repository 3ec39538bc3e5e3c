"""Tests of the scenario loader: error locations, variants, the resolved scenario."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import pytest
import yaml

from biooc.errors import ScenarioError
from biooc.scenario.load import load_scenario

PENDULUM3 = """\
biooc: 1
name: pendulum3
description: Three-body pendulum, Maas (2014) sec. 4.3
model:
  gravity: [0, 0, -9.81]
  bodies:
    - {name: link1, shape: {kind: cylinder, length: 0.3, radius: 0.02}}
    - {name: link2, shape: {kind: cylinder, length: 0.3, radius: 0.02}}
    - {name: link3, shape: {kind: cylinder, length: 0.3, radius: 0.02}}
  joints:
    - {name: pivot, type: revolute, parent: ground, child: link1, point_parent: [0, 0, 0], \
point_child: [0, 0, 0.15], axis: [1, 0, 0]}
    - {name: joint2, type: revolute, parent: link1, child: link2, point_parent: [0, 0, -0.15], \
point_child: [0, 0, 0.15], axis: [1, 0, 0]}
    - {name: joint3, type: revolute, parent: link2, child: link3, point_parent: [0, 0, -0.15], \
point_child: [0, 0, 0.15], axis: [1, 0, 0]}
simulation:
  integrator: variational
  dt: 0.01
  duration: 5.0
  initial:
    angles_deg: {pivot: [30], joint2: [30], joint3: [30]}
variants:
  rk4: {simulation: {integrator: rk4}}
"""

LOCATED = re.compile(r"^(?P<file>.+):(?P<line>\d+):(?P<col>\d+): (?P<rest>.*)$")


def write(tmp_path: Path, text: str, name: str = "scenario.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def located_error(path: Path, variant: str | None = None) -> tuple[int, int, str]:
    """Load ``path`` expecting a one-line located error; return line, column and the rest."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, variant)
    text = str(info.value)
    assert "\n" not in text
    match = LOCATED.match(text)
    assert match, text
    assert match["file"] == str(path)
    return int(match["line"]), int(match["col"]), match["rest"]


def line_of(text: str, fragment: str) -> int:
    """1-based number of the line of ``text`` containing ``fragment``."""
    return next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line)


def column_of(text: str, fragment: str) -> int:
    return text.splitlines()[line_of(text, fragment) - 1].index(fragment) + 1


def test_pendulum3_loads(tmp_path: Path) -> None:
    loaded = load_scenario(write(tmp_path, PENDULUM3))
    spec = loaded.spec
    assert spec.name == "pendulum3"
    assert [j.n_dof for j in spec.model.joints] == [1, 1, 1]
    assert spec.simulation is not None
    assert spec.simulation.n_steps == 500
    assert spec.output.file == "results/pendulum3.h5"
    assert spec.variants == {}
    assert loaded.available_variants == ("rk4",)
    assert loaded.text == PENDULUM3
    assert loaded.variant is None


def test_unknown_key_names_line_column_and_path(tmp_path: Path) -> None:
    text = PENDULUM3.replace("  dt: 0.01\n", "  dt: 0.01\n  dtt: 0.02\n")
    line, col, rest = located_error(write(tmp_path, text))
    assert (line, col) == (line_of(text, "dtt"), 3)
    assert rest.startswith("simulation.dtt: unknown key 'dtt'")
    assert "did you mean 'dt'?" in rest


def test_error_inside_a_flow_list_points_at_the_key(tmp_path: Path) -> None:
    text = PENDULUM3.replace("child: link2, point_parent", "child: link2, pointparent")
    line, col, rest = located_error(write(tmp_path, text))
    assert (line, col) == (line_of(text, "pointparent"), column_of(text, "pointparent"))
    assert rest.startswith("model.joints[1].pointparent:")
    assert "did you mean 'point_parent'?" in rest


def test_error_in_a_shape_has_no_union_tag_in_the_path(tmp_path: Path) -> None:
    text = PENDULUM3.replace(
        "length: 0.3, radius: 0.02}}\n    - {name: link3",
        "length: 0.3, radius: -1}}\n    - {name: link3",
    )
    line, col, rest = located_error(write(tmp_path, text))
    assert (line, col) == (line_of(text, "radius: -1"), column_of(text, "radius: -1"))
    assert rest.startswith("model.bodies[1].shape.radius: ")


def test_unknown_shape_kind_suggests_close_match(tmp_path: Path) -> None:
    text = PENDULUM3.replace(
        "{kind: cylinder, length: 0.3, radius: 0.02}}\n    - {name: link2",
        "{kind: cylnder, length: 0.3, radius: 0.02}}\n    - {name: link2",
        1,
    )
    line, _, rest = located_error(write(tmp_path, text))
    assert line == line_of(text, "cylnder")
    assert rest.startswith("model.bodies[0].shape.kind: ")
    assert "did you mean 'cylinder'?" in rest


def test_unknown_body_suggests_close_match(tmp_path: Path) -> None:
    text = PENDULUM3.replace("parent: link1", "parent: lnk1")
    line, col, rest = located_error(write(tmp_path, text))
    assert (line, col) == (line_of(text, "lnk1"), column_of(text, "parent: lnk1"))
    assert rest.startswith("model.joints[1].parent: unknown body 'lnk1'")
    assert "known bodies: ground, link1, link2, link3" in rest
    assert "did you mean 'link1'?" in rest


def test_missing_key_points_at_the_enclosing_mapping(tmp_path: Path) -> None:
    text = PENDULUM3.replace("  duration: 5.0\n", "")
    line, col, rest = located_error(write(tmp_path, text))
    assert (line, col) == (line_of(text, "integrator:"), 3)
    assert rest.startswith("simulation.duration: missing")


def test_duration_not_multiple_of_dt(tmp_path: Path) -> None:
    text = PENDULUM3.replace("duration: 5.0", "duration: 5.005")
    line, _, rest = located_error(write(tmp_path, text))
    assert line == line_of(text, "duration")
    assert rest.startswith("simulation.duration: ")
    assert "multiple" in rest


def test_cycle_points_at_a_parent(tmp_path: Path) -> None:
    text = PENDULUM3.replace("parent: ground, child: link1", "parent: link3, child: link1")
    line, _, rest = located_error(write(tmp_path, text))
    assert line == line_of(text, "parent: link3")
    assert rest.startswith("model.joints[0].parent: ")
    assert "cycle" in rest


def test_two_parents(tmp_path: Path) -> None:
    text = PENDULUM3.replace("parent: link2, child: link3", "parent: link1, child: link2")
    line, _, rest = located_error(write(tmp_path, text))
    assert line == line_of(text, "name: joint3")
    assert rest.startswith("model.joints[2].child: ")
    assert "'joint2' and 'joint3'" in rest


def test_load_width_wrong(tmp_path: Path) -> None:
    text = PENDULUM3.replace(
        "  initial:", "  loads:\n    - {joint: joint2, torque: [0.1, 0.2]}\n  initial:"
    )
    line, _, rest = located_error(write(tmp_path, text))
    assert line == line_of(text, "torque")
    assert rest.startswith("simulation.loads[0].torque: ")
    assert "1 dof" in rest


def test_several_errors_are_counted(tmp_path: Path) -> None:
    text = PENDULUM3.replace("dt: 0.01", "dt: -1").replace("duration: 5.0", "duration: 0")
    _, _, rest = located_error(write(tmp_path, text))
    assert rest.startswith("simulation.dt: ")
    assert rest.endswith("(and 1 more error)")


def test_yaml_syntax_error_is_one_located_line(tmp_path: Path) -> None:
    text = PENDULUM3.replace("  dt: 0.01", "  dt: [0.01")
    _, _, rest = located_error(write(tmp_path, text))
    assert rest.startswith("YAML syntax error: ")


def test_duplicate_key_is_an_error(tmp_path: Path) -> None:
    text = PENDULUM3.replace("  dt: 0.01\n", "  dt: 0.01\n  dt: 0.02\n")
    line, _, rest = located_error(write(tmp_path, text))
    assert line == line_of(text, "dt: 0.02")
    assert "duplicate key 'dt'" in rest


@pytest.mark.parametrize("text", ["- 1\n- 2\n", "just text\n"])
def test_top_level_must_be_a_mapping(tmp_path: Path, text: str) -> None:
    _, _, rest = located_error(write(tmp_path, text))
    assert "mapping" in rest


def test_unreadable_paths_name_the_file(tmp_path: Path) -> None:
    for path in (tmp_path / "missing.yaml", tmp_path):
        with pytest.raises(ScenarioError, match=re.escape(str(path))):
            load_scenario(path)
    with pytest.raises(ScenarioError, match="empty"):
        load_scenario(write(tmp_path, ""))


def test_variant_is_deep_merged(tmp_path: Path) -> None:
    text = PENDULUM3.replace(
        "  rk4: {simulation: {integrator: rk4}}",
        "  rk4: {simulation: {integrator: rk4}}\n"
        "  fine: {simulation: {dt: 0.001, initial: {angles_deg: {pivot: [10]}}}}",
    )
    path = write(tmp_path, text)
    base = load_scenario(path).spec
    fine = load_scenario(path, "fine")
    sim, base_sim = fine.spec.simulation, base.simulation
    assert sim is not None and base_sim is not None
    assert fine.variant == fine.spec.applied_variant == "fine"
    assert sim.n_steps == 10 * base_sim.n_steps
    assert sim.integrator == base_sim.integrator  # untouched keys survive the merge
    # a list replaces, a mapping merges: pivot replaced, the other joints kept
    assert sim.initial.angles_deg == {"pivot": [10.0], "joint2": [30.0], "joint3": [30.0]}
    assert load_scenario(path, "rk4").spec.simulation.integrator == "rk4"


def test_variant_error_points_into_the_variant(tmp_path: Path) -> None:
    text = PENDULUM3.replace("{integrator: rk4}", "{integrator: rk5}")
    path = write(tmp_path, text)
    load_scenario(path)  # the unused variant is not validated
    line, _, rest = located_error(path, "rk4")
    assert line == line_of(text, "rk5")
    assert rest.startswith("simulation.integrator: ")


def test_unknown_variant_lists_the_known_ones(tmp_path: Path) -> None:
    path = write(tmp_path, PENDULUM3)
    with pytest.raises(ScenarioError, match=r"unknown variant 'rk5'; known variants: rk4"):
        load_scenario(path, "rk5")
    bare = write(tmp_path, PENDULUM3.split("variants:")[0], "bare.yaml")
    with pytest.raises(ScenarioError, match="none defined"):
        load_scenario(bare, "rk4")


@pytest.mark.parametrize("variant", [None, "rk4"])
def test_resolved_yaml_round_trips(tmp_path: Path, variant: str | None) -> None:
    first = load_scenario(write(tmp_path, PENDULUM3), variant)
    data = yaml.safe_load(first.resolved_yaml)
    assert "variants" not in data
    assert data["applied_variant"] == variant
    assert data["output"]["file"] == "results/pendulum3.h5"
    assert data["model"]["formulation"] == "relative"  # defaults are filled in
    again = load_scenario(write(tmp_path, first.resolved_yaml, "resolved.yaml"))
    assert again.spec == first.spec
    assert again.resolved_yaml == first.resolved_yaml
    assert again.sha256 == first.sha256
    assert first.sha256 == hashlib.sha256(first.resolved_yaml.encode()).hexdigest()


def test_sha256_is_stable_and_sees_changes(tmp_path: Path) -> None:
    path = write(tmp_path, PENDULUM3)
    assert load_scenario(path).sha256 == load_scenario(path).sha256
    # formatting does not matter, content does
    reformatted = write(
        tmp_path, PENDULUM3.replace("[0, 0, -9.81]", "[0.0, 0.0, -9.810]"), "b.yaml"
    )
    assert load_scenario(reformatted).sha256 == load_scenario(path).sha256
    changed = write(tmp_path, PENDULUM3.replace("dt: 0.01", "dt: 0.005"), "c.yaml")
    assert load_scenario(changed).sha256 != load_scenario(path).sha256
    assert load_scenario(path, "rk4").sha256 != load_scenario(path).sha256


SHIPPED = Path(__file__).resolve().parents[2] / "scenarios"


def test_steps_is_set_by_the_loader_and_stored_in_the_resolved_scenario() -> None:
    """--nodes / a sweep's nodes: N is problem.steps of the validated, resolved scenario;
    a fixed duration is kept."""
    plain = load_scenario(SHIPPED / "reach.yaml")
    loaded = load_scenario(SHIPPED / "reach.yaml", steps=12)
    assert loaded.spec.problem.steps == 12
    assert yaml.safe_load(loaded.resolved_yaml)["problem"]["steps"] == 12
    assert loaded.spec.problem.duration == plain.spec.problem.duration
    assert loaded.sha256 != plain.sha256


@pytest.mark.parametrize(("steps", "words"), [(3, "must be >= 4 (got 3)"), (10**6, "at most")])
def test_a_bad_n_is_an_error_of_the_schema_naming_where_it_came_from(steps, words) -> None:
    with pytest.raises(ScenarioError) as err:
        load_scenario(SHIPPED / "reach.yaml", steps=steps)
    message = str(err.value)
    assert message.startswith(f"{SHIPPED / 'reach.yaml'}: problem.steps: N = {steps} (--nodes")
    assert words in message and "\n" not in message


def test_n_for_a_scenario_without_a_problem_is_an_error() -> None:
    with pytest.raises(ScenarioError, match="no 'problem' section, so N"):
        load_scenario(SHIPPED / "pendulum3.yaml", steps=12)


def test_steps_and_criterion_together_keep_both() -> None:
    """compare loads each criterion at --nodes: the criterion is the objective and N is set."""
    loaded = load_scenario(SHIPPED / "finger_grasp.yaml", criterion="jerk", steps=8)
    assert loaded.spec.problem.steps == 8
    assert [c for c in loaded.spec.problem.criteria] == ["jerk"]
