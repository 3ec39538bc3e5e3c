"""The discrete muscle force -F dl/dq of :class:`biooc.muscles.actuation.MuscleSet`, Maas (2014)
(6.23)-(6.24), against the plain numpy straight-line muscles of the arm_lift scenario: the force
map is minus the length gradient, a line muscle pulls its two points along the line, and the
force is internal."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from biooc.muscles.actuation import MuscleSet
from biooc.scenario.build import build_problem
from tests.muscles.numpy_muscles import (
    ARM_LIFT,
    chain_function,
    configuration_function,
    lengths,
    load_line,
    numpy_muscles,
)

N_SMALL = 6


# -- the discrete muscle force -F dl/dq ------------------------------------------------------
def sample_configurations(chain, count: int = 4) -> list[np.ndarray]:
    """Configurations across the elbow's range with the shoulder and wrist turned too."""
    conf = configuration_function(chain)
    rng = np.random.default_rng(5)
    out = []
    for _ in range(count):
        theta = rng.uniform(-0.6, 0.6, chain.n_dof)
        sl = chain.dof_slices["elbow"]
        theta[sl] = (rng.uniform(0.1, 2.5), rng.uniform(-1.4, 1.4))
        out.append(np.asarray(conf(theta)).ravel())
    return out


@pytest.fixture(scope="module")
def arm():
    loaded = load_line(ARM_LIFT)
    problem = build_problem(loaded.spec.with_steps(N_SMALL)).problem
    return problem, numpy_muscles(loaded.spec)


def test_force_map_is_minus_the_length_gradient_by_finite_differences(arm):
    problem, muscles = arm
    ms = MuscleSet(problem.chain, problem.muscles)
    h = 1e-6
    for q in sample_configurations(problem.chain):
        W = np.asarray(ms.force_map(q))
        assert W.shape == (problem.chain.n_q, len(muscles))
        grad = np.zeros_like(W)
        for i in range(q.size):
            step = np.zeros(q.size)
            step[i] = h
            grad[i] = (lengths(muscles, q + step)[0] - lengths(muscles, q - step)[0]) / (2 * h)
        assert np.abs(W + grad).max() <= 1e-8
        # the hand-derived gradient used below agrees to round-off
        by_hand = np.array([m.length_gradient(q) for m in muscles]).T
        assert np.abs(W + by_hand).max() <= 1e-13


def test_line_muscle_force_is_a_pair_of_point_forces_along_the_line(arm):
    """P^T f = P^T (f_origin + f_insertion): unit tension, e from origin to insertion. An
    insertion in the elbow frame does not follow pronation: its force is the pair plus the
    pronation torque that cancels the pair's moment about n2."""
    problem, muscles = arm
    chain = problem.chain
    ms = MuscleSet(chain, problem.muscles)
    qs, vs, rho = ca.SX.sym("q", chain.n_q), ca.SX.sym("f", 3), ca.SX.sym("rho", 3)
    names = [b.name for b in chain.bodies]
    pf = {
        b: ca.Function(f"pf_{b}", [qs, rho, vs], [chain.point_force(qs, b, rho, vs)]) for b in names
    }
    null_space = chain_function(chain, "null_space")
    input_matrix = chain_function(chain, "input_matrix")
    pron = chain.dof_slices["elbow"].start + 1
    n_framed = 0
    for q in sample_configurations(chain):
        W = np.asarray(ms.force_map(q))
        P = np.asarray(null_space(q))
        B = np.asarray(input_matrix(q))
        for k, m in enumerate(muscles):
            _, e = m.line(q)
            pair = np.zeros(chain.n_q)
            for att, force in ((m.origin, e), (m.insertion, -e)):
                qb = q[12 * att.body : 12 * att.body + 12]
                R = qb[3:].reshape(3, 3).T
                r = att.position(q) - qb[0:3]
                pair += np.asarray(pf[names[att.body]](q, R.T @ r, force)).ravel()
                if att.parent is not None:
                    n2 = R @ att.n2
                    pair += B[:, pron] * -(n2 @ np.cross(r, force))
                    n_framed += 1
            scale = np.abs(P.T @ W[:, k]).max()
            assert np.abs(P.T @ W[:, k] - P.T @ pair).max() <= 1e-12 * scale, m.name
    assert n_framed == 2 * 4  # BRA and TRI insert in the elbow frame


def test_muscle_force_is_internal(arm):
    """No net force and no net moment about the shoulder: l(q) is invariant under rigid
    motions of the whole arm."""
    problem, muscles = arm
    chain = problem.chain
    ms = MuscleSet(chain, problem.muscles)
    shoulder = np.asarray(chain.joint_by_name["shoulder"].point_parent)
    for q in sample_configurations(chain):
        W = np.asarray(ms.force_map(q))
        for k, m in enumerate(muscles):
            f = W[:, k]
            net, moment = np.zeros(3), np.zeros(3)
            for b in range(chain.n_bodies):
                qb, fb = q[12 * b : 12 * b + 12], f[12 * b : 12 * b + 12]
                net += fb[0:3]
                moment += np.cross(qb[0:3] - shoulder, fb[0:3])
                for i in (1, 2, 3):
                    moment += np.cross(qb[3 * i : 3 * i + 3], fb[3 * i : 3 * i + 3])
            scale = np.abs(f).max()
            assert scale > 0.1, m.name
            assert np.abs(net).max() <= 1e-13 * scale, m.name
            assert np.abs(moment).max() <= 1e-13 * scale, m.name
