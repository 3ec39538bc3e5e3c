"""``--init`` carries the muscles: a previous result's excitations (with activation dynamics)
or activations become the guess's muscle controls, the activation states follow from them by
the transcription's midpoint rule. Checked on the packed guess, without Ipopt."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from biooc.muscles.activation import integrate_midpoint
from biooc.pipeline import read_previous_solve
from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.solve.driver import guess_from_result
from biooc.transcription.layout import DecisionBlock, DecisionLayout

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
B = DecisionBlock


def _problem(nodes: int, variant: str | None):
    loaded = load_scenario(SCENARIOS / "arm_lift.yaml", variant=variant)
    return build_problem(loaded.spec.with_steps(nodes)).problem


def _guess(problem, previous) -> tuple[DecisionLayout, np.ndarray]:
    """The packed guess from ``previous`` and its layout (no transcription needed)."""
    lay = DecisionLayout(
        problem.n_steps,
        problem.chain.n_q,
        problem.chain.n_dof,
        problem.n_controls,
        0,
        problem.free_time,
        problem.n_muscles,
        problem.has_activation_dynamics,
    )
    return lay, guess_from_result(problem, SimpleNamespace(layout=lay), previous)


def _columns(series: dict[str, np.ndarray], problem) -> np.ndarray:
    return np.column_stack([series[m.name] for m in problem.muscles])


@pytest.fixture(scope="module")
def previous(activation_dynamics_result):
    return read_previous_solve(activation_dynamics_result)


def test_an_activation_dynamics_result_warm_starts_excitations_and_states(previous):
    problem = _problem(len(previous.time) - 1, "activation_dynamics")
    lay, x = _guess(problem, previous)
    e = _columns(previous.excitations, problem)
    np.testing.assert_array_equal(lay.stack(x, B.E), np.clip(e, *problem.activation_bounds))
    # the stored activations are the midpoint rule's from the stored excitations
    stored = _columns(previous.activations, problem)
    np.testing.assert_allclose(lay.stack(x, B.A), stored, atol=1e-9)
    nodes = lay.stack(x, B.A_NODE)
    assert nodes.shape == (problem.n_steps + 1, problem.n_muscles)
    assert nodes[0] == pytest.approx(problem.activation_dynamics.initial)


def test_a_result_without_dynamics_starts_the_excitations_from_its_activations(previous):
    without = dataclasses.replace(previous, excitations={}, x=None)
    problem = _problem(len(previous.time) - 1, "activation_dynamics")
    lay, x = _guess(problem, without)
    a = _columns(previous.activations, problem)
    np.testing.assert_array_equal(lay.stack(x, B.E), np.clip(a, *problem.activation_bounds))
    dyn = problem.activation_dynamics
    dt = float(x[lay.slice(B.DT)][0]) if lay.free_time else float(problem.dt)
    nodes, mids = integrate_midpoint(a, dyn.initial, dt, dyn.tau_act, dyn.tau_deact)
    np.testing.assert_allclose(lay.stack(x, B.A_NODE), nodes, atol=1e-12)
    np.testing.assert_allclose(lay.stack(x, B.A), mids, atol=1e-12)


def test_a_problem_without_dynamics_starts_from_the_interval_activations(previous):
    problem = _problem(len(previous.time) - 1, None)
    lay, x = _guess(problem, previous)
    np.testing.assert_array_equal(lay.stack(x, B.A), _columns(previous.activations, problem))


def test_muscle_controls_are_resampled_and_a_missing_muscle_gets_the_default(previous):
    first = next(iter(previous.excitations))
    partial = dataclasses.replace(
        previous,
        excitations={k: v for k, v in previous.excitations.items() if k != first},
        activations={k: v for k, v in previous.activations.items() if k != first},
    )
    problem = _problem(len(previous.time) + 3, "activation_dynamics")
    lay, x = _guess(problem, partial)
    e = lay.stack(x, B.E)
    assert e.shape == (problem.n_steps, problem.n_muscles)
    names = [m.name for m in problem.muscles]
    np.testing.assert_array_equal(e[:, names.index(first)], 0.1)
    for k, name in enumerate(names):
        if name != first:  # linear interpolation stays within the stored range
            stored = previous.excitations[name]
            assert stored.min() - 1e-12 <= e[:, k].min() <= e[:, k].max() <= stored.max() + 1e-12
