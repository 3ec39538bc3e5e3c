"""Benchmark of the muscle examples E1/E2 of Maas (2014) sec. 6.1.1.5 (:mod:`biooc.examples`):
every case with every integrator, summarised by :func:`~biooc.examples.integrators.run_summary`.
"""

from __future__ import annotations

from collections.abc import Callable

from biooc.errors import SimulationError
from biooc.examples.arm import simulate_arm_lift
from biooc.examples.integrators import MuscleRun, run_summary
from biooc.examples.point_mass import E1_CASES, simulate_point_mass
from biooc.mechanics.integrators import INTEGRATORS


def _summary_or_failure(run: Callable[[], MuscleRun], integrator: str) -> dict:
    try:
        return run_summary(run())
    except SimulationError as exc:  # a diverging baseline is a result, not a crash
        return {"integrator": integrator, "failed": str(exc)}


def bench_examples(
    e1_dt: float = 1e-3,
    e2_dt: float = 1e-4,
    e2b_t_end: float = 100.0,
    e2b_integrators: tuple[str, ...] = ("variational", "rk4"),
    e2b_period: float = 1.0,
) -> dict:
    """All examples with every integrator: E1 (three cases), E2a (1 s), E2b (square-wave
    stimulus of ``e2b_period`` s over ``e2b_t_end`` s, by default only variational and RK4:
    1e6 steps each, several minutes). For ``make bench``.

    Returns
    -------
    ``{"E1a": {integrator: summary}, ..., "E2a": {...}, "E2b": {...}}`` of :func:`run_summary`;
    an integrator that fails (RK4 is unstable on the stiff CC dynamics of E1b_mass at
    dt = 1e-3) gets ``{"failed": message}``.
    """
    out: dict = {}
    for name, case in E1_CASES.items():
        out[name] = {
            k: _summary_or_failure(
                lambda k=k, c=case: simulate_point_mass(
                    c["mass"], c["gearing"], e1_dt, c["t_end"], k
                ),
                k,
            )
            for k in INTEGRATORS
        }
    out["E2a"] = {
        k: _summary_or_failure(lambda k=k: simulate_arm_lift(e2_dt, 1.0, k), k) for k in INTEGRATORS
    }
    out["E2b"] = {
        k: _summary_or_failure(
            lambda k=k: simulate_arm_lift(
                e2_dt, e2b_t_end, k, stimulus="square", period=e2b_period
            ),
            k,
        )
        for k in e2b_integrators
    }
    return out
