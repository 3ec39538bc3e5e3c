"""The one reader of result files (biooc.results.read): a written result read back field by
field, and every damaged, foreign, truncated or incomplete file refused in one line naming
the file, by the reader and by each command that reads (check, report, export)."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from biooc.cli import app
from biooc.errors import ResultError
from biooc.results.read import read_result, read_unsound_reasons
from biooc.results.stored import Kind
from biooc.run.simulate import run_simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("read") / "pendulum3.h5"
    return run_simulation(SCENARIOS / "pendulum3.yaml", output=out, duration=0.05, quiet=True)


def test_a_simulation_reads_back_as_written(pendulum):
    stored = read_result(pendulum)
    assert stored.kind is Kind.SIMULATION and stored.is_director
    assert stored.provenance.scenario_name == "pendulum3"
    assert stored.provenance.integrator == "variational"
    assert stored.scenario.text == (SCENARIOS / "pendulum3.yaml").read_text()
    assert stored.scenario.resolved_mapping(pendulum)["name"] == "pendulum3"
    assert len(stored.scenario.sha256) == 64
    with h5py.File(pendulum, "r") as f:
        n, k = len(f["time"]), len(f["model/mass"])
        np.testing.assert_array_equal(stored.time, f["time"][()])
        np.testing.assert_array_equal(stored.q, f["q"][()])
        np.testing.assert_array_equal(stored.p, f["p"][()])
        np.testing.assert_array_equal(stored.multipliers, f["multipliers"][()])
        assert (
            stored.diagnostics.max_constraint_residual
            == (f["diagnostics"].attrs["max_constraint_residual"])
        )
        for name in f["joints"]:
            np.testing.assert_array_equal(stored.joints[name].angle, f[f"joints/{name}/angle"])
        for key in f["diagnostics"]:
            np.testing.assert_array_equal(getattr(stored.diagnostics, key), f[f"diagnostics/{key}"])
    assert stored.n_steps == n - 1 and stored.q.shape == (n, 12 * k)
    assert stored.model.bodies == [j.child for j in stored.model.joints]
    assert stored.dt == pytest.approx(stored.time[1] - stored.time[0])
    assert stored.solver is None and stored.controls is None and not stored.muscles


def test_an_optimum_reads_back_with_its_solver_controls_and_muscles(shipped_results):
    stored = read_result(shipped_results["arm_lift"])
    assert stored.kind is Kind.OPTIMAL_CONTROL
    N = stored.n_steps
    assert stored.controls.shape[0] == N
    assert stored.time_step == pytest.approx(stored.time[1] - stored.time[0])
    assert stored.solver.attrs["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert stored.solver.x.ndim == 1 and stored.solver.lam_g is not None
    assert set(stored.activations) == set(stored.muscles)
    for m in stored.muscles.values():
        assert m.activation.shape == (N,)
        assert m.length.shape == (N + 1,)
    head = read_result(shipped_results["arm_lift"], arrays=False)
    assert head.kind is Kind.OPTIMAL_CONTROL and head.q is None
    assert head.solver.attrs["objective"] == stored.solver.attrs["objective"]


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        ("missing", "no such result file"),
        ("directory", "not a file"),
        ("empty", "empty file"),
        ("text", "not an HDF5 file"),
        ("truncated", "truncated or corrupt"),
        ("foreign", "not a biooc result (root attribute 'kind' missing)"),
        ("unknown kind", "not a biooc result of a known kind"),
        ("incomplete", "incomplete biooc result (missing diagnostics)"),
        ("unsound", "unsound result: dataset q has 1 NaN"),
    ],
)
def test_unreadable_files_are_one_line_result_errors(pendulum, tmp_path, make, expected):
    path = tmp_path / "bad.h5"
    if make == "directory":
        path.mkdir()
    elif make == "empty":
        path.write_bytes(b"")
    elif make == "text":
        path.write_text("just some notes\n")
    elif make == "truncated":
        path.write_bytes(pendulum.read_bytes()[:5000])
    elif make in ("foreign", "unknown kind", "incomplete"):
        with h5py.File(path, "w") as f:
            if make != "incomplete":
                f["x"] = [1.0, 2.0]
            if make != "foreign":
                f.attrs["kind"] = "simulation" if make == "incomplete" else "spreadsheet"
    elif make == "unsound":
        shutil.copyfile(pendulum, path)
        with h5py.File(path, "r+") as f:
            f["q"][1, 0] = np.nan
    with pytest.raises(ResultError) as info:
        read_result(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    assert expected in message
    if make == "unsound":
        assert read_unsound_reasons(path) == ["dataset q has 1 NaN or Inf value"]


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"", "empty file"),
        (b"just some notes\n", "not an HDF5 file"),
        ("truncated", "truncated or corrupt"),
    ],
)
@pytest.mark.parametrize("command", ["check", "report", "export"])
def test_damaged_files_give_one_line(shipped_results, tmp_path, command, content, expected):
    path = tmp_path / "damaged.h5"
    if content == "truncated":
        path.write_bytes(shipped_results["reach"].read_bytes()[:5000])
    else:
        path.write_bytes(content)
    extra = ["--format", "csv"] if command == "export" else []
    result = CliRunner().invoke(app, [command, str(path), *extra])
    assert result.exit_code == 2, result.stdout + result.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["damaged.h5"]  # nothing written
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"error: {path}: ")
    assert expected in lines[0]
    assert "Traceback" not in result.stderr


def test_overwritten_bytes_give_one_line(shipped_results, tmp_path):
    """Garbage over the middle of a valid file (a bad copy): the damage shows up while
    reading datasets."""
    path = tmp_path / "garbled.h5"
    data = bytearray(shipped_results["reach"].read_bytes())
    data[2000:40000] = b"\xff" * 38000
    path.write_bytes(bytes(data))
    with pytest.raises(ResultError, match=f"^{path}: "):
        read_result(path)
    for args in (["check"], ["report"], ["export", "--format", "sto"]):
        result = CliRunner().invoke(app, [args[0], str(path), *args[1:]])
        command = args[0]
        assert result.exit_code == 2, (command, result.stdout, result.stderr)
        [line] = result.stderr.splitlines()
        assert line.startswith(f"error: {path}: ")


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        ("missing", "gone.h5"),
        ("foreign", "not a biooc result"),
        ("incomplete", "diagnostics"),
    ],
)
def test_report_on_a_missing_foreign_or_incomplete_file(tmp_path, make, expected):
    path = tmp_path / {"missing": "gone.h5", "foreign": "foreign.h5"}.get(make, "partial.h5")
    if make != "missing":
        with h5py.File(path, "w") as f:
            if make == "foreign":
                f["x"] = [1.0, 2.0]
            else:
                f.attrs["kind"] = "simulation"
    result = CliRunner().invoke(app, ["report", str(path)])
    assert result.exit_code == 2, result.stdout + result.stderr
    [line] = result.stderr.splitlines()
    assert line.startswith(f"error: {path}: ")
    assert expected in line
