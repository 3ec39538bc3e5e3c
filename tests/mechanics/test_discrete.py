"""Discrete mechanics: the Lagrangian and its derivatives against plain numpy, and the
multipliers and joint reactions of the reference arm hanging at rest."""

from __future__ import annotations

import casadi as ca
import numpy as np

from biooc.mechanics.bodies import RigidBody
from biooc.mechanics.chain import Chain
from biooc.mechanics.discrete import EVALUATION_BLOCK, DiscreteMechanics, node_multipliers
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


def reference_multipliers(dm, q, tau, dt, p0, extra=None):
    """node_multipliers as one lstsq per node, eq. (5.40), from plain per-node calls."""
    n_nodes, N = q.shape[0], q.shape[0] - 1
    zero = np.zeros(dm.chain.n_dof)
    geo, terms = dm.function("geometry"), dm.function("node_terms")
    Minv = np.diag(1.0 / np.diag(dm.chain.mass_matrix))
    lam = np.zeros((n_nodes, dm.chain.n_constraints))
    p = np.zeros_like(q)
    for n in range(n_nodes):
        G = np.asarray(geo(q[n])[1])
        args = (q[max(n - 1, 0)], q[n], q[min(n + 1, N)])
        tau_prev, tau_now = (tau[n - 1] if n else zero), (tau[n] if n < N else zero)
        d2, d1, fp, fm = (np.asarray(x).ravel() for x in terms(*args, tau_prev, tau_now, dt))
        if extra is not None:
            fp, fm = fp + extra[0][n], fm + extra[1][n]
        if n == 0:
            lam[0] = np.linalg.lstsq(G.T * (dt / 2), p0 + d1 + fm, rcond=None)[0]
            p[0] = p0
        elif n < N:
            lam[n] = np.linalg.lstsq(G.T * dt, d2 + d1 + fp + fm, rcond=None)[0]
            p[n] = -d1 + dt / 2 * G.T @ lam[n] - fm
        else:
            GM = G @ Minv
            lam[N] = np.linalg.solve(GM @ G.T, GM @ (d2 + fp)) * (2 / dt)
            p[N] = d2 + fp - dt / 2 * G.T @ lam[N]
    return lam, p


def test_batched_multipliers_equal_one_least_squares_per_node():
    """On a swinging arm with torques and further discrete forces, to round-off."""
    chain = reference_arm()
    dm = DiscreteMechanics(chain)
    rng = np.random.default_rng(3)
    nu0 = rng.uniform(-1, 1, chain.n_dof)
    torques = rng.uniform(-0.05, 0.05, (40, chain.n_dof))
    traj = simulate_variational(
        chain, hanging(chain), nu0, 0.01, 40, lambda t: torques[min(int(t / 0.01), 39)], dm=dm
    )
    extra = tuple(rng.normal(scale=1e-3, size=(2, 41, chain.n_q)))
    for forces in (None, extra):
        lam, p = node_multipliers(dm, traj.q, traj.tau, traj.dt, traj.p[0], extra=forces)
        lam_ref, p_ref = reference_multipliers(dm, traj.q, traj.tau, traj.dt, traj.p[0], forces)
        assert np.abs(lam - lam_ref).max() <= 1e-12 * np.abs(lam_ref).max()
        assert np.abs(p - p_ref).max() <= 1e-13 * np.abs(p_ref).max()


def test_nodewise_evaluation_equals_calls_node_by_node():
    """Vectors, matrices, a shared constant and a node count that is not a block multiple."""
    chain = reference_arm()
    dm = DiscreteMechanics(chain)
    rng = np.random.default_rng(4)
    n = EVALUATION_BLOCK + 5
    q = np.array([random_posture(chain, rng) for _ in range(n)])
    tau = rng.normal(size=(n, chain.n_dof))
    g, G, P = dm.evaluate("geometry", q)
    assert g.shape == (n, chain.n_constraints) and P.shape == (n, chain.n_q, chain.n_dof)
    (moment,) = dm.evaluate("applied_moment", q, tau)
    terms = dm.evaluate("node_terms", q, q[::-1], q, tau, tau[::-1], 0.02)
    for k in (0, EVALUATION_BLOCK - 1, EVALUATION_BLOCK, n - 1):
        for mine, ref in zip((g, G, P), dm.function("geometry")(q[k]), strict=True):
            assert np.array_equal(mine[k], np.asarray(ref).reshape(mine[k].shape))
        ref = dm.function("applied_moment")(q[k], tau[k])
        assert np.array_equal(moment[k], np.asarray(ref).ravel())
        refs = dm.function("node_terms")(q[k], q[n - 1 - k], q[k], tau[k], tau[n - 1 - k], 0.02)
        for mine, ref in zip(terms, refs, strict=True):
            assert np.array_equal(mine[k], np.asarray(ref).ravel())


def random_posture(chain: Chain, rng: np.random.Generator) -> np.ndarray:
    th = ca.SX.sym("th", chain.n_dof)
    conf = ca.Function("conf", [th], [chain.configuration(th)])
    return np.asarray(conf(rng.uniform(-1, 1, chain.n_dof))).ravel()
