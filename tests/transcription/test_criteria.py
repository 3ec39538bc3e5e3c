"""Every registered criterion on a hand-computable trajectory: one cylinder swinging on a
revolute pivot (relative formulation, fixed dt, N = 6), each value recomputed with plain numpy
from the angle sequence, the controls and the multipliers that build the decision vector."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

from biooc.mechanics.bodies import RigidBody
from biooc.mechanics.chain import Chain
from biooc.mechanics.joints import RevoluteJoint
from biooc.transcription.criteria import CRITERIA
from biooc.transcription.dmocc import Transcription, evaluate, transcribe
from biooc.transcription.problem import Criterion, OptimalControlProblem

N = 6
DT = 0.05
MASS, LENGTH, RADIUS = 1.2, 0.4, 0.03
RHO_C = np.array([0.0, 0.0, LENGTH / 2])  # pivot at the top end, body components from the COM
AXIS = np.array([1.0, 0.3, 0.2]) / np.linalg.norm([1.0, 0.3, 0.2])
TIP = np.array([0.01, 0.02, -LENGTH / 2])  # the lower end, body components
DIRECTION = np.array([0.3, 1.0, 1.0])  # throw direction, normalised by the criterion
GRAVITY = np.array([0.0, 0.0, -9.81])
RTOL = 1e-12

THETA = np.array([0.0, 0.05, 0.22, 0.48, 0.7, 0.83, 0.9])  # rad, nodes 0..N
CONTROLS = np.array([[1.5], [-0.4], [0.9], [2.2], [-1.1], [0.3]])  # N m, intervals 0..N-1


def cylinder() -> RigidBody:
    J_axial = MASS * RADIUS**2 / 2
    J_trans = MASS * (3 * RADIUS**2 + LENGTH**2) / 12
    return RigidBody("rod", MASS, (J_trans, J_trans, J_axial))


def pendulum_problem(criteria: list[Criterion]) -> OptimalControlProblem:
    joint = RevoluteJoint(
        "pivot", None, "rod", [0.0, 0.0, 0.0], RHO_C, formulation="relative", axis=AXIS
    )
    chain = Chain([cylinder()], [joint], gravity=GRAVITY)
    return OptimalControlProblem(
        chain=chain,
        n_steps=N,
        q_init=configuration(THETA[0]),
        dt=DT,
        actuated={"pivot": np.inf},
        criteria=criteria,
    )


ALL_CRITERIA = [
    Criterion("effort"),
    Criterion("torque_change"),
    Criterion("kinetic_energy"),
    Criterion("jerk", 1.0, {"body": "rod", "point": TIP}),
    Criterion("joint_reaction"),
    Criterion("time"),
    Criterion("throw_distance", 1.0, {"body": "rod", "point": TIP, "direction": DIRECTION}),
]


# -- plain numpy kinematics of the pendulum ----------------------------------------------------
def rotation(angle: float) -> np.ndarray:
    """Rodrigues' formula about AXIS."""
    K = np.array([[0, -AXIS[2], AXIS[1]], [AXIS[2], 0, -AXIS[0]], [-AXIS[1], AXIS[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def configuration(angle: float) -> np.ndarray:
    """q = (phi, d1, d2, d3): the pivot (at the origin) stays put."""
    R = rotation(angle)
    return np.concatenate([-R @ RHO_C, R[:, 0], R[:, 1], R[:, 2]])


def point(q: np.ndarray, rho: np.ndarray) -> np.ndarray:
    return q[0:3] + rho[0] * q[3:6] + rho[1] * q[6:9] + rho[2] * q[9:12]


def null_space(q: np.ndarray) -> np.ndarray:
    """P (12, 1): q-dot of a unit rate about the fixed axis, v = w x (phi - pivot)."""
    return np.concatenate(
        [
            np.cross(AXIS, q[0:3]),
            np.cross(AXIS, q[3:6]),
            np.cross(AXIS, q[6:9]),
            np.cross(AXIS, q[9:12]),
        ]
    )[:, None]


def mass_matrix() -> np.ndarray:
    J = np.asarray(cylinder().inertia)
    E = J.sum() / 2 - J
    return np.diag(np.repeat([MASS, *E], 3))


def torque_forces(q: np.ndarray, tau: float) -> np.ndarray:
    """Redundant forces of a torque tau about the axis: f_dI = (tau n / 2) x d_I."""
    T = tau * AXIS
    return np.concatenate(
        [np.zeros(3), *(np.cross(T / 2, q[3 * i : 3 * i + 3]) for i in (1, 2, 3))]
    )


def multipliers(rng: np.random.Generator, m: int) -> np.ndarray:
    """Random multipliers at the interior nodes, (N-1, m): the rod's 6 internal ones, then
    the pivot's lam_phi (3, N) and lam_1, lam_2 (N m)."""
    scale = np.array([0.3] * 6 + [4.0, 5.0, 6.0, 0.7, 0.9])
    assert m == scale.size
    return rng.normal(size=(N - 1, m)) * scale


@dataclass
class Evaluated:
    """The transcription of the pendulum, the trajectory packed into it and evaluate()."""

    problem: OptimalControlProblem
    tr: Transcription
    q: np.ndarray  # (N+1, 12)
    lam: np.ndarray  # (N-1, m), interior nodes
    out: dict


@pytest.fixture(scope="module")
def evaluated() -> Evaluated:
    problem = pendulum_problem(ALL_CRITERIA)
    tr = transcribe(problem)
    q = np.array([configuration(t) for t in THETA])
    u = np.diff(THETA)[:, None]  # exact increments of the relative revolute joint
    lam = multipliers(np.random.default_rng(7), problem.chain.n_constraints)
    x = tr.layout.pack({"q": q, "u": u, "c": CONTROLS, "lam": lam})
    return Evaluated(problem, tr, q, lam, evaluate(tr, x))


def test_numpy_configuration_equals_the_chain_and_the_packed_vector_is_consistent(evaluated):
    problem, tr, q, out = evaluated.problem, evaluated.tr, evaluated.q, evaluated.out
    th = ca.SX.sym("th", 1)
    conf = ca.Function("conf", [th], [problem.chain.configuration(th)])
    for t, qn in zip(THETA, q, strict=True):
        assert np.allclose(np.asarray(conf(t)).ravel(), qn, rtol=0, atol=1e-15)
    # u_n = theta_n - theta_n-1 is the exact increment of the relative revolute joint
    rows = [b for b in tr.blocks if b.name == "reparam"]
    g = out["g"]
    for b in rows:
        assert np.abs(g[b.start : b.start + b.size]).max() < 1e-15
    assert tr.layout.has_multipliers
    assert np.isclose(out["f"], sum(out[f"term:{c.name}"] for c in ALL_CRITERIA), rtol=1e-14)


def test_every_registered_criterion_is_exercised():
    # jerk of the coordinates is the second jerk problem below (terms are keyed by name);
    # the muscle criteria are checked on a muscle-driven model in tests/muscles
    torque_criteria = {name for name, c in CRITERIA.items() if not c.needs_muscles}
    assert {c.name for c in ALL_CRITERIA} == torque_criteria


def test_effort(evaluated):
    out = evaluated.out
    expected = 0.5 * DT * np.sum(CONTROLS**2)
    assert out["term:effort"] == pytest.approx(expected, rel=RTOL)


def test_torque_change(evaluated):
    out = evaluated.out
    expected = 0.5 * DT * np.sum((np.diff(CONTROLS[:, 0]) / DT) ** 2)
    assert out["term:torque_change"] == pytest.approx(expected, rel=RTOL)


def test_time(evaluated):
    out = evaluated.out
    assert out["term:time"] == pytest.approx(N * DT, rel=RTOL)


def test_throw_distance(evaluated):
    q, out = evaluated.q, evaluated.out
    r = DIRECTION / np.linalg.norm(DIRECTION)
    expected = -r @ (point(q[N], TIP) - point(q[N - 1], TIP)) / DT
    assert out["term:throw_distance"] == pytest.approx(expected, rel=RTOL)


def test_jerk_of_a_body_point_with_ghost_nodes(evaluated):
    q, out = evaluated.q, evaluated.out
    x = np.array([point(qn, TIP) for qn in q])
    padded = np.vstack([x[0], x[0], x, x[-1], x[-1]])  # at rest before and after the motion
    third = np.diff(padded, n=3, axis=0) / DT**3
    assert third.shape == (N + 2, 3)
    expected = 0.5 * DT * np.sum(third**2)
    assert out["term:jerk"] == pytest.approx(expected, rel=RTOL)


def test_jerk_effort_tie_break_is_a_term_of_its_own():
    weight = 3.5
    problem = pendulum_problem(
        [Criterion("jerk", 2.0, {"body": "rod", "point": TIP, "effort_weight": weight})]
    )
    tr = transcribe(problem)
    q = np.array([configuration(t) for t in THETA])
    x = tr.layout.pack({"q": q, "u": np.diff(THETA)[:, None], "c": CONTROLS})
    out = evaluate(tr, x)
    tie = weight * 0.5 * DT * np.sum(CONTROLS**2)
    assert out["term:jerk_effort_tie_break"] == pytest.approx(tie, rel=RTOL)
    # the jerk term stays the pure jerk; both carry the criterion's weight
    plain = transcribe(pendulum_problem([Criterion("jerk", 1.0, {"body": "rod", "point": TIP})]))
    assert out["term:jerk"] == pytest.approx(evaluate(plain, x)["term:jerk"], rel=RTOL)
    assert out["f"] == pytest.approx(2.0 * (out["term:jerk"] + tie), rel=1e-14)


def test_jerk_of_the_coordinates_with_ghost_nodes():
    problem = pendulum_problem([Criterion("jerk")])
    tr = transcribe(problem)
    q = np.array([configuration(t) for t in THETA])
    u = np.diff(THETA)
    x = tr.layout.pack({"q": q, "u": u[:, None], "c": CONTROLS})
    padded = np.concatenate([[0.0, 0.0], u, [0.0, 0.0]])
    second = np.diff(padded, n=2) / DT**2
    assert second.shape == (N + 2,)
    expected = 0.5 * DT * np.sum(second**2)
    assert evaluate(tr, x)["term:jerk"] == pytest.approx(expected, rel=RTOL)


def test_couple_of_the_revolute_multipliers_has_the_norm_of_lam1_lam2(evaluated):
    """couple = lam_1 n x c1 + lam_2 n x c2 with orthonormal n, c1, c2 (the child vectors
    rotate about n), so |couple|^2 = lam_1^2 + lam_2^2; and the chain agrees."""
    problem, q, lam = evaluated.problem, evaluated.q, evaluated.lam
    joint = problem.chain.joint_by_name["pivot"]
    rows = problem.chain.joint_constraint_rows()["pivot"]
    assert rows == slice(6, 11)  # after the rod's internal constraints
    qs, ls = ca.SX.sym("q", 12), ca.SX.sym("lam", problem.chain.n_constraints)
    force, couple = problem.chain.reactions(qs, ls)["pivot"]
    fn = ca.Function("reaction", [qs, ls], [force, couple])
    for n in range(1, N):
        R = rotation(THETA[n])
        c1, c2 = (R @ c for c in joint.child_vectors)
        basis = np.column_stack([AXIS, c1, c2])
        assert np.allclose(basis.T @ basis, np.eye(3), atol=1e-15)
        lam_phi, lam1, lam2 = lam[n - 1, rows][:3], *lam[n - 1, rows][3:]
        expected = lam1 * np.cross(AXIS, c1) + lam2 * np.cross(AXIS, c2)
        assert expected @ expected == pytest.approx(lam1**2 + lam2**2, rel=1e-14)
        F, C = (np.asarray(a).ravel() for a in fn(q[n], lam[n - 1]))
        assert np.allclose(F, -lam_phi, rtol=1e-14, atol=1e-14)
        assert np.allclose(C, expected, rtol=1e-13, atol=1e-13)


def test_joint_reaction(evaluated):
    problem, lam, out = evaluated.problem, evaluated.lam, evaluated.out
    rows = problem.chain.joint_constraint_rows()["pivot"]
    lam_j = lam[:, rows]  # interior nodes 1..N-1: (lam_phi (3), lam_1, lam_2)
    per_node = np.sum(lam_j[:, :3] ** 2, axis=1) + lam_j[:, 3] ** 2 + lam_j[:, 4] ** 2
    expected = 0.5 * DT * per_node.sum()
    assert out["term:joint_reaction"] == pytest.approx(expected, rel=RTOL)


def test_moment_of_inertia_about_the_pivot_is_P_M_P():
    J = np.diag(cylinder().inertia)
    I_pivot = AXIS @ J @ AXIS + MASS * np.sum(np.cross(AXIS, RHO_C) ** 2)  # parallel axes
    M = mass_matrix()
    for t in THETA:
        P = null_space(configuration(t))
        assert (P.T @ M @ P).item() == pytest.approx(I_pivot, rel=1e-14)


def test_kinetic_energy(evaluated):
    """T_n = (P^T p)^2 / (2 P^T M P), p = D2 Ld(q_n-1, q_n) + dt/2 B(q_n) tau_n-1."""
    q, out = evaluated.q, evaluated.out
    M = mass_matrix()
    grad_V = np.concatenate([-MASS * GRAVITY, np.zeros(9)])
    total = 0.0
    for n in range(1, N + 1):
        p = (
            M @ (q[n] - q[n - 1]) / DT
            - DT / 2 * grad_V
            + DT / 2 * torque_forces(q[n], CONTROLS[n - 1, 0])
        )
        P = null_space(q[n])
        total += (P.T @ p).item() ** 2 / (2 * (P.T @ M @ P).item())
    assert out["term:kinetic_energy"] == pytest.approx(DT * total, rel=RTOL)
