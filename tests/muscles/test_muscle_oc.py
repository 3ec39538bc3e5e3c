"""Muscle-driven optimal control, Maas (2014) ch. 6, 7 and sec. 9.2: the muscle criteria on a
hand-computable decision vector, the discrete muscle force -F dl/dq, the muscle quantities
of a solved arm_lift against a recomputation, and coarse solves of every muscle scenario
(success, the first-order conditions, the structure, the objective within a margin of the
best known).

Every independent computation uses the plain numpy geometry below, read from the scenario
document itself (not from the model objects built from it): the straight line between the
attachment points, an attachment with ``joint`` sitting in that joint's frame
(n1, n2 x n1, n2), which follows flexion but not pronation, (9.9).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

import casadi as ca
import h5py
import numpy as np
import pytest

from biooc.muscles import hill
from biooc.muscles.actuation import MuscleSet
from biooc.pipeline import write_motion
from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.solve.driver import solve_problem, solver_options
from biooc.transcription.dmocc import evaluate, transcribe
from biooc.transcription.guess import increments_from_configurations
from biooc.transcription.problem import Criterion
from tests.optimum import assert_first_order_conditions, assert_no_worse_than_best_known

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
ARM_LIFT = SCENARIOS / "arm_lift.yaml"
SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


# -- plain numpy geometry of the muscles, from the scenario document --------------------------
def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


@dataclass(frozen=True)
class NumpyAttachment:
    """An attachment point: body index and components; with a joint frame, the parent's
    index and first axis (n1, parent components) and the child axis (n2, body components)."""

    body: int
    point: np.ndarray
    parent: int | None = None
    n1: np.ndarray | None = None
    n2: np.ndarray | None = None

    def frame(self, q: np.ndarray) -> np.ndarray:
        """(3, 3) columns: the basis in which ``point`` is given."""
        qb = q[12 * self.body : 12 * self.body + 12]
        R = qb[3:].reshape(3, 3).T  # columns d1, d2, d3
        if self.parent is None:
            return R
        qp = q[12 * self.parent : 12 * self.parent + 12]
        n1 = qp[3:].reshape(3, 3).T @ self.n1
        n2 = R @ self.n2
        return np.column_stack([n1, np.cross(n2, n1), n2])

    def position(self, q: np.ndarray) -> np.ndarray:
        return q[12 * self.body : 12 * self.body + 3] + self.frame(q) @ self.point

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """d position / dq, (3, 12K), by hand."""
        J = np.zeros((3, q.size))
        k, p = self.body, self.point
        J[:, 12 * k : 12 * k + 3] = np.eye(3)
        if self.parent is None:
            for i in range(3):
                J[:, 12 * k + 3 + 3 * i : 12 * k + 6 + 3 * i] = p[i] * np.eye(3)
            return J
        e1, _, e3 = self.frame(q).T
        # x = phi + p0 n1 + p1 (n2 x n1) + p2 n2, n1 = sum a_i d_i(parent), n2 = sum b_i d_i
        dx_dn1 = p[0] * np.eye(3) + p[1] * skew(e3)
        dx_dn2 = p[2] * np.eye(3) - p[1] * skew(e1)
        for i in range(3):
            pj = 12 * self.parent + 3 + 3 * i
            J[:, pj : pj + 3] += self.n1[i] * dx_dn1
            J[:, 12 * k + 3 + 3 * i : 12 * k + 6 + 3 * i] += self.n2[i] * dx_dn2
        return J


@dataclass(frozen=True)
class NumpyMuscle:
    name: str
    origin: NumpyAttachment
    insertion: NumpyAttachment
    parameters: hill.MuscleParameters

    def line(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """Length (m) and unit vector from origin to insertion."""
        d = self.insertion.position(q) - self.origin.position(q)
        length = float(np.linalg.norm(d))
        return length, d / length

    def length(self, q: np.ndarray) -> float:
        return self.line(q)[0]

    def length_gradient(self, q: np.ndarray) -> np.ndarray:
        """dl/dq (12K,) by hand: e . (dx_i/dq - dx_o/dq)."""
        _, e = self.line(q)
        return e @ (self.insertion.jacobian(q) - self.origin.jacobian(q))


def load_line(path, variant: str | None = None):
    """A shipped muscle scenario with straight-line paths (``model.muscle_path: line``): this
    file checks the transcription against an independent numpy model of straight muscles (the
    smooth paths are checked in test_smooth_path.py)."""
    loaded = load_scenario(path, variant=variant)
    loaded.spec.model.muscle_path = "line"
    return loaded


def numpy_muscles(spec) -> list[NumpyMuscle]:
    """The muscles of a scenario's model section: geometry and Hill parameters (PCSA m^2)."""
    bodies = [b.name for b in spec.model.bodies]
    joints = {j.name: j for j in spec.model.joints}

    def attachment(a) -> NumpyAttachment:
        point = np.asarray(a.point, float)
        if a.joint is None:
            return NumpyAttachment(bodies.index(a.body), point)
        j = joints[a.joint]
        assert j.type == "cardan" and j.child == a.body
        n1, n2 = (np.asarray(v, float) / np.linalg.norm(v) for v in j.axes)
        return NumpyAttachment(bodies.index(a.body), point, bodies.index(j.parent), n1, n2)

    out = []
    for m in spec.model.muscles:
        assert (getattr(spec.model, "muscle_path", None) or m.path) == "line"
        extra = {} if m.v_max is None else {"v_max": m.v_max}
        parameters = hill.MuscleParameters(
            name=m.name,
            l_opt=m.l_opt,
            l_min_ratio=m.l_min_ratio if m.l_min_ratio is not None else hill.L_MIN_RATIO,
            F_max=m.f_max,
            PCSA=m.pcsa_cm2 * 1e-4,
            k_p=m.k_p,
            **extra,
        )
        out.append(NumpyMuscle(m.name, attachment(m.origin), attachment(m.insertion), parameters))
    return out


def lengths(muscles: list[NumpyMuscle], q: np.ndarray) -> np.ndarray:
    """(n_nodes, n_muscles) for q (n_nodes, 12K)."""
    return np.array([[m.length(qn) for m in muscles] for qn in np.atleast_2d(q)])


def hill_forces(muscles, q: np.ndarray, act: np.ndarray, dt: float):
    """Tension F_n (6.19) with l = l(q_n), v = (l(q_n+1) - l(q_n))/dt; also v, fl, fv."""
    L = lengths(muscles, q)
    V = np.diff(L, axis=0) / dt
    F, fl, fv = np.zeros_like(V), np.zeros_like(V), np.zeros_like(V)
    for n in range(V.shape[0]):
        for k, m in enumerate(muscles):
            p = m.parameters
            F[n, k] = float(hill.muscle_force(act[n, k], L[n, k], V[n, k], p))
            fl[n, k] = float(hill.force_length(L[n, k], p.l_opt, p.l_min))
            fv[n, k] = float(hill.force_velocity(V[n, k], p.v_max, p.gamma, p.B1, p.B2, p.B3))
    return F, L, V, fl, fv


def configuration_function(chain) -> ca.Function:
    th = ca.SX.sym("theta", chain.n_dof)
    return ca.Function("configuration", [th], [chain.configuration(th)])


def chain_function(chain, name: str) -> ca.Function:
    qs = ca.SX.sym("q", chain.n_q)
    return ca.Function(name, [qs], [getattr(chain, name)(qs)])


# -- the muscle criteria on a hand-computable decision vector ---------------------------------
N_SMALL = 6
MUSCLE_CRITERIA = ("activation", "activation_change", "muscle_force", "muscle_stress")
RTOL = 1e-10
# end posture of a smooth motion from hanging: shoulder (X-Y-Z), elbow (flexion, pronation),
# wrist; the elbow flexes 70 deg and pronates 30 deg, so every muscle changes length
THETA_END = np.array([0.3, -0.2, 0.1, 1.22, 0.52, 0.2, -0.1])


@dataclass
class Packed:
    """The arm_lift problem (N = 6, only the muscle criteria) at a chosen decision vector."""

    problem: object
    muscles: list[NumpyMuscle]
    q: np.ndarray
    act: np.ndarray
    out: dict
    g_reparam: np.ndarray


@pytest.fixture(scope="module")
def packed() -> Packed:
    loaded = load_line(ARM_LIFT)
    setup = build_problem(loaded.spec, steps=N_SMALL)
    problem = replace(setup.problem, criteria=[Criterion(c) for c in MUSCLE_CRITERIA])
    tr = transcribe(problem)
    conf = configuration_function(problem.chain)
    s = np.linspace(0.0, 1.0, N_SMALL + 1)
    s = s - np.sin(2 * np.pi * s) / (2 * np.pi)
    q = np.array([np.asarray(conf(si * THETA_END)).ravel() for si in s])
    u = increments_from_configurations(problem, q)
    rng = np.random.default_rng(11)
    controls = rng.normal(size=(N_SMALL, problem.n_controls))
    act = rng.uniform(0.05, 0.95, size=(N_SMALL, problem.n_muscles))
    x = tr.layout.pack({"q": q, "u": u, "c": controls, "a": act})
    out = evaluate(tr, x)
    rows = [b for b in tr.blocks if b.name == "reparam"]
    g_reparam = np.concatenate([out["g"][b.start : b.start + b.size] for b in rows])
    return Packed(problem, numpy_muscles(loaded.spec), q, act, out, g_reparam)


def test_packed_vector_is_consistent_and_numpy_lengths_equal_the_model(packed):
    assert np.abs(packed.g_reparam).max() <= 1e-13  # the increments reproduce q
    ms = MuscleSet(packed.problem.chain, packed.problem.muscles)
    assert ms.names == [m.name for m in packed.muscles]
    model = np.array([np.asarray(ms.lengths(qn)).ravel() for qn in packed.q])
    L = lengths(packed.muscles, packed.q)
    assert np.allclose(model, L, rtol=1e-13, atol=0)
    # the motion really changes every muscle's length (velocities outside the fv blend)
    assert np.all(np.abs(np.diff(L, axis=0)).max(axis=0) > 1e-3)
    terms = sum(packed.out[f"term:{c}"] for c in MUSCLE_CRITERIA)
    assert packed.out["f"] == pytest.approx(terms, rel=1e-14)


def test_activation(packed):
    dt = packed.problem.dt
    expected = 0.5 * dt * np.sum(packed.act**2)
    assert packed.out["term:activation"] == pytest.approx(expected, rel=RTOL)


def test_activation_change(packed):
    dt = packed.problem.dt
    expected = 0.5 * dt * np.sum((np.diff(packed.act, axis=0) / dt) ** 2)
    assert packed.out["term:activation_change"] == pytest.approx(expected, rel=RTOL)


def test_muscle_force_and_stress(packed):
    dt = packed.problem.dt
    F = hill_forces(packed.muscles, packed.q, packed.act, dt)[0]
    assert np.all(F > 0)
    pcsa = np.array([m.parameters.PCSA for m in packed.muscles])
    assert packed.out["term:muscle_force"] == pytest.approx(0.5 * dt * np.sum(F**2), rel=RTOL)
    expected = 0.5 * dt * np.sum((F / pcsa) ** 2)
    assert packed.out["term:muscle_stress"] == pytest.approx(expected, rel=RTOL)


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
    problem = build_problem(loaded.spec, steps=N_SMALL).problem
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


# -- coarse solves -----------------------------------------------------------------------------
# Coarse grids (straight-line paths) and the best-known objective of each; not converged in N.
# A fixed dt is kept under --nodes, so fewer nodes mean a shorter motion: arm_lift at 8 nodes
# (0.16 s), weight_lift mass_10 below 14 nodes and shotput below 12 end infeasible (or at the
# iteration limit).
#
# The muscle problems have many local optima, and round-off (CPU, BLAS kernel, package
# versions) decides which one Ipopt reaches from the scenario's own guess: no golden optimum.
# The tests assert success, the first-order conditions, the structure, and an objective no
# worse than best + margin * |best|.
#
# Best known: the lowest objective of `python -m biooc.bench --multistart 13` (seed 0 the
# scenario's guess, seeds 1-12 perturbed by 0.1; biooc.bench.multistart) and of
# `python -m biooc.bench --multistart 13 --perturbation 1e-9` (seeds 1-12 perturbed at about
# round-off, standing in for other machines; a pessimistic stand-in: they take other paths
# far more often than the BLAS kernels do), run on 2026-12-17 at 8cf5843 (flat SX
# transcription; casadi 3.8.2, Ipopt 3.14.19, MUMPS; AMD EPYC, the casadi wheel's OpenBLAS).
# The guess alone (seed 0) was also solved with OPENBLAS_CORETYPE=Prescott and with the mapped
# transcription at 757d652 (both kernels), and these tests recorded it at 4291bd6 on another
# machine. The throws' round-off starts were run at 757d652 with the guess's objective
# scaling (as the bench keeps it for round-off starts: their speed vanishes at the guess).
# The margin admits, with room, every objective the guess led to in these runs and the 12
# round-off starts ("the guess" below); the scenario's guess lands far from the best for
# arm_lift and shelf, which only the 0.1 perturbations found.
COARSE = {
    # (scenario, variant): (nodes, best-known objective, unit, margin)
    # 13 starts 11.699-17.866 (best: seed 10); the guess 17.865918 always (+53 %)
    ("arm_lift", None): (10, 11.698745425844352, "N^2 m^2 s + s", 0.60),
    # 110.07-194.91 (round-off seeds 1, 7, 9, 10, 11, as recorded at 4291bd6); the guess
    # 110.0717-111.4515 (+1.3 %)
    ("weight_lift", None): (10, 110.07165878288161, "N^2 m^2 s + s", 0.05),
    # 212.95-313.63 (seed 12); the guess 214.05-257.52 (+21 %: 257.5 recorded at 4291bd6,
    # 227.45 and 227.58 with the two kernels here, 257.11 from a round-off start)
    ("weight_lift", "mass_10"): (16, 212.95043646844547, "N^2 m^2 s + s", 0.30),
    # 2.783-12.086 (seed 7); the guess 5.751-6.112 (+120 %)
    ("shelf", None): (10, 2.783492204136298, "N^2 m^2 s + s", 1.30),
    # -14.156 to -9.048 m/s (seeds 7, 8); the guess -11.971 (both kernels, both
    # transcriptions, 7 of 12 round-off starts), -14.156 (4) and -10.993 (+22 %)
    ("throw", None): (10, -14.156044552440992, "m/s", 0.30),
    # -4.452 to -3.162 m/s (seed 10; seeds 1, 3, 6, 8 fail); the guess -4.364 to -4.221 (+5 %)
    ("shotput", None): (12, -4.45187642266993, "m/s", 0.10),
}


@cache
def coarse(name: str, variant: str | None):
    """(loaded, setup, motion) of a coarse solve, solved once per session."""
    loaded = load_line(SCENARIOS / f"{name}.yaml", variant=variant)
    setup = build_problem(loaded.spec, steps=COARSE[(name, variant)][0])
    motion = solve_problem(
        setup,
        solver_options(loaded.spec),
        guess=loaded.spec.solver.initial_guess,
        feasibility_first=loaded.spec.solver.feasibility_first,
    )
    r = motion.result
    print(f"{name}/{variant}: {r.status}, {r.iterations} iterations, objective {r.objective!r}")
    return loaded, setup, motion


@pytest.fixture(params=list(COARSE), ids=lambda k: "-".join(x for x in k if x))
def solved(request):
    return (request.param, *coarse(*request.param))


def test_ipopt_succeeds(solved):
    key, _, _, motion = solved
    assert motion.result.status in SUCCESS, key


def test_first_order_conditions_hold(solved):
    key, _, _, motion = solved
    assert_first_order_conditions(motion, "-".join(x for x in key if x))


def test_objective_is_no_worse_than_the_best_known(solved):
    key, _, _, motion = solved
    _, best, _, margin = COARSE[key]
    assert_no_worse_than_best_known(motion.result.objective, best, margin, str(key))
    weights = {c.name: c.weight for c in motion.problem.criteria}
    total = sum(weights[k] * v for k, v in motion.result.terms.items())
    assert total == pytest.approx(motion.result.objective, rel=1e-12)


def test_structure_is_preserved_on_the_stored_trajectory(solved):
    key, _, setup, motion = solved
    d = motion.diagnostics
    L = np.abs(d.angular_momentum).max()
    assert L > 0
    assert d.max_momentum_residual <= 1e-9 * L, key
    assert d.max_constraint_residual <= 1e-12, key
    if setup.problem.final_points:
        assert motion.final_point_error <= 1e-8, key
    act = np.array([s["activation"] for s in motion.muscles.values()])
    assert act.min() >= 0.0 and act.max() <= 1.0, key
    F = np.array([s["force"] for s in motion.muscles.values()])
    assert F.min() >= 0.0, key


@pytest.mark.parametrize("name", ["throw", "shotput"])
def test_throw_constraints_and_objective_from_the_stored_hand(name, tmp_path):
    loaded, setup, motion = coarse(name, None)
    v = motion.recovered_violations
    assert v["half_space"] <= 1e-9
    assert v["director"] <= 1e-9
    path = write_motion(tmp_path / f"{name}.h5", loaded, setup, motion)
    with h5py.File(path, "r") as f:
        x = np.asarray(f["bodies/hand/com"])
        dt = float(f["time_step"][()])
    r = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    expected = -r @ (x[-1] - x[-2]) / dt
    assert expected < 0  # the ball leaves forwards and upwards
    assert motion.result.objective == pytest.approx(expected, rel=1e-10)


# -- the stored muscle quantities of arm_lift --------------------------------------------------
@pytest.fixture(scope="module")
def arm_lift_file(tmp_path_factory) -> tuple[Path, object, list[NumpyMuscle]]:
    loaded, setup, motion = coarse("arm_lift", None)
    path = write_motion(tmp_path_factory.mktemp("arm_lift") / "arm_lift.h5", loaded, setup, motion)
    return path, motion, numpy_muscles(loaded.spec)


def test_discrete_momentum_balance_with_muscle_forces(arm_lift_file):
    """The forced DEL (4.14) with the muscle impulses (6.23)-(6.24) recomputed in numpy holds
    on the stored trajectory, at rest at both ends (A.12), (A.20)."""
    path, motion, muscles = arm_lift_file
    chain = motion.problem.chain
    with h5py.File(path, "r") as f:
        q = np.asarray(f["q"])
        dt = float(f["time_step"][()])
        act = np.array([np.asarray(f[f"muscles/{m.name}/activation"]) for m in muscles]).T
    tau = motion.trajectory.tau
    F = hill_forces(muscles, q, act, dt)[0]
    N = q.shape[0] - 1
    M = chain.mass_matrix
    weight = np.concatenate([np.r_[b.mass * chain.gravity, np.zeros(9)] for b in chain.bodies])
    null_space = chain_function(chain, "null_space")
    qs, ts = ca.SX.sym("q", chain.n_q), ca.SX.sym("tau", chain.n_dof)
    joint_forces = ca.Function("B_tau", [qs, ts], [chain.joint_forces(qs, ts)])

    def W(n):
        return -np.array([m.length_gradient(q[n]) for m in muscles]).T

    def d1(n):  # D1 Ld(q_n, q_n+1)
        return -M @ (q[n + 1] - q[n]) / dt + dt / 2 * weight

    def d2(n):  # D2 Ld(q_n-1, q_n)
        return M @ (q[n] - q[n - 1]) / dt + dt / 2 * weight

    def forces(n, intervals):
        total = np.zeros(chain.n_q)
        for i in intervals:
            total += dt / 2 * np.asarray(joint_forces(q[n], tau[i])).ravel()
            total += dt / 2 * W(n) @ F[i]
        return total

    residuals = [d1(0) + forces(0, [0])]
    residuals += [d2(n) + d1(n) + forces(n, [n - 1, n]) for n in range(1, N)]
    residuals.append(d2(N) + forces(N, [N - 1]))
    reduced = np.array([np.asarray(null_space(q[n])).T @ r for n, r in enumerate(residuals)])
    momentum = max(np.abs(M @ (q[n + 1] - q[n]) / dt).max() for n in range(N))
    muscle = max(np.abs(dt / 2 * W(n) @ F[n]).max() for n in range(N))
    assert muscle > 1e-3 * momentum  # the muscles matter in the balance
    assert np.abs(reduced).max() <= 1e-9 * momentum


def test_stored_muscles_group_equals_a_recomputation(arm_lift_file):
    path, motion, muscles = arm_lift_file
    with h5py.File(path, "r") as f:
        q = np.asarray(f["q"])
        dt = float(f["time_step"][()])
        group = f["muscles"]
        assert sorted(group) == sorted(m.name for m in muscles)
        stored = {m.name: {k: np.asarray(v) for k, v in group[m.name].items()} for m in muscles}
    act = np.array([stored[m.name]["activation"] for m in muscles]).T
    assert act.shape == (q.shape[0] - 1, len(muscles))
    assert np.allclose(act, motion.transcription.layout.stack(motion.result.x, "a"), 0, 0)
    F, L, V, fl, fv = hill_forces(muscles, q, act, dt)
    for k, m in enumerate(muscles):
        s = stored[m.name]
        assert np.allclose(s["force"], F[:, k], rtol=1e-10, atol=1e-9), m.name
        assert np.allclose(s["length"], L[:, k], rtol=1e-12, atol=0), m.name
        assert np.allclose(s["velocity"], V[:, k], rtol=1e-10, atol=1e-12), m.name
        assert np.allclose(s["fl"], fl[:, k], rtol=1e-10, atol=0), m.name
        assert np.allclose(s["fv"], fv[:, k], rtol=1e-10, atol=0), m.name
        e = np.array([m.line(qn)[1] for qn in q])
        assert np.allclose(s["direction_origin"], e, rtol=0, atol=1e-12), m.name
        assert np.allclose(s["direction_insertion"], -e, rtol=0, atol=1e-12), m.name
        assert set(s["path_kind"]) == {b"line"}, m.name
