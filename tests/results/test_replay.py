"""``biooc check --replay`` (biooc.results.replay): refused for simulations; the muscle-driven
continuous and variational replays agree; the replay measures the transcription error of the
mesh, which shrinks at second order on reach."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from biooc.cli import app
from biooc.results.checks import check_result
from biooc.run.solve import run_solve

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _check(*args: str | Path):
    return CliRunner().invoke(app, ["check", *map(str, args)])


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
