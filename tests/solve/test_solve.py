"""Coarse-grid solves of every shipped optimal control scenario: Ipopt's status, the
first-order optimality conditions recomputed independently of Ipopt, the structure the
optimum preserves on the stored (re-projected) trajectory, and the objective no worse than
the best known one plus a stated margin. Also warm starts, the feasibility-first mode and
non-convergence as a result."""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from biooc.pipeline import read_previous_solve, write_motion
from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.solve.driver import solve_problem, solver_options
from tests.optimum import assert_first_order_conditions, assert_no_worse_than_best_known

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"

# Coarse grids and the best-known objective of each (not converged-in-N values).
#
# These NLPs are not convex: from 13 starts each finds several local optima (the spreads
# below), and which one Ipopt reaches from the scenario's own guess depends on round-off, so
# on the CPU, the BLAS kernel and the package versions. So no golden optimum: the tests
# assert success, the first-order conditions, the structure, and an objective no worse than
# best + margin * |best|.
#
# Best known: the lowest objective of `python -m biooc.bench --multistart 13` (seed 0 the
# scenario's guess, seeds 1-12 perturbed by 0.1; biooc.bench.multistart) and of
# `python -m biooc.bench --multistart 13 --perturbation 1e-9` (seeds 1-12 perturbed at
# round-off level, standing in for other machines), run on 2026-12-17 at 8cf5843 (flat SX
# transcription; casadi 3.8.2, Ipopt 3.14.19, MUMPS; AMD EPYC, the casadi wheel's OpenBLAS,
# seed 0 also with OPENBLAS_CORETYPE=Prescott). The margin admits, with room, every
# objective the scenario's own guess led to: both kernels, the 12 round-off starts, the
# golden values recorded here at 4d917d2 and the mapped transcription at 757d652; most of
# the seeds perturbed by 0.1 end in optima beyond it.
COARSE = {
    # name: (nodes, best-known objective, unit, margin)
    # 13 starts 1.57820-1.96609 (best: seeds 3 and 7); the guess 1.5795527 always (+0.09 %)
    "reach": (10, 1.5781955400864205, "N^2 m^2 s", 0.01),
    # 0.1-0.11367 (seeds 5, 9: the 0.1 s lower bound of the duration, the global optimum);
    # the guess 0.1014163-0.1014931 (+1.5 %)
    "reach_mintime": (10, 0.10000000000511783, "s", 0.03),
    # 8.52693e-06-1.20331e-05 (seeds 5, 9); the guess 8.54136e-06-8.55140e-06 (+0.29 %)
    "finger_grasp": (8, 8.526932810516128e-06, "N^2 m^2 s", 0.01),
    # 11.121325 from 11 seeds, 240.1 from seed 11 (seeds 2, 12 fail); the guess 11.121325
    "steering": (10, 11.121324977652172, "N^2 m^2 s", 0.01),
}


def solve(name: str, nodes: int, **kw):
    loaded = load_scenario(SCENARIOS / f"{name}.yaml")
    setup = build_problem(loaded.spec.with_steps(nodes))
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


def test_first_order_conditions_hold(solved):
    name, _, _, motion = solved
    assert_first_order_conditions(motion, name)


def test_objective_is_no_worse_than_the_best_known(solved):
    name, _, _, motion = solved
    _, best, _, margin = COARSE[name]
    objective = motion.result.objective
    assert_no_worse_than_best_known(objective, best, margin, name)
    # the objective is the weighted sum of the criterion terms (one term each here)
    assert sum(motion.result.terms.values()) == pytest.approx(objective, rel=1e-12)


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
    _, _, motion = solve("reach", COARSE["reach"][0], init=read_previous_solve(path))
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
    """A feasibility solve, then the optimisation from its point: another path to an optimum
    of the same NLP, held to the same conditions and bound (at 757d652 from the guess and 8
    round-off starts: 8.5432e-06 to 8.5514e-06)."""
    nodes, best, _, margin = COARSE["finger_grasp"]
    _, _, motion = solve("finger_grasp", nodes, feasibility_first=True)
    assert motion.result.success, motion.result.status
    assert "feasibility" in motion.guess
    assert_first_order_conditions(motion, "finger_grasp, feasibility first")
    assert_no_worse_than_best_known(motion.result.objective, best, margin, "feasibility first")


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
    _, _, motion = solve("reach", nodes, init=read_previous_solve(path))
    assert motion.result.success
    assert motion.guess.startswith("result ")
    assert motion.trajectory.n_steps == nodes


@pytest.mark.parametrize("where", ["captured", "redirected sys.stdout"])
def test_the_ipopt_version_is_read_wherever_stdout_goes(where, capfd):
    """The version stored with every result comes from Ipopt's banner, which CasADi writes to
    Python's sys.stdout when that is not fd 1 (pytest's capture here, or a program's
    redirect), and else through C's buffered stdio: both are caught (it read "unknown" under
    pytest's capture before), and nothing of the probe reaches the caller's stdout."""
    import contextlib
    import io
    import re

    from biooc.solve.ipopt import ipopt_version

    ipopt_version.cache_clear()
    outer = io.StringIO()
    with contextlib.redirect_stdout(outer) if where != "captured" else contextlib.nullcontext():
        version = ipopt_version()
    assert re.fullmatch(r"\d+\.\d+\.\d+( \(.+\))?", version), version
    assert "Ipopt" not in outer.getvalue() + capfd.readouterr().out
