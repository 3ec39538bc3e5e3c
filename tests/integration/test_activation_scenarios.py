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
MUSCLE_SCENARIOS = ["arm_lift", "weight_lift", "shelf", "throw", "shotput", "arm26_reach"]
ARM26_AD_BEST_KNOWN = 0.846941
"""arm26_reach's variant from the plain guess on 2026-12-23 (second session, TRIlongglen on
its quadrant), 8 starts on 2 workers: seeds 0-3 and 5-7 Solve_Succeeded at 0.846941, seed 4
Restoration_Failed (README "Activation dynamics")."""


def assert_sound_activation_optimum(motion, out, name) -> None:
    """Solve_Succeeded, the first-order conditions, `biooc check` sound on the written file,
    and no activation falling faster than the deactivation time constant allows."""
    assert motion.result.status == "Solve_Succeeded"
    assert_first_order_conditions(motion, name)
    report = check_result(out)
    assert report.sound, report.problems
    problem = motion.problem
    nodes = np.column_stack([motion.muscles[m.name]["activation_node"] for m in problem.muscles])
    excess = deactivation_excess(nodes, motion.trajectory.dt, problem.activation_dynamics.tau_deact)
    assert excess.max() <= TOL_DEACTIVATION


@pytest.mark.slow
@pytest.mark.parametrize("name", MUSCLE_SCENARIOS)
def test_activation_dynamics_variant_solves(name, tmp_path):
    out = tmp_path / f"{name}.h5"
    # one start: the scenarios' solver.starts multiply a solve's time
    _, motion = run_solve(
        SCENARIOS / f"{name}.yaml", output=out, variant="activation_dynamics", starts=1, quiet=True
    )
    res = motion.result
    print(f"\n{name} activation_dynamics: {res.status}, {res.iterations} iterations, "
          f"{res.wall_time_s:.0f} s, objective {res.objective:.6g}")  # fmt: skip
    assert_sound_activation_optimum(motion, out, name)
    if name in BEST_KNOWN:
        # the activations of the midpoint rule are a subset of the free ones, so the speed is
        # at most the global optimum without activation dynamics (BEST_KNOWN)
        best, _ = BEST_KNOWN[name]
        assert -res.objective <= -best * 1.05
    if name == "arm26_reach":
        assert res.objective <= ARM26_AD_BEST_KNOWN * 1.05


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(BEST_KNOWN))
def test_refined_activation_dynamics_from_the_refined_optimum(name, tmp_path):
    """The N = 30 variants (README "Activation dynamics"): ``refined``, then
    ``refined_activation_dynamics`` started from it (``--init``). Measured on 2026-12-17:
    throw 18.51 m/s, with the dynamics 17.97 m/s (290 iterations); shot 6.57 and 6.46 m/s
    (213 iterations). The bounds hold on these and on the throw's optimum from the plain guess
    (16.71 m/s, 1588 iterations): faster than every N = 15 optimum found without the dynamics
    (BEST_KNOWN) and, the activations of the midpoint rule being a subset of the free ones,
    at most a little faster than the problem without them from the same guess."""
    scenario = SCENARIOS / f"{name}.yaml"
    free, free_motion = run_solve(
        scenario, output=tmp_path / "refined.h5", variant="refined", starts=1, quiet=True
    )
    assert free_motion.result.status == "Solve_Succeeded"
    out, motion = run_solve(
        scenario,
        output=tmp_path / "refined_ad.h5",
        variant="refined_activation_dynamics",
        init=free,
        starts=1,
        quiet=True,
    )
    res = motion.result
    print(f"\n{name} refined: {-free_motion.result.objective:.4g} m/s; with activation dynamics "
          f"{res.status}, {res.iterations} iterations, {-res.objective:.4g} m/s")  # fmt: skip
    assert motion.guess.startswith("result ")
    assert_sound_activation_optimum(motion, out, name)
    best, _ = BEST_KNOWN[name]
    assert -best < -res.objective <= -free_motion.result.objective * 1.05
