"""Muscle-driven optimal control, Maas (2014) ch. 6, 7 and sec. 9.2, through the scenario, the
transcription, the solver and the result file: the muscle criteria on a hand-computable decision
vector, the muscle quantities of a solved arm_lift against a recomputation, and coarse solves of
every muscle scenario (success, the first-order conditions, the structure, the objective within a
margin of the best known).

Every independent computation uses the plain numpy geometry of
:mod:`tests.muscles.numpy_muscles`, read from the scenario document itself.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

import casadi as ca
import h5py
import numpy as np
import pytest

from biooc.muscles.actuation import MuscleSet
from biooc.pipeline import write_motion
from biooc.scenario.build import build_problem
from biooc.solve.driver import solve_problem, solver_options
from biooc.transcription.dmocc import evaluate, transcribe
from biooc.transcription.guess import increments_from_configurations
from biooc.transcription.problem import Criterion
from tests.muscles.numpy_muscles import (
    ARM_LIFT,
    SCENARIOS,
    NumpyMuscle,
    chain_function,
    configuration_function,
    hill_forces,
    lengths,
    load_line,
    numpy_muscles,
)
from tests.optimum import assert_first_order_conditions, assert_no_worse_than_best_known

SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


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
    setup = build_problem(loaded.spec.with_steps(N_SMALL))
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
#
# Measured again on 2026-12-24 with the paths in joint space (biooc.muscles.joint_space:
# the same equations on the constraint manifold, other iterates before convergence), both
# multi-starts (`--problems arm_lift-line,...,shotput-line`): "joint space" below. The best
# known values stay the lowest ever found (the same problems, the same local optima).
COARSE = {
    # (scenario, variant): (nodes, best-known objective, unit, margin)
    # 13 starts 11.699-17.866 (best: seed 10); the guess 17.865918 always (+53 %); joint
    # space: 11.699-17.866 (seed 10), the guess and all round-off starts 15.9247 (+36 %)
    ("arm_lift", None): (10, 11.698745425844352, "N^2 m^2 s + s", 0.60),
    # 110.07-194.91 (round-off seeds 1, 7, 9, 10, 11, as recorded at 4291bd6); the guess
    # 110.0717-111.4515 (+1.3 %); joint space: 110.63-176.23, the guess and round-off
    # starts 110.0717-111.7652 (+1.5 %)
    ("weight_lift", None): (10, 110.07165878288161, "N^2 m^2 s + s", 0.05),
    # With the variant's monotone barrier update (Ipopt's mu_strategy; at 16 nodes, where
    # the adaptive one reached 212.95-313.63, it stops at 3000 iterations from the guess), 20
    # nodes, measured on 2026-12-23 (fourth session): 11 of 13 starts succeed at 80.99-122.82
    # (best: seed 5; seeds 4 and 9 stop at 3000 iterations); the guess 84.215 (+4.0 %), and
    # the 12 round-off starts 84.215 (8), 85.07, 86.25, 87.38 and 89.92 (+11 %); joint
    # space: 82.70-101.28 (seed 4 at 3000 iterations), the guess 84.215 and the round-off
    # starts 84.215-89.911 (+11 %)
    ("weight_lift", "mass_10"): (20, 80.98676263051749, "N^2 m^2 s + s", 0.15),
    # 2.783-12.086 (seed 7); the guess 5.751-6.112 (+120 %); joint space: 5.630-6.427 (seed
    # 6 at 3000 iterations), the guess 6.4273 and the round-off starts 5.5798-6.4273 (+131 %)
    ("shelf", None): (10, 2.783492204136298, "N^2 m^2 s + s", 1.40),
    # -14.156 to -9.048 m/s (seeds 7, 8); the guess -11.971 (both kernels, both
    # transcriptions, 7 of 12 round-off starts), -14.156 (4) and -10.993 (+22 %); joint
    # space: -14.156 to -10.993, the guess -14.156, the round-off starts down to -10.993
    ("throw", None): (10, -14.156044552440992, "m/s", 0.30),
    # -4.452 to -3.162 m/s (seed 10; seeds 1, 3, 6, 8 fail); the guess -4.364 to -4.221 (+5 %);
    # joint space: -4.452 to -3.162 (seeds 1, 3, 6, 8, 9 fail), the guess -4.3644 and the
    # round-off starts -4.3644/-4.3642 (+2 %)
    ("shotput", None): (12, -4.45187642266993, "m/s", 0.10),
}


@cache
def coarse(name: str, variant: str | None):
    """(loaded, setup, motion) of a coarse solve, solved once per session."""
    loaded = load_line(SCENARIOS / f"{name}.yaml", variant=variant)
    setup = build_problem(loaded.spec.with_steps(COARSE[(name, variant)][0]))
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
