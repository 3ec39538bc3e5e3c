"""``biooc check`` for muscle example results (E1, E2; kind ``muscle_example``).

Such a file has no director chain to rebuild; instead it is checked by

- its own energy balance: the stored Echec equals ``E_n+1 - E_n - W_n+1`` of the stored
  energy and muscle work, Eerr equals ``100 Echec / W`` (Maas (2014) (6.14)-(6.16));
- an independent recomputation: the example is simulated again from the resolved scenario
  the file stores (same integrator, step and tolerances) and every stored series
  (coordinates, muscle length, CC length, force, activation, energy, work, angular momentum)
  must agree to round-off. Runs above ``MAX_RESIMULATED_STEPS`` steps are not re-simulated
  (reported in the figures).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

MAX_RESIMULATED_STEPS = 200_000
TOL_SERIES = 1e-9  # relative to each series' largest magnitude


def check_example(path: str | Path):
    """Check one muscle example result; returns a :class:`~biooc.results.checks.CheckReport`.

    Raises
    ------
    ResultError
        The file lacks a dataset of the layout or its stored scenario does not validate.
    """
    from pydantic import ValidationError

    from biooc.errors import ResultError
    from biooc.examples.scenario import ExampleScenario, simulate_example
    from biooc.results.checks import CheckReport
    from biooc.results.example_hdf5 import run_series
    from biooc.results.read import read_result

    path = Path(path)
    report = CheckReport(path)
    result = read_result(path)
    stored = result.example_series()
    d = result.diagnostics
    E, W, echec, eerr = d.energy_total, d.muscle_work, d.energy_error, d.energy_error_percent
    time = result.time
    integrator = result.provenance.integrator
    try:
        spec = ExampleScenario.model_validate(yaml.safe_load(result.scenario.resolved))
    except (ValidationError, yaml.YAMLError) as exc:
        msg = f"{path}: the stored scenario does not validate ({type(exc).__name__})"
        raise ResultError(msg) from None
    sim = spec.simulation
    problems = report.problems
    if integrator != sim.integrator:
        problems.append(f"integrator {integrator!r} differs from the stored scenario's")
    if len(time) != sim.n_steps + 1 or np.abs(np.diff(time) - sim.dt).max(initial=0) > 1e-9:
        problems.append(f"time is not the grid of {sim.n_steps} steps of {sim.dt:g} s")
        return report
    scale_W = max(float(np.abs(W).max(initial=0.0)), 1e-300)
    balance = float(np.abs(np.diff(E) - W - echec).max(initial=0.0))
    report.figures["energy_balance_rel"] = balance / scale_W
    if balance > 1e-9 * scale_W:
        problems.append(f"energy_error differs from dE - W by {balance:.2e} J")
    ok = W != 0
    pct = np.abs(eerr[ok] - 100 * echec[ok] / W[ok]).max(initial=0.0)
    if pct > 1e-9 or not np.all(np.isnan(eerr[~ok])):
        problems.append(f"energy_error_percent differs from 100 Echec / W by {pct:.2e} %")
    if sim.n_steps > MAX_RESIMULATED_STEPS:
        report.figures["resimulated_steps"] = 0.0
        return report
    run = simulate_example(spec)
    fresh = run_series(run)
    worst = 0.0
    for name, value in stored.items():
        again = np.reshape(fresh[name], value.shape) if fresh[name].size == value.size else None
        if again is None:
            problems.append(f"{name} has shape {value.shape}, the re-simulation gives another")
            continue
        scale = max(float(np.abs(again).max(initial=0.0)), 1e-300)
        dev = float(np.abs(value - again).max(initial=0.0)) / scale
        worst = max(worst, dev)
        if dev > TOL_SERIES:
            problems.append(f"{name} differs from a re-simulation by {dev:.2e} relative")
    report.figures["resimulation_rel"] = worst
    report.figures["resimulated_steps"] = float(sim.n_steps)
    return report
