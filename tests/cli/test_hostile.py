"""Hostile input, round two (issue 15): resource budgets, usage errors, untrusted solver
options, output paths. Every case is a real ``biooc`` process: one ``error:`` line, the
documented exit code, no traceback, and no file changed but the declared output.

The budget cases run under a 2 GiB address-space limit (:func:`biooc_cli_2gb`): a command
that allocated before refusing would die of MemoryError instead of printing its line.
"""

from __future__ import annotations

import resource
import subprocess
import sys
from pathlib import Path

import pytest

from tests.cli.test_cli import PENDULUM, SCENARIOS, assert_one_line_error, biooc_cli, leftovers

REACH = SCENARIOS / "reach.yaml"
GIB = 2**30


def _two_gib() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (2 * GIB, 2 * GIB))


def biooc_cli_2gb(*args: str | Path, env: dict | None = None) -> subprocess.CompletedProcess:
    """``biooc ARGS`` with at most 2 GiB of address space."""
    import os

    return subprocess.run(
        [sys.executable, "-m", "biooc", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=_two_gib,
        env={**os.environ, **(env or {})},
    )


def write_sweep(tmp_path: Path, body: str, scenario: Path = REACH) -> Path:
    path = tmp_path / "sweep.yaml"
    path.write_text(f"biooc_sweep: 1\nname: hostile\nscenarios: [{scenario}]\n{body}\n")
    return path


# ----------------------------------------------------------------------------- 1 budgets


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("seeds: 100000000", "the sweep has 100000000 tasks, over the budget of 1000"),
        (
            "parameters:\n  model.bodies[hand].payload: [" + ", ".join(["0.1"] * 400) + "]\n"
            "seeds: 400",
            "the sweep has 160000 tasks",
        ),
        ("nodes: [1000, 1500]\nseeds: 300", "nodes in all, over the budget of 500000"),
        ("nodes: [10, 4000]", "needs an estimated 3.26 GB of memory, over the budget of 2 GB"),
    ],
)
def test_a_sweep_over_budget_is_refused_before_anything_runs(tmp_path, body, words):
    sweep = write_sweep(tmp_path, body)
    out = tmp_path / "out"
    line = assert_one_line_error(biooc_cli_2gb("sweep", sweep, "-o", out), 2)
    assert line.startswith(f"error: {sweep}: ")
    assert words in line
    assert "--max-tasks" in line or "BIOOC_MAX_MEMORY_GB" in line
    assert not out.exists()


def test_max_tasks_raises_the_task_budget(tmp_path):
    from biooc.errors import BioocError
    from biooc.sweep.runner import preflight
    from biooc.sweep.spec import load_sweep

    spec = load_sweep(write_sweep(tmp_path, "seeds: 1500"))
    with pytest.raises(BioocError, match="1500 tasks, over the budget of 1000"):
        preflight(spec)
    preflight(spec, max_tasks=1500)  # within 1500 tasks and 500 x 1500 nodes


def test_the_memory_budget_is_read_from_the_environment(tmp_path):
    sweep = write_sweep(tmp_path, "nodes: [10, 4000]\nseeds: [0]")
    proc = biooc_cli_2gb("sweep", sweep, "-o", tmp_path / "o", env={"BIOOC_MAX_MEMORY_GB": "0.1"})
    line = assert_one_line_error(proc, 2)
    assert "N = 10 steps" in line or "N = 4000 steps" in line
    assert "budget of 0.1 GB" in line
    proc = biooc_cli_2gb("sweep", sweep, env={"BIOOC_MAX_MEMORY_GB": "lots"})
    assert "BIOOC_MAX_MEMORY_GB='lots' must be a positive number" in assert_one_line_error(proc, 2)


def test_sweep_nodes_are_held_to_the_scenario_step_limit(tmp_path):
    sweep = write_sweep(tmp_path, "nodes: [10, 1000000]")
    line = assert_one_line_error(biooc_cli_2gb("sweep", sweep, "-o", tmp_path / "out"), 2)
    assert "nodes[1]: N must be at most 5000, got 1000000" in line


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--dt", "1e-9"], "duration / dt = 5e+09 steps; at most 10000000"),
        (["--duration", "1e300"], "at most 10000000"),
        (["--duration", "inf"], "--duration: must be positive and finite, got inf"),
        (["--dt", "nan"], "--dt: must be positive and finite, got nan"),
        (["--dt", "1e-5"], "500000 steps needs an estimated"),
    ],
)
def test_a_simulation_over_budget_is_refused_before_it_allocates(tmp_path, args, words):
    out = tmp_path / "r.h5"
    line = assert_one_line_error(biooc_cli_2gb("simulate", PENDULUM, *args, "-o", out), 2)
    assert words in line
    assert not out.exists()
    assert leftovers(tmp_path) == []


def test_the_budget_admits_the_shipped_runs():
    from biooc.scenario.budget import check_nlp_budget, check_simulation_budget
    from biooc.scenario.load import load_scenario

    for path in sorted(SCENARIOS.glob("*.yaml")):
        spec = load_scenario(path).spec
        if spec.problem is not None:
            check_nlp_budget(len(spec.model.bodies), spec.problem.steps, len(spec.model.muscles))
        if spec.simulation is not None:
            sim = spec.simulation
            check_simulation_budget(len(spec.model.bodies), sim.dt, sim.duration)


# ----------------------------------------------------------------------------- 8 usage


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["solve", REACH, "--nodes", "many"], "'--nodes'"),
        (["solve"], "Missing argument"),
        (["solve", REACH, "--bogus"], "No such option: --bogus"),
        (["frobnicate"], "No such command 'frobnicate'"),
        (["export", "x.h5", "--format", "xls"], "'xls' is not one of 'csv', 'sto'"),
        (["sweep", "s.yaml", "--max-tasks", "0"], "--max-tasks: must be at least 1, got 0"),
    ],
)
def test_a_usage_error_is_one_line_with_one_hint(args, words):
    line = assert_one_line_error(biooc_cli(*args), 2)
    assert words in line
    assert line.endswith("--help')")  # the one hint


def test_a_bad_n_is_checked_by_the_schema_and_named_as_given(tmp_path):
    """--nodes is problem.steps set by the loader: the schema's own error, exit 2."""
    line = assert_one_line_error(
        biooc_cli("solve", REACH, "--nodes", "3", "-o", tmp_path / "r.h5"), 2
    )
    assert "problem.steps: N = 3 (--nodes, or a sweep's nodes): must be >= 4 (got 3)" in line
    assert not (tmp_path / "r.h5").exists()


# ----------------------------------------------------------------------------- 2 solver options


def _reach_with_solver(tmp_path: Path, lines: str) -> Path:
    text = REACH.read_text()
    assert text.count("\nsolver:\n") == 1
    path = tmp_path / "reach.yaml"
    path.write_text(text.replace("\nsolver:\n", "\nsolver:\n" + lines))
    return path


@pytest.mark.parametrize(
    ("lines", "words"),
    [
        ("  options: {output_file: VICTIM}\n", "'output_file' may not be set in a scenario"),
        ("  options: {option_file_name: VICTIM}\n", "'option_file_name' may not be set"),
        ("  options: {hsllib: VICTIM}\n", "it loads a library"),
        ("  options: {print_options_documentation: 'yes'}\n", "may not be set"),
        ("  options: {max_cpu_time: fast}\n", "'max_cpu_time' takes a number (real); found 'fast'"),
        ("  options: {max_cpu_time: -1}\n", "'max_cpu_time' must be in (0, inf); found -1"),
        ("  options: {acceptable_iter: 2.5}\n", "'acceptable_iter' takes an integer"),
        ("  options: {mu_strategy: fastest}\n", "takes one of monotone, adaptive"),
        ("  options: {mu_strategi: adaptive}\n", "did you mean 'mu_strategy'?"),
        ("  options: {tol: 1.0e-3}\n", "use solver.tol"),
        ("  linear_solver: superlu\n", "unknown linear solver 'superlu'"),
    ],
)
def test_scenario_solver_options_are_allowlisted_and_typed(tmp_path, lines, words):
    victim = tmp_path / "VICTIM"
    victim.write_text("precious\n")
    scenario = _reach_with_solver(tmp_path, lines.replace("VICTIM", str(victim)))
    out = tmp_path / "r.h5"
    line = assert_one_line_error(biooc_cli("solve", scenario, "--nodes", "6", "-o", out), 2)
    assert line.startswith(f"error: {scenario}:")
    assert "solver." in line
    assert words in line
    assert victim.read_text() == "precious\n"
    assert not out.exists()


def test_allowed_options_reach_ipopt(tmp_path):
    from biooc.scenario.load import load_scenario
    from biooc.solve.driver import solver_options

    scenario = _reach_with_solver(tmp_path, "  options: {acceptable_iter: 3.0, mu_init: 0.01}\n")
    opts = solver_options(load_scenario(scenario).spec).ipopt_options()
    assert opts["acceptable_iter"] == 3 and isinstance(opts["acceptable_iter"], int)
    assert opts["mu_init"] == 0.01


def test_an_unavailable_linear_solver_is_refused_before_any_file_is_touched(tmp_path):
    from biooc.solve.linear_solvers import linear_solver_available

    missing = next(s for s in ("ma57", "ma27", "pardiso", "ma97") if not linear_solver_available(s))
    scenario = _reach_with_solver(tmp_path, f"  linear_solver: {missing}\n")
    out = tmp_path / "reach.h5"
    earlier = b"an earlier result"
    out.write_bytes(earlier)
    line = assert_one_line_error(biooc_cli("solve", scenario, "--nodes", "6", "-o", out), 2)
    assert f"solver.linear_solver: linear solver {missing!r} is not available" in line
    assert out.read_bytes() == earlier
    assert sorted(p.name for p in tmp_path.iterdir()) == ["reach.h5", "reach.yaml"]


def test_the_registry_is_the_installed_ipopts():
    """Every option of :data:`IPOPT_REGISTRY` is registered by the installed Ipopt with the
    same kind and bounds (read from its own options documentation)."""
    import re

    from biooc.scenario.ipopt_options import IPOPT_REGISTRY

    code = (
        "import casadi as ca\n"
        "x = ca.SX.sym('x')\n"
        "o = {'ipopt.print_options_documentation': 'yes', 'ipopt.print_level': 5,\n"
        "     'ipopt.print_advanced_options': 'yes', 'print_time': 0}\n"
        "ca.nlpsol('s', 'ipopt', {'x': x, 'f': x**2}, o)(x0=1)\n"
    )
    doc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60
    ).stdout
    number = re.compile(r"^([a-z0-9_]+)\s+(\S+)\s+(<=|<)\s+\(\s*\S+\)\s+(<=|<)\s+(\S+)\s*$", re.M)
    string = re.compile(r'^([a-z0-9_]+)\s+\(".*"\)\s*$', re.M)
    numbers = {m[1]: m for m in number.finditer(doc)}
    strings = {m[1] for m in string.finditer(doc)}
    assert len(numbers) + len(strings) == len(IPOPT_REGISTRY)
    for name, entry in IPOPT_REGISTRY.items():
        if entry[0] == "string":
            assert name in strings, name
            continue
        m = numbers[name]
        assert (float(m[2]), m[3] == "<", float(m[5]), m[4] == "<") == entry[1:], name


# ----------------------------------------------------------------------------- 4 output paths


def _special_outputs(tmp_path: Path) -> dict[str, Path]:
    import os

    fifo = tmp_path / "fifo.h5"
    os.mkfifo(fifo)
    dangling = tmp_path / "dangling.h5"
    dangling.symlink_to(tmp_path / "nowhere.h5")
    to_dir = tmp_path / "to_dir.h5"
    (tmp_path / "adir").mkdir()
    to_dir.symlink_to(tmp_path / "adir")
    return {
        "a FIFO": fifo,
        "a dangling symlink": dangling,
        "a symlink to a directory": to_dir,
        "a directory": tmp_path / "adir",
    }


@pytest.mark.parametrize("command", ["simulate", "solve"])
def test_an_output_that_is_not_a_regular_file_is_refused_before_the_work(tmp_path, command):
    import os

    scenario = PENDULUM if command == "simulate" else REACH
    args = ["--duration", "0.05"] if command == "simulate" else ["--nodes", "6"]
    for kind, out in _special_outputs(tmp_path).items():
        before = os.lstat(out)
        proc = biooc_cli(command, scenario, *args, "-o", out)
        line = assert_one_line_error(proc, 2)
        assert line.startswith(f"error: cannot write {out}: it is "), line
        assert kind.split()[-1] in line
        after = os.lstat(out)
        assert (after.st_mode, after.st_ino) == (before.st_mode, before.st_ino)
    assert leftovers(tmp_path) == []
    assert leftovers(tmp_path / "adir") == []


def test_a_trailing_separator_names_a_directory(tmp_path):
    out = f"{tmp_path / 'newdir'}/"
    line = assert_one_line_error(
        biooc_cli("simulate", PENDULUM, "--duration", "0.05", "-o", out), 2
    )
    assert "names a directory" in line
    assert list(tmp_path.iterdir()) == []


def test_a_symlink_to_a_regular_file_is_written_through(tmp_path):
    target = tmp_path / "real.h5"
    target.write_bytes(b"old")
    link = tmp_path / "link.h5"
    link.symlink_to(target)
    proc = biooc_cli("simulate", PENDULUM, "--duration", "0.05", "-o", link)
    assert proc.returncode == 0, proc.stderr
    assert link.is_symlink()
    assert target.read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"


@pytest.mark.parametrize(
    ("where", "words"),
    [
        ("/proc/biooc-result.h5", "cannot write /proc/biooc-result.h5: "),
        ("NAME", "the file name is too long for the file system"),
    ],
)
def test_temp_file_errors_are_one_line(tmp_path, where, words):
    out = where if where != "NAME" else str(tmp_path / ("a" * 250 + ".h5"))
    line = assert_one_line_error(
        biooc_cli("simulate", PENDULUM, "--duration", "0.05", "-o", out), 2
    )
    assert words in line
    assert leftovers(tmp_path) == []


def test_a_long_valid_scenario_name_is_refused_before_the_solve(tmp_path):
    text = REACH.read_text().replace("name: reach\n", f"name: {'r' * 300}\n", 1)
    scenario = tmp_path / "long.yaml"
    scenario.write_text(text)
    (tmp_path / "results").mkdir()
    proc = biooc_cli("solve", scenario, "--nodes", "6", cwd=tmp_path)
    assert "too long for the file system" in assert_one_line_error(proc, 2)
    assert list((tmp_path / "results").iterdir()) == []


def test_a_read_only_file_system_is_one_line(tmp_path, monkeypatch):
    import errno
    import tempfile

    from biooc.errors import ResultError
    from biooc.results.atomic import check_output_file, write_atomically

    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    for call in (lambda p: check_output_file(p), lambda p: write_atomically(p, print)):
        with pytest.raises(ResultError, match="the file system is read-only"):
            call(tmp_path / "r.h5")


def test_a_sweep_output_that_is_a_file_is_refused(tmp_path):
    sweep = write_sweep(tmp_path, "nodes: 6\nseeds: 1")
    out = tmp_path / "out"
    out.write_text("not a directory\n")
    line = assert_one_line_error(biooc_cli("sweep", sweep, "-o", out), 2)
    assert "it is a file, not a directory" in line
    assert out.read_text() == "not a directory\n"


def test_ipopt_refusing_its_options_is_an_error_not_a_result(tmp_path):
    """A linear solver that reaches Ipopt past the checks (a library caller's
    SolverOptions) and that Ipopt cannot load ends in Invalid_Option at iteration 0: a
    ScenarioError (exit 2), never a SolverResult that could be written over a file."""
    from biooc.errors import ScenarioError
    from biooc.scenario.build import build_problem
    from biooc.scenario.load import load_scenario
    from biooc.solve.driver import solve_problem, solver_options
    from biooc.solve.linear_solvers import linear_solver_available

    missing = next(s for s in ("ma57", "ma27", "pardiso") if not linear_solver_available(s))
    spec = load_scenario(REACH).spec
    options = solver_options(spec)
    options.linear_solver = missing
    with pytest.raises(ScenarioError, match="Invalid_Option"):
        solve_problem(build_problem(spec.with_steps(6)), options)


def test_compare_over_the_memory_budget_is_refused_before_any_task(tmp_path):
    out = tmp_path / "cmp"
    proc = biooc_cli_2gb(
        "compare", REACH, "--criteria", "effort,jerk", "--nodes", "20", "-o", out,
        env={"BIOOC_MAX_MEMORY_GB": "0.1"},
    )  # fmt: skip
    line = assert_one_line_error(proc, 2)
    assert "N = 20 steps and 3 bodies needs an estimated" in line
    assert not out.exists()
