"""Joint kinematics: explicit Jacobians, null spaces, reparametrisation, angles, reactions,
for every joint type, attached to the ground and to a moving parent, both formulations."""

from __future__ import annotations

import casadi as ca
import numpy as np

from tests.mechanics.conftest import evaluator, random_configuration

N_SAMPLES = 5


def test_constraint_jacobian_equals_ad_derivative(chain):
    rng = np.random.default_rng(1)
    explicit = evaluator(chain, chain.constraint_jacobian, chain.n_q)
    ad = evaluator(chain, lambda q: ca.jacobian(chain.constraints(q), q), chain.n_q)
    for _ in range(N_SAMPLES):
        q, _ = random_configuration(chain, rng)
        q = q + rng.normal(0, 0.1, q.size)  # off the manifold too
        assert np.abs(explicit(q) - ad(q)).max() < 1e-13


def test_null_space_annihilates_constraint_jacobian(chain):
    rng = np.random.default_rng(2)
    GP = evaluator(chain, lambda q: chain.constraint_jacobian(q) @ chain.null_space(q), chain.n_q)
    rank = evaluator(chain, chain.null_space, chain.n_q)
    for _ in range(N_SAMPLES):
        q, _ = random_configuration(chain, rng)
        assert np.abs(GP(q)).max() < 1e-13
        assert np.linalg.matrix_rank(rank(q), tol=1e-9) == chain.n_dof


def test_reparametrisation_keeps_constraints(chain):
    rng = np.random.default_rng(3)
    g_next = evaluator(
        chain, lambda u, q: chain.constraints(chain.reparametrise(u, q)), chain.n_dof, chain.n_q
    )
    for _ in range(N_SAMPLES):
        q, _ = random_configuration(chain, rng)
        for scale in (1e-6, 0.1, 1.5):
            u = rng.normal(0, scale, chain.n_dof)
            assert np.abs(g_next(u, q)).max() < 1e-13


def test_null_space_is_derivative_of_reparametrisation(chain):
    """P(q) = dF(u, q)/du at u = 0: the discrete update and the velocity map agree."""
    rng = np.random.default_rng(4)
    dF = evaluator(
        chain, lambda u, q: ca.jacobian(chain.reparametrise(u, q), u), chain.n_dof, chain.n_q
    )
    P = evaluator(chain, chain.null_space, chain.n_q)
    for _ in range(N_SAMPLES):
        q, _ = random_configuration(chain, rng)
        assert np.abs(dF(np.zeros(chain.n_dof), q) - P(q)).max() < 1e-13


def test_joint_angles_invert_configuration(chain):
    rng = np.random.default_rng(5)
    theta_of_q = evaluator(chain, chain.minimal_coordinates, chain.n_q)
    for _ in range(N_SAMPLES):
        q, theta = random_configuration(chain, rng)
        assert np.abs(theta_of_q(q).ravel() - theta).max() < 1e-12


def test_joint_torques_do_the_virtual_work_of_the_relative_rotation(chain):
    """f^T P nu = sum_i tau_i n_i . (w_child - w_parent) for any generalised velocity nu."""
    rng = np.random.default_rng(6)
    joint = chain.joint_by_name["j"]

    def power_gap(q, nu, tau):
        f = chain.joint_forces(q, tau)
        tw = chain.twists(q, nu)
        q_p = None if joint.parent is None else chain.body_q(q, joint.parent)
        axes = joint.rotation_axes(q_p, chain.body_q(q, joint.child))
        w_rel = tw[joint.child][1] - (tw[joint.parent][1] if joint.parent else 0)
        t_j = tau[chain.dof_slices["j"]]
        expected = sum(t_j[i] * ca.dot(axes[i], w_rel) for i in range(len(axes)))
        if joint.parent is not None:  # the free root's force and torque do work too
            v, w = tw["a"]
            expected += ca.dot(tau[0:3], v) + ca.dot(tau[3:6], w)
        return ca.dot(f, chain.velocity(q, nu)) - expected

    gap = evaluator(chain, power_gap, chain.n_q, chain.n_dof, chain.n_dof)
    for _ in range(N_SAMPLES):
        q, _ = random_configuration(chain, rng)
        nu, tau = rng.normal(size=chain.n_dof), rng.normal(size=chain.n_dof)
        assert np.abs(gap(q, nu, tau)).max() < 1e-12


def test_constraint_couples_are_orthogonal_to_the_free_axes(chain):
    """Cardan: couple orthogonal to both axes; revolute: to the axis; spherical: zero."""
    rng = np.random.default_rng(7)
    joint = chain.joint_by_name["j"]

    def couple_dots(q, lam):
        q_p = None if joint.parent is None else chain.body_q(q, joint.parent)
        axes = joint.rotation_axes(q_p, chain.body_q(q, joint.child))
        _, couple = chain.reactions(q, lam)["j"]
        if joint.kind == "spherical":
            return couple
        return ca.vertcat(*[ca.dot(couple, a) for a in axes])

    dots = evaluator(chain, couple_dots, chain.n_q, chain.n_constraints)
    for _ in range(N_SAMPLES):
        q, _ = random_configuration(chain, rng)
        lam = rng.normal(size=chain.n_constraints)
        assert np.abs(dots(q, lam)).max() < 1e-13
