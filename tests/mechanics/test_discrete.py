"""Discrete mechanics: the Lagrangian and its derivatives against plain numpy, and the
multipliers and joint reactions of the reference arm hanging at rest."""

from __future__ import annotations

import casadi as ca
import numpy as np

from biooc.mechanics.bodies import RigidBody
from biooc.mechanics.chain import Chain
from biooc.mechanics.discrete import DiscreteMechanics, node_multipliers
from biooc.mechanics.joints import CardanJoint, SphericalJoint
from biooc.mechanics.simulate import diagnose, simulate_variational

E = np.eye(3)


def reference_arm() -> Chain:
    """The reference arm of models-and-scenarios.md (masses and inertia from its table)."""
    bodies = [
        RigidBody("upper_arm", 2.09937, (0.0168081, 0.0168081, 0.00212561)),
        RigidBody("forearm", 1.10066, (0.00653744, 0.00653744, 0.000674152)),
        RigidBody("hand", 0.4752, (0.00153648, 0.00131868, 0.00028908)),
    ]
    joints = [
        SphericalJoint("shoulder", None, "upper_arm", [0, 0, 0], [0, 0, 0.15]),
        CardanJoint(
            "elbow",
            "upper_arm",
            "forearm",
            [0, 0, -0.15],
            [0, 0, 0.13],
            axis_parent=E[0],
            axis_child=E[2],
        ),
        CardanJoint(
            "wrist",
            "forearm",
            "hand",
            [0, 0, -0.13],
            [0, 0, 0.09],
            axis_parent=E[1],
            axis_child=E[0],
        ),
    ]
    return Chain(bodies, joints)


def hanging(chain: Chain) -> np.ndarray:
    th = ca.SX.sym("th", chain.n_dof)
    return np.asarray(ca.Function("c", [th], [chain.configuration(th)])(0)).ravel()


def test_lagrangian_derivatives_equal_numpy_formulas():
    chain = reference_arm()
    dm = DiscreteMechanics(chain)
    rng = np.random.default_rng(0)
    q0, q1 = rng.normal(size=(2, chain.n_q))
    dt = 0.013
    a, b = ca.SX.sym("a", chain.n_q), ca.SX.sym("b", chain.n_q)
    f = ca.Function(
        "f",
        [a, b],
        [dm.lagrangian(a, b, dt), dm.d1_lagrangian(a, b, dt), dm.d2_lagrangian(a, b, dt)],
    )
    Ld, D1, D2 = (np.asarray(x).ravel() for x in f(q0, q1))
    M = chain.mass_matrix
    grad_V = np.zeros(chain.n_q)  # V = -sum m g . phi
    for k, body in enumerate(chain.bodies):
        grad_V[12 * k : 12 * k + 3] = -body.mass * chain.gravity
    mid = (q0 + q1) / 2
    V_mid = grad_V @ mid
    assert np.isclose(Ld[0], (q1 - q0) @ M @ (q1 - q0) / (2 * dt) - dt * V_mid, rtol=1e-14)
    assert np.allclose(D1, -M @ (q1 - q0) / dt - dt / 2 * grad_V, rtol=1e-14, atol=1e-14)
    assert np.allclose(D2, M @ (q1 - q0) / dt - dt / 2 * grad_V, rtol=1e-14, atol=1e-14)


def test_hanging_arm_carries_its_weight_in_the_joints():
    """At rest the shoulder holds the whole arm, the elbow forearm and hand, the wrist the
    hand; no constraint couples. Multipliers from eq. (5.40) on a constant trajectory."""
    chain = reference_arm()
    dm = DiscreteMechanics(chain)
    q = np.tile(hanging(chain), (3, 1))
    lam, p = node_multipliers(dm, q, np.zeros((2, chain.n_dof)), 0.01, np.zeros(chain.n_q))
    reac = dm.function("observables")
    out = dict(zip(reac.name_out(), reac.call([q[1], p[1], lam[1]]), strict=True))
    g = 9.81
    masses = {b.name: b.mass for b in chain.bodies}
    expected = {
        "shoulder": sum(masses.values()) * g,
        "elbow": (masses["forearm"] + masses["hand"]) * g,
        "wrist": masses["hand"] * g,
    }
    for joint, weight in expected.items():
        force = np.asarray(out[f"force_{joint}"]).ravel()
        assert np.allclose(force, [0, 0, weight], rtol=1e-13, atol=1e-12)
        assert np.abs(np.asarray(out[f"couple_{joint}"])).max() < 1e-12


def test_arm_released_at_rest_in_the_hanging_posture_stays_there():
    chain = reference_arm()
    q0 = hanging(chain)
    traj = simulate_variational(
        chain, q0, np.zeros(chain.n_dof), 0.01, 20, lambda t: np.zeros(chain.n_dof)
    )
    diag = diagnose(chain, traj)
    assert np.abs(traj.q - q0).max() < 1e-13
    weight = chain.total_mass * 9.81
    assert np.allclose(diag.reaction_force["shoulder"][:, 2], weight, rtol=1e-12)
