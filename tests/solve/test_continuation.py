"""``solver.continuation: activation_dynamics``: each start solves the problem without the
activation dynamics first and the problem with them from that optimum (issue 17; arm26_reach's
variant activation_dynamics is solved so)."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from biooc.errors import ScenarioError
from biooc.pipeline import Pipeline, without_activation_dynamics
from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.transcription.problem import Criterion
from tests.optimum import assert_first_order_conditions

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
CONTINUATION = {"solver.continuation": "activation_dynamics"}


def test_without_the_dynamics_excitation_criteria_act_on_the_activations():
    spec = load_scenario(SCENARIOS / "arm_lift.yaml", variant="activation_dynamics").spec
    problem = build_problem(spec.with_steps(4)).problem
    criteria = [Criterion("excitation", 1.0), Criterion("activation", 2.0),
                Criterion("excitation_change", 3.0), Criterion("effort", 0.5)]  # fmt: skip
    relaxed = without_activation_dynamics(dataclasses.replace(problem, criteria=criteria))
    assert problem.has_activation_dynamics and not relaxed.has_activation_dynamics
    assert {c.name: c.weight for c in relaxed.criteria} == {
        "activation": 3.0, "activation_change": 3.0, "effort": 0.5
    }  # fmt: skip


def test_continuation_without_activation_dynamics_is_refused():
    with pytest.raises(ScenarioError) as err:
        load_scenario(SCENARIOS / "arm_lift.yaml", overrides=CONTINUATION)
    msg = str(err.value)
    assert "\n" not in msg
    assert "arm_lift.yaml" in msg and "solver.continuation" in msg
    assert "needs model.activation_dynamics" in msg


def test_a_continuation_solves_twice_and_ends_at_an_optimum_of_the_dynamics():
    """arm_lift with activation dynamics at N = 10 over its T = 0.52 s: the first solve (no
    dynamics) and the second (with them) are two structures built once each; the answer
    satisfies the activation block and the first-order conditions of the problem with the
    dynamics."""
    path = SCENARIOS / "arm_lift.yaml"
    overrides = CONTINUATION | {"problem.dt": 0.052}
    loaded = load_scenario(path, variant="activation_dynamics", overrides=overrides, steps=10)
    pipe = Pipeline()
    setup = pipe.build(loaded)
    motion = pipe.solve(loaded, setup).motion
    assert motion.result.status == "Solve_Succeeded", motion.guess
    assert "solved without activation dynamics (Solve_Succeeded" in motion.guess
    # the stored iterations are both solves' (the first's are in the guess)
    first = re.search(r"\(Solve_Succeeded, (\d+) iterations,", motion.guess)
    assert motion.result.iterations > int(first.group(1))
    assert len(pipe.builds) == 2 and set(pipe.builds.values()) == {1}
    assert motion.problem.has_activation_dynamics
    assert motion.recovered_violations["activation"] < 1e-10
    assert_first_order_conditions(motion, "arm_lift activation_dynamics by continuation")


def test_the_time_constants_reuse_the_build():
    """tau_act and tau_deact are NLP parameters: a problem that differs only in them is
    solved on the kept transcription, with its own values in p."""
    loaded = load_scenario(SCENARIOS / "arm_lift.yaml", variant="activation_dynamics", steps=4)
    pipe = Pipeline()
    problem = pipe.build(loaded).problem
    dyn = problem.activation_dynamics
    slower = dataclasses.replace(dyn, tau_act=2 * dyn.tau_act, tau_deact=2 * dyn.tau_deact)
    first, built_first = pipe.transcription(problem)
    second, built_second = pipe.transcription(
        dataclasses.replace(problem, activation_dynamics=slower)
    )
    assert built_first and not built_second
    assert second.g is first.g
    np.testing.assert_array_equal(
        second.p_value[second.params.slice("tau_deact")], slower.tau_deact
    )
    other_start = dataclasses.replace(dyn, initial=dyn.initial + 0.1)
    _, built_third = pipe.transcription(
        dataclasses.replace(problem, activation_dynamics=other_start)
    )
    assert built_third  # the initial activation is a bound of the NLP, not a parameter
