"""Seeded perturbations of the initial guess (multi-start): deterministic, zero for seed 0,
inside every bound, start posture kept."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.solve.driver import initial_guess, perturb_guess
from biooc.transcription.dmocc import transcribe
from tests.sweep.conftest import SCENARIOS


@pytest.fixture(scope="module")
def throw():
    """The throw at N = 6: joint limits, torque bounds, muscles and a free time step."""
    loaded = load_scenario(SCENARIOS / "throw.yaml")
    setup = build_problem(loaded.spec.with_steps(6))
    tr = transcribe(setup.problem)
    x0, _ = initial_guess(setup, tr, loaded.spec.solver.initial_guess)
    return setup.problem, tr.layout, x0


def test_same_seed_same_guess_other_seed_other_guess(throw):
    problem, lay, x0 = throw
    a = perturb_guess(problem, lay, x0, 3)
    assert np.array_equal(a, perturb_guess(problem, lay, x0, 3))
    b = perturb_guess(problem, lay, x0, 4)
    assert np.abs(a - b).max() > 1e-3
    assert np.abs(a - x0).max() > 1e-3


def test_perturbation_respects_bounds_and_keeps_the_start(throw):
    problem, lay, x0 = throw
    chain = problem.chain
    qs = ca.SX.sym("q", chain.n_q)
    angles = ca.Function("angles", [qs], [ca.vertcat(*chain.joint_angles(qs).values())])
    offsets = {}
    k = 0
    for j in chain.joints:
        offsets[j.name] = k
        k += j.n_dof
    bound = problem.control_bounds()
    lo_a, hi_a = problem.activation_bounds
    for seed in range(1, 6):
        x = perturb_guess(problem, lay, x0, seed, perturbation=0.5)
        q = lay.stack(x, "q")
        assert np.array_equal(q[0], lay.stack(x0, "q")[0])
        # the perturbed configurations are configurations: unit orthogonal directors
        for qn in q:
            for b in range(chain.n_bodies):
                R = qn[12 * b + 3 : 12 * b + 12].reshape(3, 3).T
                assert np.abs(R.T @ R - np.eye(3)).max() < 1e-12
        theta = np.array([np.asarray(angles(qn)).ravel() for qn in q])
        for lim in problem.joint_limits:
            sl = slice(offsets[lim.joint], offsets[lim.joint] + lim.lower.size)
            lo = np.where(np.isnan(lim.lower), -np.inf, lim.lower)
            hi = np.where(np.isnan(lim.upper), np.inf, lim.upper)
            assert (theta[1:, sl] >= lo - 1e-9).all() and (theta[1:, sl] <= hi + 1e-9).all()
        c = lay.stack(x, "c")
        assert (np.abs(c) <= bound + 1e-12).all()
        assert np.abs(c - lay.stack(x0, "c")).max() > 0
        a = lay.stack(x, "a")
        assert (a >= lo_a).all() and (a <= hi_a).all() and a.std() > 0
        dt = float(x[lay.slice("dt")][0])
        assert problem.dt_bounds[0] <= dt <= problem.dt_bounds[1]
        # the increments are recomputed: q_n = F(u_n, q_n-1) holds for the perturbed guess
        uu = ca.SX.sym("u", chain.n_dof)
        F = ca.Function("F", [uu, qs], [chain.reparametrise(uu, qs)])
        u = lay.stack(x, "u")
        for n in range(1, q.shape[0]):
            assert np.abs(np.asarray(F(u[n - 1], q[n - 1])).ravel() - q[n]).max() < 1e-9


def test_seed_zero_and_none_solve_from_the_unperturbed_guess():
    from biooc.solve.driver import solve_problem, solver_options

    loaded = load_scenario(SCENARIOS / "finger_grasp.yaml")
    options = solver_options(loaded.spec)
    options.max_iter = 0  # the returned point is the start point
    motions = [
        solve_problem(build_problem(loaded.spec.with_steps(6)), options, perturb_seed=s)
        for s in (None, 0, 2)
    ]
    x_none, x_zero, x_two = (m.result.x for m in motions)
    assert np.array_equal(x_none, x_zero)
    assert np.abs(x_two - x_none).max() > 1e-3
    assert "perturbed (seed 2" in motions[2].guess and "perturbed" not in motions[0].guess
