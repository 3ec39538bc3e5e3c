"""The worker of the ``shipped_results`` fixture (tests/conftest.py), in a module of its own:
a spawned process imports it without the conftest's set-up (which makes a new cache
directory); the workers inherit the suite's cache directory and settings."""

from __future__ import annotations

from pathlib import Path

# Time steps per solve: coarse enough to keep the suite fast, fine enough that every scenario
# stays feasible (shotput's 20 degree per-step bound needs its 15 steps) and converges;
# arm26_reach at N = 20 (47 iterations, 7 s), the N its OpenSim playback test runs at.
TEST_STEPS = {"shotput": 15, "throw": 15, "arm26_reach": 20}
DEFAULT_STEPS = 10

# the muscle scenarios, 10-12 s each (the others take 0.3-2.3 s)
SLOW_SHIPPED = ("arm26_reach", "arm_lift", "shelf", "shotput", "throw", "weight_lift")


def run_shipped(scenario: Path, out: Path) -> None:
    """One result of the ``shipped_results`` fixture (in a worker process)."""
    import biooc._threads  # noqa: F401
    from biooc.run.simulate import run_simulation
    from biooc.run.solve import run_solve
    from biooc.scenario.load import load_scenario

    if load_scenario(scenario).spec.problem is None:
        run_simulation(scenario, output=out, duration=0.5, quiet=True)
    else:
        steps = TEST_STEPS.get(scenario.stem, DEFAULT_STEPS)
        # one start: the scenarios' solver.starts multiply a solve's time
        run_solve(scenario, output=out, nodes=steps, starts=1, quiet=True)
