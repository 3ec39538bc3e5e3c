"""The DMOCC transcription checked without Ipopt: finite derivatives at the initial guess of
every shipped optimal control scenario, a forward simulation packed into the decision vector
satisfies the discrete equations of motion, the banded Jacobian, and a clear error for an
unknown criterion."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biooc.errors import BioocError, ScenarioError
from biooc.mechanics.simulate import diagnose, simulate_variational
from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.solve.driver import initial_guess
from biooc.transcription.criteria import CRITERIA
from biooc.transcription.dmocc import TranscriptionError, evaluate, transcribe
from biooc.transcription.problem import Criterion

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
# (scenario, criterion) of every shipped optimal control problem; None: the file's own
OPTIMAL_CONTROL = [
    ("reach", None),
    ("reach_mintime", None),
    ("finger_grasp", None),
    ("steering", None),
    ("steering", "joint_reaction"),
]
NODES = 8  # coarse grids: the derivative structure does not depend on N


def setup_of(name: str, criterion: str | None = None, nodes: int | None = NODES):
    loaded = load_scenario(SCENARIOS / f"{name}.yaml", criterion=criterion)
    spec = loaded.spec if nodes is None else loaded.spec.with_steps(nodes)
    return loaded, build_problem(spec)


def node_of_column(tr) -> np.ndarray:
    """Node of every decision variable; -1 for the free time step."""
    out = np.full(tr.layout.size, -2)
    for (name, node), block in tr.layout.blocks.items():
        out[block.slice] = -1 if name == "dt" else node
    assert (out > -2).all()
    return out


@pytest.mark.parametrize(
    ("name", "criterion"), OPTIMAL_CONTROL, ids=[f"{n}-{c or 'own'}" for n, c in OPTIMAL_CONTROL]
)
def test_derivatives_are_finite_at_the_initial_guess(name, criterion):
    loaded, setup = setup_of(name, criterion)
    tr = transcribe(setup.problem)
    x0, _ = initial_guess(setup, tr, loaded.spec.solver.initial_guess)
    assert np.isfinite(x0).all()
    # the derivative functions Ipopt gets (assembled per node function)
    fns = tr.nlp.functions()
    lam_value = np.random.default_rng(3).normal(size=tr.g.shape[0])
    _, J = fns["jac_g"](x0, tr.p_value)
    H = fns["hess_lag"](x0, tr.p_value, 1.0, lam_value)
    assert np.isfinite(np.asarray(J.nonzeros())).all()
    assert np.isfinite(np.asarray(H.nonzeros())).all()
    assert np.isfinite(evaluate(tr, x0)["g"]).all()


@pytest.fixture(scope="module")
def simulated_reach():
    """The reach arm simulated from its start posture at rest with piecewise-constant torques,
    and the reach problem without final conditions, with the scenario's dt."""
    _, setup = setup_of("reach", nodes=None)
    problem = setup.problem
    dt = problem.dt
    N = 10
    problem = replace(problem, n_steps=N, final_points=[], final_rest=False)
    # random torques sized to each axis's inertia (the axial rotations of the forearm and the
    # hand are light): the arm falls and swings by a few degrees per step
    per_axis = np.array([2.0, 2.0, 0.05, 1.0, 0.01, 0.05, 0.05])  # N m
    rng = np.random.default_rng(11)
    controls = rng.uniform(-1.0, 1.0, (N, problem.n_controls)) * per_axis
    S = problem.control_matrix()
    traj = simulate_variational(
        problem.chain,
        problem.q_init,
        np.zeros(problem.chain.n_dof),
        dt,
        N,
        lambda t: S @ controls[min(int(t / dt), N - 1)],
    )
    assert np.allclose(traj.tau, controls @ S.T, rtol=0, atol=0)
    return problem, traj, controls


def test_scenario_time_step_is_kept(simulated_reach):
    problem, traj, _ = simulated_reach
    assert problem.dt == pytest.approx(0.52 / 26, rel=1e-14)
    assert traj.dt == problem.dt


def test_a_simulated_motion_satisfies_the_transcription(simulated_reach):
    problem, traj, controls = simulated_reach
    tr = transcribe(problem)
    x = tr.layout.pack({"q": traj.q, "u": traj.u, "c": controls})
    g = evaluate(tr, x)["g"]
    names = {b.name for b in tr.blocks}
    assert {"reparam", "momentum_start", "del", "joint_limit"} <= names
    assert "momentum_end" not in names
    assert "final_point" not in names
    # the arm really moves, so the check is not satisfied by a trajectory at rest
    assert np.abs(traj.u).max() > 1e-3
    for b in tr.blocks:
        rows = g[b.start : b.start + b.size]
        if b.name in ("reparam", "momentum_start", "del"):
            assert np.abs(rows).max() <= 1e-10, (b.name, b.node, np.abs(rows).max())


def test_joint_limit_rows_are_the_joint_angles(simulated_reach):
    problem, traj, controls = simulated_reach
    tr = transcribe(problem)
    x = tr.layout.pack({"q": traj.q, "u": traj.u, "c": controls})
    g = evaluate(tr, x)["g"]
    angles = diagnose(problem.chain, traj).angles
    limited = [lim.joint for lim in problem.joint_limits]
    assert limited == ["elbow", "wrist"]
    blocks = [b for b in tr.blocks if b.name == "joint_limit"]
    assert len(blocks) == len(limited) * problem.n_steps
    # in the order of the transcription: per limited joint, nodes 1..N
    for k, b in enumerate(blocks):
        joint, node = limited[k // problem.n_steps], b.node
        expected = np.asarray(angles[joint]).reshape(problem.n_steps + 1, -1)[node]
        assert np.allclose(g[b.start : b.start + b.size], expected, rtol=0, atol=1e-14)


@pytest.mark.parametrize(
    ("name", "criterion"),
    [("reach", None), ("reach_mintime", None), ("steering", "joint_reaction")],
    ids=["fixed-dt", "free-dt", "lifted-multipliers"],
)
def test_del_rows_couple_neighbouring_nodes_only(name, criterion):
    _, setup = setup_of(name, criterion, nodes=6)
    tr = transcribe(setup.problem)
    sp = ca.jacobian(tr.g, tr.x).sparsity()
    rows, cols = (np.asarray(a) for a in sp.get_triplet())
    nodes = node_of_column(tr)
    del_blocks = [b for b in tr.blocks if b.name == "del"]
    assert [b.node for b in del_blocks] == list(range(1, tr.n_steps))
    for b in del_blocks:
        in_block = (rows >= b.start) & (rows < b.start + b.size)
        used = set(nodes[cols[in_block]].tolist())
        allowed = {b.node - 1, b.node, b.node + 1} | ({-1} if tr.layout.free_time else set())
        assert used <= allowed, (b.node, used)
        # each of the three configurations really enters
        assert {b.node - 1, b.node, b.node + 1} <= used
        if tr.layout.free_time:
            assert -1 in used


def test_unknown_criterion_names_the_known_ones():
    _, setup = setup_of("reach")
    problem = replace(setup.problem, criteria=[Criterion("nonsense")])
    with pytest.raises(TranscriptionError) as info:
        transcribe(problem)
    message = str(info.value)
    assert "'nonsense'" in message
    assert isinstance(info.value, BioocError)
    assert info.value.exit_code == 2
    for name in CRITERIA:
        assert name in message


def test_unknown_criterion_option_is_an_error():
    _, setup = setup_of("reach")
    problem = replace(setup.problem, criteria=[Criterion("effort", 1.0, {"body": "hand"})])
    with pytest.raises(TranscriptionError, match="unknown options"):
        transcribe(problem)


def test_unknown_criterion_in_the_scenario_loader_names_the_known_ones():
    with pytest.raises(ScenarioError) as info:
        load_scenario(SCENARIOS / "reach.yaml", criterion="nonsense")
    message = str(info.value)
    assert "nonsense" in message
    for name in CRITERIA:
        assert name in message


def test_final_point_of_a_two_dof_arm_enters_as_full_rank_normal_equations():
    """arm26 (2 dof) and a 3-D target: the three equations x(q_N) = target have a Jacobian
    of rank 2 in the minimal velocities, so the block holds their 2 normal equations instead.
    They vanish where the target is reached (the inverse kinematics' posture), their Jacobian
    there has full row rank, and away from it they are no longer zero."""
    _, setup = setup_of("arm26_reach", nodes=4)
    problem = setup.problem
    tr = transcribe(problem)
    (block,) = [b for b in tr.blocks if b.name == "final_point"]
    assert block.size == problem.chain.n_dof == 2
    x0, _ = initial_guess(setup, tr, "interpolation")
    rows = slice(block.start, block.start + block.size)
    g = np.asarray(tr.function("g", [tr.g])(x0, tr.p_value)).ravel()
    assert np.abs(g[rows]).max() < 1e-12
    chain, fp = problem.chain, problem.final_points[0]
    q_n = np.asarray(x0[tr.layout.slice("q", problem.n_steps)]).ravel()
    assert np.abs(chain.body_point_numeric(q_n, fp.body, fp.point) - fp.target).max() < 1e-9
    th = ca.SX.sym("theta", chain.n_dof)
    offsets = chain.body_point(chain.configuration(th), fp.body, fp.point) - fp.target
    theta_n = np.asarray(chain.minimal_coordinates_function()(q_n)).ravel()
    J = ca.Function("J", [th], [ca.jacobian(offsets, th)])
    assert np.linalg.matrix_rank(np.asarray(J(theta_n)), tol=1e-9) == 2  # 3 rows, rank 2
    jac_fn = ca.Function("final_rows_jacobian", [tr.x, tr.p], [ca.jacobian(tr.g[rows], tr.x)])
    jac = jac_fn(x0, tr.p_value)
    assert np.linalg.matrix_rank(np.asarray(ca.DM(jac).full()), tol=1e-9) == 2
    x1 = np.array(x0, float).ravel()
    x1[tr.layout.slice("q", problem.n_steps)] = np.asarray(
        chain.configuration_function()(theta_n + np.array([0.1, -0.2]))
    ).ravel()
    g1 = np.asarray(tr.function("g", [tr.g])(x1, tr.p_value)).ravel()
    assert np.abs(g1[rows]).max() > 1e-4


def test_a_final_target_on_the_circle_replaces_the_circle_at_the_last_node():
    """Steering's final target lies on the wheel's rim, so the three final point equations
    imply the circle's two at node N. With both, the equality Jacobian of node N has 5 rows
    of rank 3: the multipliers are not unique (LICQ fails) and Ipopt wandered (round-off
    starts of 1e-9 ran 3000 iterations). The circle then holds at nodes 1..N-1 only, the
    equality rows at the guess have full row rank, and a target moved off the rim keeps
    the circle at node N (the problem is then infeasible, as it should be)."""
    from biooc.pipeline import Pipeline

    _, setup = setup_of("steering", nodes=6)
    problem, N = setup.problem, 6
    tr = transcribe(problem)
    assert sum(b.size for b in tr.blocks if b.name == "circle") == 2 * (N - 1)
    # the node functions stay reusable (compare evaluates its other criteria with them)
    assert tr.nodes.reparam is not None
    x0, _ = initial_guess(setup, tr, "interpolation")
    eq = np.flatnonzero(tr.lbg == tr.ubg)
    jac = ca.Function("equality_jacobian", [tr.x, tr.p], [ca.jacobian(tr.g, tr.x)])(x0, tr.p_value)
    lb, ub = tr.lbx, tr.ubx
    free = np.flatnonzero(lb < ub)  # the fixed initial configuration is not a variable
    rows = np.asarray(ca.DM(jac).full())[np.ix_(eq, free)]
    assert np.linalg.matrix_rank(rows, tol=1e-9) == eq.size
    fp = problem.final_points[0]
    moved = replace(fp, target=fp.target + np.array([0.0, 0.01, 0.0]))  # 1 cm off the plane
    off = replace(problem, final_points=[moved])
    assert sum(b.size for b in transcribe(off).blocks if b.name == "circle") == 2 * N
    pipe = Pipeline()
    _, built = pipe.transcription(problem)
    _, built_off = pipe.transcription(off)
    assert built and built_off  # a different structure, not a view with other targets


def test_a_target_off_a_two_dof_arms_reach_ends_final_point_missed():
    """The normal equations also hold where the hand is nearest to an unreachable target: a
    target 1 mm off the surface the hand can reach (along its normal at the target posture)
    is missed by 1 mm, and the solve says Final_Point_Missed instead of success (the guess's
    inverse kinematics refuses such a target, so the start here is the reachable one's)."""
    from biooc.solve.driver import FINAL_POINT_MISSED, PreviousSolve, solve_problem, solver_options

    loaded, setup = setup_of("arm26_reach", nodes=10)
    problem = setup.problem
    chain, fp = problem.chain, problem.final_points[0]
    tr = transcribe(problem)
    x0, _ = initial_guess(setup, tr, "interpolation")
    q = tr.layout.stack(x0, "q")
    th = ca.SX.sym("theta", chain.n_dof)
    J = ca.Function("J", [th], [ca.jacobian(chain.body_point(chain.configuration(th), fp.body,
                                                              fp.point), th)])  # fmt: skip
    Jn = np.asarray(J(np.asarray(chain.minimal_coordinates_function()(q[-1])).ravel()))
    normal = np.cross(Jn[:, 0], Jn[:, 1])
    moved = replace(fp, target=fp.target + 1e-3 * normal / np.linalg.norm(normal))
    off = replace(setup, problem=replace(problem, final_points=[moved]))
    start = PreviousSolve(Path("the reachable guess"), q, problem.dt * np.arange(q.shape[0]))
    motion = solve_problem(off, solver_options(loaded.spec), init=start)
    assert motion.result.status == FINAL_POINT_MISSED and not motion.result.success
    hand = chain.body_point_numeric(motion.trajectory.q[-1], fp.body, fp.point)
    assert np.linalg.norm(hand - moved.target) == pytest.approx(1e-3, rel=0.02)
    assert np.abs(hand - fp.target).max() < 1e-4  # the nearest reachable point: the old target
