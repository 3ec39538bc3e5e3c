"""Nothing is lost: Ctrl-C during a solve, a solver that does not converge, a failing write and
output names from untrusted input never destroy or corrupt a result; results are
deterministic.

Exit codes (README): 0 success, 1 not converged (the result is still written, with
``solver/success = false``), 2 bad input or usage, 130 interrupted.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from biooc.cli import app
from biooc.errors import InterruptError
from tests.cli.test_cli import SCENARIOS, assert_one_line_error, leftovers

REACH = SCENARIOS / "reach.yaml"
WEIGHT_LIFT = SCENARIOS / "weight_lift.yaml"

# attributes that record when and how fast, not what: excluded from the determinism check
TIMING_ATTRIBUTES = {
    "/": {"created"},
    "/diagnostics": {"wall_time_s", "steps_per_second"},
    "/solver": {"wall_time_s", "nlp_function_time_s", "construction_time_s", "compilation_time_s"},
}


def _verbose_copy(tmp_path: Path, scenario: Path) -> Path:
    """The scenario with Ipopt's own iteration table on stdout (print_level 5), so that a test
    can see when Ipopt is iterating."""
    text = scenario.read_text()
    assert text.count("\nsolver:\n") == 1
    path = tmp_path / scenario.name
    path.write_text(text.replace("\nsolver:\n", "\nsolver:\n  print_level: 5\n"))
    return path


def _interrupt_mid_solve(
    scenario: Path, *args: str | Path, sig: int = signal.SIGINT
) -> tuple[subprocess.Popen, str]:
    """Start ``biooc solve`` (one start: the muscle scenarios set solver.starts), wait until
    Ipopt has done three iterations, send ``sig`` (SIGINT); returns the finished process and
    its stderr."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "biooc", "solve", str(scenario), "--starts", "1", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            if re.match(r"^\s*3\s+[-0-9.]", line):  # the row of Ipopt's iteration 3
                break
        else:
            pytest.fail(f"Ipopt never iterated: {proc.stderr.read() if proc.stderr else ''}")
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc, stderr


def test_sigint_mid_solve_writes_nothing_and_keeps_the_old_file(tmp_path, shipped_results):
    scenario = _verbose_copy(tmp_path, WEIGHT_LIFT)
    out = tmp_path / "weight_lift.h5"
    earlier = shipped_results["weight_lift"].read_bytes()
    out.write_bytes(earlier)
    proc, stderr = _interrupt_mid_solve(scenario, "--nodes", 10, "-o", out)
    line = assert_one_line_error(proc, 130, stderr)
    assert line.startswith("error: interrupted after ")
    assert "nothing was written" in line
    assert out.read_bytes() == earlier  # byte-identical
    assert leftovers(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["weight_lift.h5", "weight_lift.yaml"]


def test_sigterm_mid_solve_is_handled_like_sigint_with_exit_143(tmp_path):
    scenario = _verbose_copy(tmp_path, WEIGHT_LIFT)
    out = tmp_path / "weight_lift.h5"
    proc, stderr = _interrupt_mid_solve(scenario, "--nodes", 10, "-o", out, sig=signal.SIGTERM)
    line = assert_one_line_error(proc, 143, stderr)
    assert line.startswith("error: interrupted after ")
    assert "nothing was written" in line
    assert not out.exists()
    assert leftovers(tmp_path) == []


def test_sigint_with_keep_partial_writes_a_clearly_named_partial_file(tmp_path):
    scenario = _verbose_copy(tmp_path, WEIGHT_LIFT)
    out = tmp_path / "wl.h5"
    proc, stderr = _interrupt_mid_solve(scenario, "--nodes", 10, "-o", out, "--keep-partial")
    line = assert_one_line_error(proc, 130, stderr)
    partial = tmp_path / "wl.partial.h5"
    assert f"wrote the partial result {partial}" in line
    assert not out.exists()
    assert leftovers(tmp_path) == []
    with h5py.File(partial, "r") as f:
        s = f["solver"].attrs
        assert not bool(s["success"])
        assert s["status"] == "interrupted"
        assert int(s["iterations"]) >= 3  # stopped mid-solve, at an iteration callback
        assert f["q"].shape[0] == 11


def test_sigint_before_ipopt_starts_stops_at_once(tmp_path):
    """Ctrl-C while the transcription is built: no wait for Ipopt, nothing written, 130."""
    out = tmp_path / "r.h5"
    args = ["solve", str(WEIGHT_LIFT), "--nodes", "10", "--starts", "1", "-o", out]
    proc = subprocess.Popen(
        [sys.executable, "-m", "biooc", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    maps = Path(f"/proc/{proc.pid}/maps")
    deadline = time.monotonic() + 60
    # casadi is imported by the command itself, after main() installed its handler; the
    # transcription of weight_lift then takes seconds before Ipopt starts
    while proc.poll() is None and time.monotonic() < deadline:
        if "casadi" in maps.read_text():
            break
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    line = assert_one_line_error(proc, 130, stderr)
    assert line.startswith("error: interrupted")
    assert list(tmp_path.iterdir()) == []


def test_interrupt_inside_the_write_keeps_the_old_file(tmp_path):
    """Ctrl-C (or any failure) while the HDF5 file is being filled: the earlier file is
    byte-identical and no temporary file is left."""
    from biooc.mechanics.simulate import diagnose
    from biooc.results.hdf5 import write_result
    from biooc.scenario.build import build_simulation
    from biooc.scenario.load import load_scenario

    loaded = load_scenario(SCENARIOS / "pendulum3.yaml")
    setup = build_simulation(loaded.spec, duration=0.03)
    traj = setup.run()
    diag = diagnose(setup.chain, traj)
    out = tmp_path / "p.h5"
    write_result(out, loaded=loaded, chain=setup.chain, traj=traj, diag=diag)
    earlier = out.read_bytes()

    for exc in (KeyboardInterrupt(), InterruptError("interrupted"), OSError(28, "No space")):

        def fail(f, exc=exc):
            f["half"] = np.zeros(10)
            raise exc

        with pytest.raises((KeyboardInterrupt, InterruptError, Exception)):
            write_result(out, loaded=loaded, chain=setup.chain, traj=traj, diag=diag, extra=fail)
        assert out.read_bytes() == earlier
        assert leftovers(tmp_path) == []


def test_a_solver_that_does_not_converge_exits_1_and_still_writes(tmp_path):
    """reach with a half-space that keeps the hand above z = 0 at the final node, where the
    target is at z = -0.15 m: Ipopt detects the infeasibility."""
    text = REACH.read_text()
    old = "  criteria: {effort: 1.0}\n"
    assert text.count(old) == 1
    half_space = (
        "  half_spaces:\n"
        "    - {body: hand, point: [0, 0, 0], normal: [0, 0, 1], offset: 0.0, nodes: final}\n"
    )
    scenario = tmp_path / "infeasible.yaml"
    scenario.write_text(text.replace(old, half_space + old))
    out = tmp_path / "infeasible.h5"
    result = CliRunner().invoke(app, ["solve", str(scenario), "--nodes", "6", "-o", str(out)])
    assert result.exit_code == 1, result.stderr
    warnings = [x for x in result.stderr.splitlines() if x.startswith("warning: ")]
    assert len(warnings) == 1
    assert "did not converge" in warnings[0]
    assert "solver/success = false" in warnings[0]
    assert "Traceback" not in result.stderr
    with h5py.File(out, "r") as f:
        assert not bool(f["solver"].attrs["success"])
        assert f["solver"].attrs["status"] == "Infeasible_Problem_Detected"
    check = CliRunner().invoke(app, ["check", str(out)])
    assert check.exit_code == 1
    assert "the solver did not succeed" in check.stdout


def _datasets_and_attributes(path: Path):
    datasets, attributes = {}, {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            datasets[name] = (obj.dtype.str, obj.shape, obj[()].tobytes() if obj.shape else obj[()])
        key = "/" + name if name else "/"
        attributes[key] = {
            k: (v.tobytes() if isinstance(v, np.ndarray) else v)
            for k, v in obj.attrs.items()
            if k not in TIMING_ATTRIBUTES.get(key, set())
        }

    with h5py.File(path, "r") as f:
        visit("", f)
        f.visititems(visit)
    return datasets, attributes


def test_solving_twice_gives_bitwise_identical_datasets(tmp_path, shipped_results):
    """reach at N = 10 solved again exactly as the session fixture solved it: every dataset
    is bitwise identical, and so is every attribute except the timings and the creation
    time (``TIMING_ATTRIBUTES``)."""
    from biooc.run.solve import run_solve

    again = tmp_path / "reach.h5"
    run_solve(REACH, output=again, nodes=10, quiet=True)
    d1, a1 = _datasets_and_attributes(shipped_results["reach"])
    d2, a2 = _datasets_and_attributes(again)
    assert sorted(d1) == sorted(d2)
    differing = [name for name in d1 if d1[name] != d2[name]]
    assert differing == []
    assert "solver/x" in d1 and "q" in d1 and "controls/tau" in d1
    assert a1 == a2


@pytest.mark.parametrize(
    ("parts", "expected"),
    [
        (("mass_5",), "reach-mass_5.h5"),
        (("mass_5", "jerk"), "reach-mass_5-jerk.h5"),
        (("../../etc/passwd",), "reach-etc_passwd.h5"),
        (("a/b\\c d",), "reach-a_b_c_d.h5"),
        ((None, ".."), "reach-_.h5"),
    ],
)
def test_derived_output_names_stay_in_their_directory(tmp_path, parts, expected):
    from biooc.run.console import derived_output

    base = tmp_path / "results" / "reach.h5"
    out = derived_output(base, *parts)
    assert out.name == expected
    assert out.parent == base.parent


def test_an_unknown_variant_from_the_command_line_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results").mkdir()
    result = CliRunner().invoke(app, ["solve", str(REACH), "--variant", "../../x"])
    assert result.exit_code == 2
    assert "unknown variant '../../x'" in result.stderr
    assert list((tmp_path / "results").iterdir()) == []


@pytest.mark.parametrize("nodes", ["3", "100000"])
def test_nodes_out_of_range_is_a_usage_error(nodes, tmp_path):
    result = CliRunner().invoke(app, ["solve", str(REACH), "--nodes", nodes])
    assert result.exit_code == 2
    assert "--nodes" in result.stderr
    assert "Traceback" not in result.stderr
