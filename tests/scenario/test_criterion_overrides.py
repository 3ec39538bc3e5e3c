"""Selecting a criterion: the file's criterion_overrides apply, and may set the objective."""

from __future__ import annotations

from pathlib import Path

from biooc.scenario.load import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_criterion_replaces_the_objective_and_applies_its_overrides():
    spec = load_scenario(SCENARIOS / "shelf.yaml", criterion="jerk").spec
    assert set(spec.problem.criteria) == {"jerk"}
    assert spec.problem.dt == 0.03 and spec.problem.dt_range is None


def test_an_override_may_set_a_weighted_objective():
    spec = load_scenario(SCENARIOS / "shelf.yaml", criterion="activation_change").spec
    assert spec.problem.criteria == {"torque_change": 1.0, "activation_change": 100.0}
    assert spec.problem.dt_range == (0.02, 0.04)


def test_steering_joint_reaction_bounds_the_torques():
    spec = load_scenario(SCENARIOS / "steering.yaml", criterion="joint_reaction").spec
    assert set(spec.problem.criteria) == {"joint_reaction"}
    assert spec.problem.actuation == {"shoulder": 20, "elbow": 20, "wrist": 20}


def test_effort_of_every_shipped_muscle_driven_scenario_penalises_the_activations():
    """(7.3) and (7.7) for a muscle-driven arm: with the joint torques alone the muscles'
    co-contraction costs nothing, the optimum is not unique and Ipopt's iterates drift
    (throw's effort: 3000 iterations without convergence)."""
    muscle_driven = []
    for path in sorted(SCENARIOS.glob("*.yaml")):
        spec = load_scenario(path).spec
        if spec.problem is None or not spec.model.muscles:
            continue
        muscle_driven.append(path.stem)
        criteria = load_scenario(path, criterion="effort").spec.problem.criteria
        assert criteria.get("effort", 0) > 0 and criteria.get("activation", 0) > 0, path.name
        # (7.7): the torques' change with the activations' change
        criteria = load_scenario(path, criterion="torque_change").spec.problem.criteria
        assert criteria.get("torque_change", 0) > 0, path.name
        assert criteria.get("activation_change", 0) > 0, path.name
    assert {"throw", "shotput", "shelf", "weight_lift", "arm_lift"} <= set(muscle_driven)
