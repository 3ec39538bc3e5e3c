"""Full-resolution solves of the shipped torque-driven scenarios (``make bench`` runs these):
the Done-when figures of the optimal control issue, checked on the stored trajectories."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biooc.run.compare import run_compare
from biooc.run.solve import run_solve

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"

pytestmark = pytest.mark.slow


def _structure(motion) -> tuple[float, float]:
    d = motion.diagnostics
    return d.max_momentum_residual / np.abs(d.angular_momentum).max(), d.max_constraint_residual


def test_reach_full_resolution(tmp_path):
    _, motion = run_solve(SCENARIOS / "reach.yaml", output=tmp_path / "reach.h5", quiet=True)
    rel, g = _structure(motion)
    print(
        f"\nreach: {motion.result.status}, {motion.result.iterations} iterations, "
        f"{motion.result.wall_time_s:.2f} s Ipopt, effort {motion.result.objective:.6f}, "
        f"final point error {motion.final_point_error:.1e} m, final momentum "
        f"{motion.final_momentum:.1e} N s, momentum residual {rel:.1e}, max |g| {g:.1e}"
    )
    assert motion.result.status == "Solve_Succeeded"
    assert motion.result.wall_time_s < 10
    assert motion.final_point_error <= 1e-8 and motion.final_momentum <= 1e-8
    assert rel <= 1e-9 and g <= 1e-12


def test_reach_refinement_changes_shrink(tmp_path):
    efforts = []
    for n in (26, 52, 104):
        _, motion = run_solve(
            SCENARIOS / "reach.yaml", output=tmp_path / f"r{n}.h5", nodes=n, quiet=True
        )
        assert motion.result.success
        efforts.append(motion.result.objective)
    changes = np.abs(np.diff(efforts))
    print(f"\nreach effort N=26, 52, 104: {efforts}; changes {changes}")
    # measured at 757d652: 1.834575, 1.842602, 1.842687 from the guess and from 4 round-off
    # starts each (equal to 1e-10): changes 8.0e-3 then 8.5e-5
    assert changes[1] < changes[0]


def test_finger_grasp_compare_effort_least_spiral_like(tmp_path):
    import csv

    path, _ = run_compare(
        SCENARIOS / "finger_grasp.yaml",
        ["effort", "torque_change", "kinetic_energy", "jerk"],
        output=tmp_path,
        quiet=True,
    )
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        print(f"\n{r['criterion']}: {r['status']}, spiral RMS {float(r['log_spiral_rms_m']):.4f} m")
        assert r["success"] == "True"
    rms = {r["criterion"]: float(r["log_spiral_rms_m"]) for r in rows}
    # measured at 757d652: effort 0.044 m, the others 0.0027-0.0037 m, a tenfold gap
    assert max(rms, key=rms.get) == "effort"


def test_steering_compare_hand_on_wheel(tmp_path):
    from biooc.results.read import read_result

    criteria = ["effort", "torque_change", "kinetic_energy", "joint_reaction"]
    path, _ = run_compare(SCENARIOS / "steering.yaml", criteria, output=tmp_path, quiet=True)
    import csv
    import json

    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        assert r["success"] == "True", r
        stored = read_result(r["file"])
        d = stored.diagnostics
        blocks = json.loads(d.constraint_violation_by_block)
        rel = d.max_momentum_residual / np.abs(d.angular_momentum).max()
        g = d.max_constraint_residual
        print(
            f"\n{r['criterion']}: {r['status']} circle {blocks['circle']:.1e} m, "
            f"momentum residual {rel:.1e}, max |g| {g:.1e}"
        )
        assert blocks["circle"] <= 1e-8
        assert rel <= 1e-9 and g <= 1e-12
