"""Coarse-grid solves of every shipped optimal control scenario: Ipopt's status, the
structure the optimum preserves on the stored (re-projected) trajectory, and the optimal
objective as a golden scalar. Also warm starts, the feasibility-first mode and
non-convergence as a result."""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from biooc.run import write_motion
from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.solve.driver import solve_problem, solver_options

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"

# Coarse-grid optima: the objective at Ipopt's solution (tol 1e-8, the scenario's own
# criterion) at the node counts below. Regression values of these coarse grids, not
# converged-in-N values; obtained by running this module once (biooc 0.1.0 at 4d917d2,
# casadi 3.8.2, Ipopt 3.14.19 with MUMPS 5.8.2). reach_mintime is the most sensitive: before
# constr_viol_tol and bound_relax_factor were tightened it found 0.101416 s.
COARSE = {
    # name: (nodes, best known objective, unit, margin). Best known: the lowest objective
    # of the plain start over the runs recorded so far (flat SX transcription at 8cf5843 and
    # the mapped one at 757d652, this machine's default BLAS path); not yet a multi-start
    # value. Non-convex problems: another machine may land in another local optimum, so the
    # objective is held to "no worse than best known + margin" (reach_mintime: 0.101416 and
    # 0.101474 were found; finger_grasp: 8.5432e-06 and 8.5449e-06).
    "reach": (10, 1.5795526523532393, "N^2 m^2 s", 0.01),
    "reach_mintime": (10, 0.10141626795551242, "s", 0.01),
    "finger_grasp": (8, 8.543194872642174e-06, "N^2 m^2 s", 0.01),
    "steering": (10, 11.121324977656077, "N^2 m^2 s", 0.01),
}


def solve(name: str, nodes: int, **kw):
    loaded = load_scenario(SCENARIOS / f"{name}.yaml")
    setup = build_problem(loaded.spec, steps=nodes)
    options = kw.pop("options", solver_options(loaded.spec))
    motion = solve_problem(setup, options, guess=loaded.spec.solver.initial_guess, **kw)
    print(f"{name} (N={nodes}): {motion.result.status} after {motion.result.iterations} iterations")
    return loaded, setup, motion


@cache
def coarse(name: str):
    """(loaded, setup, motion) of the coarse solve of a scenario, solved once per session."""
    return solve(name, COARSE[name][0])


@pytest.fixture(params=list(COARSE))
def solved(request):
    name = request.param
    return (name, *coarse(name))


def test_ipopt_succeeds(solved):
    name, _, _, motion = solved
    assert motion.result.status == "Solve_Succeeded", name
    assert motion.result.success


def test_structure_is_preserved_on_the_stored_trajectory(solved):
    name, _, setup, motion = solved
    d = motion.diagnostics
    L = np.abs(d.angular_momentum).max()
    assert L > 0
    assert d.max_momentum_residual <= 1e-9 * L, name
    assert d.max_constraint_residual <= 1e-12, name
    assert motion.final_point_error <= 1e-8, name
    assert motion.trajectory.q.shape == (setup.problem.n_steps + 1, setup.problem.chain.n_q)
    if name == "steering":
        assert motion.recovered_violations["circle"] <= 1e-8


def test_objective_is_no_worse_than_the_best_known(solved):
    name, _, _, motion = solved
    _, best, _, margin = COARSE[name]
    assert motion.result.objective <= best + margin * abs(best)
    # the objective is the weighted sum of the criterion terms (one term each here)
    assert sum(motion.result.terms.values()) == pytest.approx(motion.result.objective, rel=1e-12)


def test_minimal_time_respects_the_duration_range():
    _, setup, motion = coarse("reach_mintime")
    lo, hi = setup.problem.dt_bounds
    assert lo - 1e-12 <= motion.trajectory.dt <= hi + 1e-12
    assert motion.result.terms["time"] == pytest.approx(
        setup.problem.n_steps * motion.trajectory.dt, rel=1e-12
    )


@pytest.fixture(scope="module")
def reach_result(tmp_path_factory):
    """The coarse reach optimum written to a result file."""
    loaded, setup, motion = coarse("reach")
    path = tmp_path_factory.mktemp("reach") / "reach.h5"
    write_motion(path, loaded, setup, motion)
    return path, motion


@pytest.fixture(scope="module")
def warm_reach(reach_result):
    path, previous = reach_result
    _, _, motion = solve("reach", COARSE["reach"][0], init_file=path)
    return previous, motion


def test_warm_start_from_a_previous_result_returns_to_the_optimum(warm_reach):
    previous, motion = warm_reach
    assert motion.result.success
    # the same NLP: its stored primal and dual point warm-starts Ipopt at the optimum
    assert motion.guess.startswith("warm start from ")
    assert motion.result.iterations <= 5
    assert motion.result.objective == pytest.approx(previous.result.objective, rel=1e-6)
    assert previous.result.iterations > 5


def test_feasibility_first():
    nodes, best, _, margin = COARSE["finger_grasp"]
    _, _, motion = solve("finger_grasp", nodes, feasibility_first=True)
    assert motion.result.success, motion.result.status
    assert "feasibility" in motion.guess
    assert motion.result.objective <= best + margin * abs(best)


def test_non_convergence_is_a_result():
    loaded = load_scenario(SCENARIOS / "finger_grasp.yaml")
    options = replace(solver_options(loaded.spec), max_iter=3)
    _, _, motion = solve("finger_grasp", COARSE["finger_grasp"][0], options=options)
    assert motion.result.status == "Maximum_Iterations_Exceeded"
    assert motion.result.success is False
    assert motion.result.iterations == 3
    assert np.isfinite(motion.result.objective)


def test_a_result_on_another_grid_is_resampled_as_guess(reach_result):
    path, _ = reach_result
    nodes = COARSE["reach"][0] + 4
    _, _, motion = solve("reach", nodes, init_file=path)
    assert motion.result.success
    assert motion.guess.startswith("result ")
    assert motion.trajectory.n_steps == nodes
