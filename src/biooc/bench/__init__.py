"""``make bench``: the benchmarks of biooc. ``python -m biooc.bench`` (:mod:`.__main__`)
prints the tables of the torque- and muscle-driven scenarios, the refinement studies
(:mod:`.refinement`), the muscle path modes and the cylinder wrap (:mod:`.paths`), the report
(:mod:`.report`) and the forward simulation speed (:mod:`.simulation`), and writes
results/bench.json; ``--multistart`` (:mod:`.multistart`), ``--starts-table``
(:mod:`.starts`), ``--cache`` and ``--scaling`` (:mod:`.cache`) run one study instead.
Beside it: the sweep (:mod:`.sweep`), the OpenSim reference table (:mod:`.osim`, a process
of its own) and the muscle examples E1/E2 (:mod:`.examples`).

This module holds what the benchmarks share: the scenario lists, one solve of a shipped
scenario through the pipeline, a scenario's row of figures, and the table and JSON writers.
"""

from __future__ import annotations

import biooc._threads  # noqa: F401  (one BLAS/OpenMP thread, before numpy loads)

# isort: split
import json
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from biooc.results.atomic import write_atomically

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"
TORQUE_SCENARIOS = ("reach", "reach_mintime", "finger_grasp", "steering")
MUSCLE_SCENARIOS = ("arm_lift", "weight_lift", "shelf", "throw", "shotput")


def solve_scenario(
    name: str,
    steps: int | None = None,
    criterion: str | None = None,
    variant: str | None = None,
    muscle_path: str | None = None,
    solver: dict | None = None,
    overrides: dict | None = None,
    perturb_seed: int | None = None,
    perturbation: float = 0.1,
    ipopt: dict | None = None,
):
    from biooc.pipeline import pipeline

    pipe = pipeline()
    start = time.perf_counter()
    loaded = pipe.load(
        SCENARIOS / f"{name}.yaml",
        criterion=criterion,
        variant=variant,
        overrides=overrides,
        steps=steps,
    )
    if muscle_path is not None:
        loaded.spec.model.muscle_path = muscle_path
    if solver:
        loaded.spec.solver = loaded.spec.solver.model_copy(update=solver)
    if ipopt:  # further Ipopt options, kept with the scenario's own
        options = {**loaded.spec.solver.options, **ipopt}
        loaded.spec.solver = loaded.spec.solver.model_copy(update={"options": options})
    setup = pipe.build(loaded)
    motion = pipe.solve(loaded, setup, seed=perturb_seed, perturbation=perturbation).motion
    return loaded, setup, motion, time.perf_counter() - start


def scenario_row(name: str, variant: str | None = None) -> dict:
    """Benchmark figures of one scenario's default problem."""
    _, _, motion, total = solve_scenario(name, variant=variant)
    res, d = motion.result, motion.diagnostics
    L = max(float(np.abs(d.angular_momentum).max()), 1e-300)
    row = {
        "scenario": name + (f" ({variant})" if variant else ""),
        "status": res.status,
        "iterations": res.iterations,
        "ipopt_wall_time_s": res.wall_time_s,
        "total_wall_time_s": total,
        "nlp_function_share": res.nlp_function_time_s / res.wall_time_s if res.wall_time_s else 0,
        "objective": res.objective,
        "final_point_error_m": motion.final_point_error,
        "final_momentum_Ns": motion.final_momentum,
        "max_constraint_residual": d.max_constraint_residual,
        "momentum_residual_rel": d.max_momentum_residual / L,
    }
    if motion.muscles:
        acts = np.concatenate([m["activation"] for m in motion.muscles.values()])
        forces = np.concatenate([m["force"] for m in motion.muscles.values()])
        row["activation_range"] = [float(acts.min()), float(acts.max())]
        row["min_muscle_force_N"] = float(forces.min())
    if res.terms.get("throw_distance") is not None:
        row["final_hand_speed_along_throw_m_s"] = -res.terms["throw_distance"]
    return row


def table(title: str, rows: list[dict], columns: tuple[str, ...]) -> Table:
    table = Table(title=title)
    for col in columns:
        table.add_column(col)
    for r in rows:
        table.add_row(*[f"{r[c]:.5g}" if isinstance(r[c], float) else str(r[c]) for c in columns])
    return table


def save_rows(console: Console, out: Path, rows: list[dict]) -> None:
    """Write benchmark rows as JSON, atomically."""
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = json.dumps(rows, indent=2)
    write_atomically(out, lambda tmp: tmp.write_text(payload))
    console.print(f"wrote {out}")
