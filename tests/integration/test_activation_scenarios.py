"""Every shipped muscle scenario with ``--variant activation_dynamics`` at its shipped N
(issue 17, slow: `make bench`): Solve_Succeeded, the first-order conditions, a sound file with
the activation residuals and the deactivation bound, and for the throws a speed no higher than
the problem without activation dynamics allows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biooc.muscles.activation import deactivation_excess
from biooc.results.activation import TOL_DEACTIVATION
from biooc.results.checks import check_result
from biooc.run.solve import run_solve
from tests.integration.test_throw_shape import BEST_KNOWN
from tests.optimum import assert_first_order_conditions

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
MUSCLE_SCENARIOS = ["arm_lift", "weight_lift", "shelf", "throw", "shotput"]


@pytest.mark.slow
@pytest.mark.parametrize("name", MUSCLE_SCENARIOS)
def test_activation_dynamics_variant_solves(name, tmp_path):
    out = tmp_path / f"{name}.h5"
    _, motion = run_solve(
        SCENARIOS / f"{name}.yaml", output=out, variant="activation_dynamics", quiet=True
    )
    res = motion.result
    print(f"\n{name} activation_dynamics: {res.status}, {res.iterations} iterations, "
          f"{res.wall_time_s:.0f} s, objective {res.objective:.6g}")  # fmt: skip
    assert res.status == "Solve_Succeeded"
    assert_first_order_conditions(motion, name)
    report = check_result(out)
    assert report.sound, report.problems
    problem = motion.problem
    nodes = np.column_stack([motion.muscles[m.name]["activation_node"] for m in problem.muscles])
    excess = deactivation_excess(nodes, motion.trajectory.dt, problem.activation_dynamics.tau_deact)
    assert excess.max() <= TOL_DEACTIVATION
    if name in BEST_KNOWN:
        # the activations of the midpoint rule are a subset of the free ones, so the speed is
        # at most the global optimum without activation dynamics (best known 13.46 / 5.76 m/s)
        best, _ = BEST_KNOWN[name]
        assert -res.objective <= -best * 1.05
