"""Activation dynamics in the transcription (issue 17), without Ipopt: the arm_lift variant at
N = 6 evaluated at decision vectors built from known excitations."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from biooc.errors import BioocError
from biooc.muscles.activation import integrate_midpoint, midpoint_residuals
from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.transcription.dmocc import TranscriptionError, evaluate, transcribe
from biooc.transcription.guess import increments_from_configurations
from biooc.transcription.problem import Criterion

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
N = 6
CRITERIA = ("excitation", "excitation_change", "activation")


@pytest.fixture(scope="module")
def case():
    spec = load_scenario(SCENARIOS / "arm_lift.yaml", variant="activation_dynamics").spec
    setup = build_problem(spec.with_steps(N))
    problem = replace(setup.problem, criteria=[Criterion(c) for c in CRITERIA])
    tr = transcribe(problem)
    rng = np.random.default_rng(7)
    q = np.tile(problem.q_init, (N + 1, 1))
    e = rng.choice([0.0, 1.0], (N, problem.n_muscles))
    e[:, 0] = rng.uniform(0, 1, N)
    dyn = problem.activation_dynamics
    nodes, mids = integrate_midpoint(e, dyn.initial, problem.dt, dyn.tau_act, dyn.tau_deact)
    values = {"q": q, "u": increments_from_configurations(problem, q), "a": mids}
    values |= {"c": np.zeros((N, problem.n_controls)), "e": e, "a_node": nodes}
    return problem, tr, values


def _rows(tr, g, name):
    return np.concatenate([g[b.start : b.start + b.size] for b in tr.blocks if b.name == name])


def test_activation_rows_vanish_on_the_midpoint_rule_and_terms_match(case):
    problem, tr, values = case
    out = evaluate(tr, tr.layout.pack(values))
    rows = _rows(tr, out["g"], "activation")
    assert rows.size == 2 * N * problem.n_muscles
    assert np.abs(rows).max() < 1e-13
    dt, e = problem.dt, values["e"]
    assert out["term:excitation"] == pytest.approx(0.5 * dt * np.sum(e**2), rel=1e-12)
    change = 0.5 * dt * np.sum((np.diff(e, axis=0) / dt) ** 2)
    assert out["term:excitation_change"] == pytest.approx(change, rel=1e-12)
    mids = values["a"]
    assert out["term:activation"] == pytest.approx(0.5 * dt * np.sum(mids**2), rel=1e-12)


def test_a_wrong_node_activation_shows_in_its_two_intervals_only(case):
    problem, tr, values = case
    nodes = values["a_node"].copy()
    nodes[3, 1] += 0.05
    out = evaluate(tr, tr.layout.pack(values | {"a_node": nodes}))
    rows = _rows(tr, out["g"], "activation").reshape(N, 2, problem.n_muscles)
    ode, link = midpoint_residuals(values["e"], nodes, values["a"], problem.dt,
                                   problem.activation_dynamics)  # fmt: skip
    np.testing.assert_allclose(rows[:, 0], ode, atol=1e-14)
    np.testing.assert_allclose(rows[:, 1], link, atol=1e-14)
    bad = np.argwhere(np.abs(rows) > 1e-12)
    assert {tuple(b) for b in bad[:, [0, 2]]} == {(2, 1), (3, 1)}


def test_time_constants_are_nlp_parameters(case):
    problem, tr, values = case
    p = tr.p_value.copy()
    p[tr.params.slice("tau_deact")] *= 2
    x = tr.layout.pack(values)
    g = np.asarray(tr.function("g", [tr.g])(x, p)).ravel()
    rows = _rows(tr, g, "activation").reshape(N, 2, problem.n_muscles)
    dyn = replace(problem.activation_dynamics, tau_deact=2 * problem.activation_dynamics.tau_deact)
    ode, _ = midpoint_residuals(values["e"], values["a_node"], values["a"], problem.dt, dyn)
    np.testing.assert_allclose(rows[:, 0], ode, atol=1e-14)
    assert np.abs(ode).max() > 1e-3  # the slower deactivation breaks the old solution


def test_the_muscle_force_uses_the_interval_activation(case):
    """The DEL rows equal those of the transcription without activation dynamics at the same
    interval activations a (their midpoints)."""
    problem, tr, values = case
    plain = transcribe(
        replace(problem, activation_dynamics=None, criteria=[Criterion("activation")])
    )
    x_plain = plain.layout.pack({k: v for k, v in values.items() if k not in ("e", "a_node")})
    g_plain = evaluate(plain, x_plain)["g"]
    g = evaluate(tr, tr.layout.pack(values))["g"]
    for name in ("momentum_start", "del", "momentum_end"):
        np.testing.assert_allclose(_rows(tr, g, name), _rows(plain, g_plain, name), atol=1e-12)
    assert np.abs(_rows(tr, g, "del")).max() > 1e-3  # the muscles act: not trivially equal


def test_bounds_fix_the_initial_activation_and_bound_the_excitations(case):
    problem, tr, _ = case
    sl = tr.layout.slice("a_node", 0)
    assert np.array_equal(tr.lbx[sl], problem.activation_dynamics.initial)
    assert np.array_equal(tr.ubx[sl], problem.activation_dynamics.initial)
    lo, hi = problem.activation_bounds
    for n in range(N):
        s = tr.layout.slice("e", n)
        assert np.all(tr.lbx[s] == lo) and np.all(tr.ubx[s] == hi)


def test_excitation_criteria_need_activation_dynamics():
    spec = load_scenario(SCENARIOS / "arm_lift.yaml").spec
    problem = build_problem(spec.with_steps(N)).problem
    with pytest.raises(TranscriptionError, match="activation_dynamics"):
        transcribe(replace(problem, criteria=[Criterion("excitation")]))


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"tau_act": 0.08}, "tau_act 0.08 s exceeds tau_deact 0.06 s"),
        ({"muscles": {"BIX": {"tau_act": 0.01}}}, "did you mean 'BIC'"),
        ({"muscles": {"TRI": {"tau_deact": 0.01}}}, "model.activation_dynamics.muscles.TRI"),
        (
            {"initial": 0.5, "muscles": {"BIC": {"initial": 1.5}}},
            r"muscles.BIC.initial: must be <= 1",
        ),
    ],
)
def test_bad_activation_dynamics_are_located_errors(overrides, message):
    doc = yaml.safe_load((SCENARIOS / "arm_lift.yaml").read_text())
    doc["model"]["activation_dynamics"] = overrides
    with pytest.raises(BioocError, match=message):
        load_scenario(SCENARIOS / "arm_lift.yaml", text=yaml.safe_dump(doc))


def test_initial_activation_outside_the_bounds_is_an_error():
    doc = yaml.safe_load((SCENARIOS / "arm_lift.yaml").read_text())
    doc["model"]["activation_dynamics"] = {"initial": 0.9}
    doc["problem"]["activation_bounds"] = [0.0, 0.5]
    spec = load_scenario(SCENARIOS / "arm_lift.yaml", text=yaml.safe_dump(doc)).spec
    with pytest.raises(BioocError, match=r"initial activation 0.9 .* outside"):
        build_problem(spec.with_steps(N))
