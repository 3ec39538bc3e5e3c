"""``biooc check``: every shipped scenario's result is sound; a file whose ``q``, controls or
stored diagnostics were altered is not (damaged files: tests/results/test_read.py; the
replay: tests/results/test_replay.py)."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
from typer.testing import CliRunner

from biooc.cli import app
from biooc.results.checks import check_result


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
    """Halving the largest activation of the result (any muscle, any interval: a local
    optimum may leave a given muscle idle) breaks the DEL recomputed with the Hill forces."""
    src = shipped_results["arm_lift"]
    with h5py.File(src) as f:
        acts = {name: np.asarray(f[f"muscles/{name}/activation"]) for name in f["muscles"]}
    name = max(acts, key=lambda n: acts[n].max())
    k = int(np.argmax(acts[name]))
    assert acts[name][k] > 0.05, acts  # a force the check must see

    def weaken(act):
        act[k] *= 0.5

    bad = _altered(src, tmp_path / "arm.h5", f"muscles/{name}/activation", weaken)
    assert check_result(src).sound
    assert any("Euler-Lagrange" in p for p in check_result(bad).problems)
