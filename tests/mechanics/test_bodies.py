"""Rigid body in the director formulation: mass matrix, internal constraints, null space."""

from __future__ import annotations

import casadi as ca
import numpy as np

from biooc.mechanics.bodies import (
    RigidBody,
    body_point,
    body_point_numeric,
    internal_constraint_jacobian,
    internal_constraints,
    internal_null_space,
    lever_arm_matrix,
    redundant_wrench,
    rotation_matrix,
    rotation_matrix_numeric,
)
from biooc.mechanics.rotation import rodrigues
from tests.mechanics.conftest import make_chain, random_configuration

q_sym = ca.SX.sym("q", 12)


def _random_body_state(rng):
    R = np.asarray(ca.Function("R", [t := ca.SX.sym("t", 3)], [rodrigues(t)])(rng.normal(size=3)))
    q = np.concatenate([rng.normal(size=3), R[:, 0], R[:, 1], R[:, 2]])
    return q, R


def test_director_kinetic_energy_equals_rigid_body_kinetic_energy():
    """1/2 qdot^T M qdot = 1/2 m v^2 + 1/2 w^T (R J R^T) w for a rigid motion."""
    rng = np.random.default_rng(0)
    body = RigidBody("b", 2.1, (0.0168, 0.0150, 0.0021))
    for _ in range(5):
        _, R = _random_body_state(rng)
        v, w = rng.normal(size=3), rng.normal(size=3)
        qdot = np.concatenate([v] + [np.cross(w, R[:, i]) for i in range(3)])
        T_director = 0.5 * qdot @ body.mass_matrix @ qdot
        T_rigid = 0.5 * body.mass * v @ v + 0.5 * w @ R @ np.diag(body.inertia) @ R.T @ w
        assert abs(T_director - T_rigid) <= 1e-13 * T_rigid


def test_internal_constraints_jacobian_and_null_space():
    rng = np.random.default_rng(1)
    f = ca.Function(
        "f",
        [q_sym],
        [
            internal_constraints(q_sym),
            internal_constraint_jacobian(q_sym) - ca.jacobian(internal_constraints(q_sym), q_sym),
            internal_constraint_jacobian(q_sym) @ internal_null_space(q_sym),
        ],
    )
    for _ in range(5):
        q, _ = _random_body_state(rng)
        g, dG, GP = (np.asarray(x) for x in f(q))
        assert np.abs(g).max() < 1e-15
        assert np.abs(dG).max() < 1e-15
        assert np.abs(GP).max() < 1e-15
        assert np.abs(np.asarray(f(rng.normal(size=12))[1])).max() < 1e-15  # off-manifold too


def test_redundant_wrench_and_lever_arm():
    """Director forces of a wrench have the wrench's resultant; C_rb adds rho x F."""
    rng = np.random.default_rng(2)
    F, T, rho = (ca.SX.sym(n, 3) for n in ("F", "T", "rho"))
    f = redundant_wrench(q_sym, F, T)
    resultant = ca.cross(q_sym[3:6], f[3:6]) + ca.cross(q_sym[6:9], f[6:9])
    resultant += ca.cross(q_sym[9:12], f[9:12])
    check = ca.Function(
        "c",
        [q_sym, F, T, rho],
        [f[0:3] - F, resultant - T, lever_arm_matrix(rho) @ ca.vertcat(F, T)],
    )
    for _ in range(5):
        q, _ = _random_body_state(rng)
        Fv, Tv, rv = rng.normal(size=(3, 3))
        dF, dT, C = (np.asarray(x).ravel() for x in check(q, Fv, Tv, rv))
        assert np.abs(dF).max() < 1e-15 and np.abs(dT).max() < 1e-14
        assert np.allclose(C, np.concatenate([Fv, np.cross(rv, Fv) + Tv]), atol=1e-15)


def test_rodrigues_is_orthogonal_and_smooth_at_zero():
    t = ca.SX.sym("t", 3)
    R = rodrigues(t)
    f = ca.Function("f", [t], [R.T @ R - ca.SX.eye(3), ca.jacobian(ca.vec(R), t)])
    for theta in (np.zeros(3), np.full(3, 1e-6), np.array([0.3, -2.0, 1.1])):
        orth, jac = (np.asarray(x) for x in f(theta))
        assert np.abs(orth).max() < 1e-15
        assert np.all(np.isfinite(jac))


def test_body_point_symbolic_equals_numeric():
    """The numeric twins of the body point and the rotation matrix equal the symbolic ones
    bit for bit, for one body and stacked over nodes."""
    rng = np.random.default_rng(3)
    rho_sym = ca.SX.sym("rho", 3)
    point = ca.Function("point", [q_sym, rho_sym], [body_point(q_sym, rho_sym)])
    rotation = ca.Function("R", [q_sym], [rotation_matrix(q_sym)])
    qs = np.array([_random_body_state(rng)[0] for _ in range(4)])
    rho = rng.normal(size=3)
    symbolic = np.array([np.asarray(point(q, rho)).ravel() for q in qs])
    assert np.array_equal(body_point_numeric(qs, rho), symbolic)
    assert np.array_equal(body_point_numeric(qs[0], rho), symbolic[0])
    assert np.array_equal(rotation_matrix_numeric(qs[1]), np.asarray(rotation(qs[1])))


def test_chain_body_point_symbolic_equals_numeric():
    chain = make_chain("cardan", grounded=False, formulation="relative")
    rng = np.random.default_rng(4)
    q_chain, rho_sym = ca.SX.sym("q", chain.n_q), ca.SX.sym("rho", 3)
    rho = rng.normal(size=3)
    qs = np.array([random_configuration(chain, rng)[0] for _ in range(3)])
    for body in ("a", "b"):
        point = ca.Function("p", [q_chain, rho_sym], [chain.body_point(q_chain, body, rho_sym)])
        symbolic = np.array([np.asarray(point(q, rho)).ravel() for q in qs])
        assert np.array_equal(chain.body_point_numeric(qs, body, rho), symbolic)
        assert np.array_equal(chain.body_coordinates(qs, body)[1], qs[1][chain.body_slice(body)])
