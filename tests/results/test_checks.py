"""``biooc check``: every shipped scenario's result is sound; a file whose ``q``, controls or
stored diagnostics were altered is not (damaged files: tests/results/test_read.py);
``--replay`` measures the transcription error of the mesh, which shrinks at second order on
reach."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from biooc.cli import app
from biooc.results.checks import check_result
from biooc.run.solve import run_solve

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _check(*args: str | Path):
    return CliRunner().invoke(app, ["check", *map(str, args)])


def _altered(src: Path, dst: Path, dataset: str, change) -> Path:
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        data = f[dataset][...]
        change(data)
        f[dataset][...] = data
    return dst


def test_every_shipped_result_is_sound(shipped_results):
    result = _check(*shipped_results.values())
    assert result.exit_code == 0, result.stdout + result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == len(shipped_results)
    for path in shipped_results.values():
        [line] = [x for x in lines if x.startswith(f"{path}:")]
        assert ": sound (" in line


def test_every_shipped_result_recomputes_to_round_off(shipped_results):
    for name, path in shipped_results.items():
        report = check_result(path)
        assert report.sound, (name, report.problems)
        assert report.figures["max_constraint_residual"] <= 1e-12, name
        assert report.figures["del_residual_rel"] <= 1e-10, name
        assert report.figures["momentum_residual_rel"] <= 1e-10, name


def test_altered_q_fails(shipped_results, tmp_path):
    def nudge(q):
        q[3, 1] += 1e-5  # 10 micrometres on the upper arm's centre of mass

    bad = _altered(shipped_results["reach"], tmp_path / "reach-q.h5", "q", nudge)
    result = _check(shipped_results["reach"], bad)
    assert result.exit_code == 1
    problems = [x for x in result.stdout.splitlines() if x.startswith(f"{bad}: problem:")]
    assert any("constraint residual" in x and "node 3" in x for x in problems)
    assert any("Euler-Lagrange" in x for x in problems)
    assert any("momentum balance" in x for x in problems)
    assert f"{shipped_results['reach']}: sound" in result.stdout  # the original still is


def test_a_q_that_keeps_the_constraints_but_breaks_the_dynamics_fails(shipped_results, tmp_path):
    """A rigid translation of the whole arm at one node keeps every body rigid but moves the
    shoulder off its ground point and breaks the discrete equations of motion."""

    def shift(q):
        q[5, 0::12] += 1e-3
        q[5, 1::12] += 1e-3

    bad = _altered(shipped_results["reach"], tmp_path / "reach-shift.h5", "q", shift)
    report = check_result(bad)
    assert not report.sound
    assert any("Euler-Lagrange" in p for p in report.problems)


def test_altered_controls_fail(shipped_results, tmp_path):
    def push(tau):
        tau[4, 0] += 1e-3

    bad = _altered(shipped_results["finger_grasp"], tmp_path / "fg.h5", "controls/tau", push)
    report = check_result(bad)
    assert any("Euler-Lagrange" in p for p in report.problems)
    assert any("torque differs from controls/tau" in p for p in report.problems)


def test_altered_stored_diagnostics_fail(shipped_results, tmp_path):
    def fake(energy):
        energy[:] = energy[0]  # someone "cleaned up" the energy drift of a simulation

    src = shipped_results["pendulum3"]
    bad = _altered(src, tmp_path / "p3.h5", "diagnostics/energy_total", fake)
    report = check_result(bad)
    assert any("energy_total differs" in p for p in report.problems)


def test_muscle_driven_results_are_checked_with_their_muscle_forces(shipped_results, tmp_path):
    def weaken(act):
        act[2] *= 0.5

    src = shipped_results["arm_lift"]
    bad = _altered(src, tmp_path / "arm.h5", "muscles/BIC/activation", weaken)
    assert check_result(src).sound
    assert any("Euler-Lagrange" in p for p in check_result(bad).problems)


def test_replay_is_refused_cleanly_for_simulations(shipped_results):
    result = _check("--replay", shipped_results["pendulum3"])
    assert result.exit_code == 0, result.stdout
    assert "a forward simulation: nothing to replay" in result.stdout


def test_muscle_driven_replay_continuous_and_variational_agree(shipped_results):
    """The shipped throw (N = 15) replayed with its activations: the continuous dynamics with
    Hill forces at the continuous path velocity and the variational integrator at dt/10 with
    the discrete forces (6.23)-(6.24) are independent computations of the same motion; they
    agree, and the one-interval defects bound the local error of the N = 15 mesh."""
    result = _check("--replay", shipped_results["throw"])
    assert result.exit_code == 0, result.stdout
    print("\n" + result.stdout)
    report = check_result(shipped_results["throw"], replay=True)
    r = report.replay
    # measured: continuous 3.31e-2 m at the end (max 8.87e-2), variational 3.43e-2 (8.95e-2);
    # on the other optima the guess reached (tests/integration/test_throw_shape.py) max 9.0e-2
    # both. (On the best-known throw, -13.462 m/s, which only perturbed starts found, the
    # variational replay's Newton fails at step 117 of 150, and so would this test.)
    assert r["continuous_max_m"] == pytest.approx(r["fine_max_m"], rel=0.1)
    assert r["continuous_max_m"] < 0.2
    # measured 3.19e-2 m, in the last interval (the fastest); 0.9e-2 to 3.2e-2 on the others
    assert r["defect_max_m"] < 0.05
    assert "one interval of the continuous dynamics from each node" in result.stdout


def _reach_replay(tmp_path: Path, n: int) -> dict:
    out = tmp_path / f"reach-{n}.h5"
    _, motion = run_solve(SCENARIOS / "reach.yaml", output=out, nodes=n, quiet=True)
    assert motion.result.success
    report = check_result(out, replay=True)
    assert report.sound, report.problems
    return report.replay


def test_replay_deviation_shrinks_with_the_mesh(tmp_path):
    """reach at N = 13 and 26: the replayed hand ends closer to the optimum on the finer mesh,
    and the continuous and the 10x finer variational replay agree on that."""
    coarse, fine = (_reach_replay(tmp_path, n) for n in (13, 26))
    print(f"\nreach replay end deviation N=13: {coarse}\nN=26: {fine}")
    assert fine["continuous_end_m"] < 0.5 * coarse["continuous_end_m"]
    assert fine["fine_end_m"] < 0.5 * coarse["fine_end_m"]
    assert fine["continuous_end_m"] == pytest.approx(fine["fine_end_m"], rel=0.05)
    # local error of a second-order scheme: O(dt^3) per interval
    assert fine["defect_max_m"] < 0.25 * coarse["defect_max_m"]


@pytest.mark.slow
def test_replay_deviation_is_second_order_on_reach(tmp_path):
    """The Done-when figures: reach at N = 26, 52, 104 (``make bench`` prints them)."""
    rows = [_reach_replay(tmp_path, n) for n in (26, 52, 104)]
    for n, r in zip((26, 52, 104), rows, strict=True):
        print(
            f"\nreach N={n}: continuous replay ends {r['continuous_end_m']:.4e} m from the "
            f"optimum ({r['continuous_target_miss_m']:.4e} m off target), variational dt/10 "
            f"{r['fine_end_m']:.4e} m; joint rotation {np.degrees(r['continuous_angle_rad']):.1f}"
            f" deg ({r['continuous_angle_joint']})"
        )
    dev = [r["continuous_end_m"] for r in rows]
    ratios = [dev[0] / dev[1], dev[1] / dev[2]]
    print(f"ratios {ratios}")
    assert ratios[0] > 2.5 and ratios[1] > 3.5  # first order would halve, second quarter
