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

# Time steps per solve: coarse enough to keep the suite fast, fine enough that every scenario
# stays feasible (shotput's 20 degree per-step bound needs its 15 steps) and converges;
# arm26_reach at N = 20 (47 iterations, 7 s), the N its OpenSim playback test runs at.
_TEST_STEPS = {"shotput": 15, "throw": 15, "arm26_reach": 20}
_DEFAULT_STEPS = 10


def shipped_scenarios() -> list[Path]:
    """Every scenario file that ships in scenarios/."""
    return sorted(SCENARIOS.glob("*.yaml"))


@pytest.fixture(scope="session")
def shipped_results(tmp_path_factory) -> dict[str, Path]:
    """Solve (or, without a problem section, simulate) every shipped scenario once per session.

    Returns a mapping of scenario file stem to its result file. Solves use a coarse mesh
    (``_TEST_STEPS``); simulations run for 0.5 s.
    """
    from biooc.run.simulate import run_simulation
    from biooc.run.solve import run_solve
    from biooc.scenario.load import load_scenario

    out_dir = tmp_path_factory.mktemp("shipped")
    results = {}
    for scenario in shipped_scenarios():
        out = out_dir / f"{scenario.stem}.h5"
        if load_scenario(scenario).spec.problem is None:
            run_simulation(scenario, output=out, duration=0.5, quiet=True)
        else:
            steps = _TEST_STEPS.get(scenario.stem, _DEFAULT_STEPS)
            # one start: the scenarios' solver.starts multiply a solve's time
            run_solve(scenario, output=out, nodes=steps, starts=1, quiet=True)
        results[scenario.stem] = out
    return results


@pytest.fixture(scope="session")
def activation_dynamics_result(tmp_path_factory) -> Path:
    """arm_lift with ``--variant activation_dynamics`` (issue 17) at N = 10, solved once per
    session: the result file the activation checks, the replay and the report tests read."""
    from biooc.run.solve import run_solve

    out = tmp_path_factory.mktemp("activation") / "arm_lift_activation_dynamics.h5"
    run_solve(
        SCENARIOS / "arm_lift.yaml", output=out, nodes=_DEFAULT_STEPS,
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
