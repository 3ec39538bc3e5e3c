"""Fixtures shared across the test folders: one result file per shipped scenario, and the
muscle example results (tests/examples, tests/report)."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

# The suite uses a cache of its own (never the user's) and never compiles in the background:
# the tests of the compiled cache compile on purpose (tests/transcription/test_cache.py).
_CACHE = tempfile.mkdtemp(prefix="biooc-test-cache-")
os.environ["BIOOC_CACHE_DIR"] = _CACHE
os.environ["BIOOC_COMPILE"] = "off"
# one BLAS/OpenMP thread, as every biooc command and worker runs (before numpy loads)
import biooc._threads  # noqa: E402, F401


def pytest_sessionfinish(session, exitstatus):
    shutil.rmtree(_CACHE, ignore_errors=True)


SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"

from tests._shipped import DEFAULT_STEPS, SLOW_SHIPPED, run_shipped  # noqa: E402


def shipped_scenarios() -> list[Path]:
    """Every scenario file that ships in scenarios/."""
    return sorted(SCENARIOS.glob("*.yaml"))


@pytest.fixture(scope="session")
def shipped_results(tmp_path_factory) -> dict[str, Path]:
    """Solve (or, without a problem section, simulate) every shipped scenario once per session.

    Returns a mapping of scenario file stem to its result file. Solves use a coarse mesh
    (``tests._shipped.TEST_STEPS``); simulations run for 0.5 s.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    out_dir = tmp_path_factory.mktemp("shipped")
    jobs = [(scenario, out_dir / f"{scenario.stem}.h5") for scenario in shipped_scenarios()]
    # on two spawned processes (the suite runs on one core otherwise), the slowest first
    jobs.sort(key=lambda job: job[0].stem not in SLOW_SHIPPED)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        for future in [pool.submit(run_shipped, *job) for job in jobs]:
            future.result()
    return {scenario.stem: out for scenario, out in sorted(jobs)}


@pytest.fixture(scope="session")
def activation_dynamics_result(tmp_path_factory) -> Path:
    """arm_lift with ``--variant activation_dynamics`` (issue 17) at N = 10, solved once per
    session: the result file the activation checks, the replay and the report tests read."""
    from biooc.run.solve import run_solve

    out = tmp_path_factory.mktemp("activation") / "arm_lift_activation_dynamics.h5"
    run_solve(
        SCENARIOS / "arm_lift.yaml", output=out, nodes=DEFAULT_STEPS,
        variant="activation_dynamics", starts=1, quiet=True,
    )  # fmt: skip
    return out


@pytest.fixture(scope="session")
def example_results(tmp_path_factory) -> dict[str, Path]:
    """Muscle example results: ``e1a`` (variational), ``e1a-rk4`` and ``e2a`` (0.05 s of the
    arm lift), as written by ``biooc simulate scenarios/examples/...``."""
    from biooc.run.simulate import run_simulation

    out = tmp_path_factory.mktemp("examples")
    runs = {
        "e1a": ("e1a", "variational", None),
        "e1a-rk4": ("e1a", "rk4", None),
        "e2a": ("e2a", "variational", 0.05),
    }
    return {
        stem: run_simulation(
            SCENARIOS / "examples" / f"{name}.yaml",
            output=out / f"{stem}.h5",
            integrator=integrator,
            duration=duration,
            quiet=True,
        )
        for stem, (name, integrator, duration) in runs.items()
    }
