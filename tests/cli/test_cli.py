"""The ``biooc`` command line as a user meets it: a real process, its exit code and stderr.

Exit codes: 0 ok, 1 failure (Newton, Ipopt), 2 bad input (scenario, options, result files),
130 interrupted. Errors are one line ``error: ...`` on stderr and never a traceback.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import pytest

import biooc

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
PENDULUM = SCENARIOS / "pendulum3.yaml"


def biooc_cli(*args: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "biooc", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=60,
    )


def assert_one_line_error(proc, code: int, stderr: str | None = None) -> str:
    """The process exited with ``code`` and printed exactly one ``error:`` line (its whole
    stderr is shown when not); returns it. ``stderr`` is the text a ``Popen`` collected with
    ``communicate`` (default ``proc.stderr`` of a completed process)."""
    stderr = proc.stderr if stderr is None else stderr
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("error: ")
    return lines[0]


def pendulum_with(tmp_path: Path, old: str, new: str, name: str = "scenario.yaml") -> Path:
    """A copy of pendulum3.yaml with one text replacement."""
    text = PENDULUM.read_text()
    assert text.count(old) == 1
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


def leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.glob(".*.tmp"))


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> list[Path]:
    """Two short result files of different integrators."""
    directory = tmp_path_factory.mktemp("results")
    out = []
    for integrator in ("variational", "rk4"):
        path = directory / f"pendulum-{integrator}.h5"
        proc = biooc_cli(
            "simulate", PENDULUM, "-o", path, "--integrator", integrator, "--duration", "0.1"
        )
        assert proc.returncode == 0, proc.stderr
        assert "Traceback" not in proc.stderr
        out.append(path)
    return out


# ----------------------------------------------------------------------------- fast start


def test_version():
    proc = biooc_cli("--version")
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"biooc {biooc.__version__}"


@pytest.mark.parametrize("args", [["--help"], ["simulate", "--help"], ["report", "--help"]])
def test_help(args):
    proc = biooc_cli(*args)
    assert proc.returncode == 0, proc.stderr
    assert "Usage" in proc.stdout
    assert not proc.stderr


def test_help_and_version_do_not_import_the_numerics():
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from biooc.cli import app\n"
        "for args in (['--version'], ['--help'], ['simulate', '--help'], ['report', '--help']):\n"
        "    assert CliRunner().invoke(app, args).exit_code == 0, args\n"
        "heavy = {'casadi', 'h5py', 'scipy'}\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert proc.stdout.strip() == "[]"


# ----------------------------------------------------------------------------- bad input


def test_missing_scenario_file(tmp_path):
    line = assert_one_line_error(biooc_cli("simulate", tmp_path / "nope.yaml"), 2)
    assert "nope.yaml" in line


def test_unknown_key(tmp_path):
    path = pendulum_with(tmp_path, "  dt: 0.01\n", "  dt: 0.01\n  integrater: rk4\n")
    line = assert_one_line_error(biooc_cli("simulate", path, "-o", tmp_path / "r.h5"), 2)
    assert "integrater" in line
    assert "scenario.yaml" in line


def test_newton_max_iter_zero_is_rejected_by_the_schema(tmp_path):
    path = pendulum_with(tmp_path, "  dt: 0.01\n", "  dt: 0.01\n  newton_max_iter: 0\n")
    line = assert_one_line_error(biooc_cli("simulate", path, "-o", tmp_path / "r.h5"), 2)
    assert "newton_max_iter" in line


def test_unknown_variant(tmp_path):
    proc = biooc_cli("simulate", PENDULUM, "--variant", "rk5", "-o", tmp_path / "r.h5")
    line = assert_one_line_error(proc, 2)
    assert "rk5" in line
    assert "rk4" in line  # the known variants are listed


def test_output_directory_missing(tmp_path):
    out = tmp_path / "no" / "such" / "r.h5"
    proc = biooc_cli("simulate", PENDULUM, "-o", out, "--duration", "0.1")
    line = assert_one_line_error(proc, 2)
    assert "does not exist" in line
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize("option", ["--dt", "--duration"])
def test_non_positive_time_is_a_usage_error(tmp_path, option):
    proc = biooc_cli("simulate", PENDULUM, option, "-1", "-o", tmp_path / "r.h5")
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert option in proc.stderr
    assert "must be positive" in proc.stderr
    assert not (tmp_path / "r.h5").exists()


def test_unknown_integrator_is_a_usage_error(tmp_path):
    proc = biooc_cli("simulate", PENDULUM, "--integrator", "euler", "-o", tmp_path / "r.h5")
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "euler" in proc.stderr


# ----------------------------------------------------------------------------- failure


@pytest.fixture
def newton_fails(tmp_path) -> Path:
    # one Newton iteration cannot reach the 1e-13 relative tolerance at the first step
    # (newton_max_iter: 0 would be rejected by the schema, ge=1)
    return pendulum_with(tmp_path, "  dt: 0.01\n", "  dt: 0.01\n  newton_max_iter: 1\n")


def test_newton_failure_names_the_step(tmp_path, newton_fails):
    proc = biooc_cli("simulate", newton_fails, "-o", tmp_path / "r.h5", "--duration", "0.1")
    line = assert_one_line_error(proc, 1)
    assert "Newton" in line
    assert "step 1 " in line
    assert not (tmp_path / "r.h5").exists()
    assert leftovers(tmp_path) == []


def test_failed_simulation_keeps_an_earlier_result(tmp_path, newton_fails, results):
    out = tmp_path / "r.h5"
    earlier = results[0].read_bytes()
    out.write_bytes(earlier)
    proc = biooc_cli("simulate", newton_fails, "-o", out, "--duration", "0.1")
    assert_one_line_error(proc, 1)
    assert out.read_bytes() == earlier
    assert leftovers(tmp_path) == []


def test_debug_shows_the_traceback(tmp_path, newton_fails):
    proc = biooc_cli("--debug", "simulate", newton_fails, "-o", tmp_path / "r.h5")
    assert proc.returncode != 0
    assert "Traceback" in proc.stderr
    assert "SimulationError" in proc.stderr


def test_successful_simulation_replaces_the_file_atomically(tmp_path):
    out = tmp_path / "r.h5"
    out.write_bytes(b"old")
    proc = biooc_cli("simulate", PENDULUM, "-o", out, "--duration", "0.05")
    assert proc.returncode == 0, proc.stderr
    # off a terminal: no progress bar, the summary on one line
    [summary] = proc.stderr.splitlines()
    assert summary.startswith("pendulum3: variational, 5 steps")
    assert summary.endswith(f"wrote {out}")
    with h5py.File(out, "r") as f:
        assert f.attrs["kind"] == "simulation"
        assert len(f["time"]) == 6
    assert leftovers(tmp_path) == []


# ----------------------------------------------------------------------------- report


def test_report_lists_every_file(results):
    proc = biooc_cli("report", *results)
    assert proc.returncode == 0, proc.stderr
    for path in results:
        assert path.name in proc.stdout
    assert "pendulum3" in proc.stdout
    assert "rk4" in proc.stdout
    assert "variational" in proc.stdout
