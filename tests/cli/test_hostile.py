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
        (["solve", REACH, "--nodes", "3"], "--nodes: must be between 4 and 5000, got 3"),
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
