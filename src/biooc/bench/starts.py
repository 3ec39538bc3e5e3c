"""The spread of K starts per shipped muscle scenario (``python -m biooc.bench --starts-table
16``, results/starts_bench.json): how reproducible is one solve, and which K makes it so.

Each scenario is solved at its shipped N from seeds 0..K-1 exactly as ``biooc solve
SCENARIO --starts K`` does (:func:`biooc.run.solve.run_solve`: seed 0 the scenario's guess,
the others its seeded perturbations, on local worker processes). A row gives the best,
median and worst objective of the successful starts, the fraction of all starts within 1 %
of the best, and for every k the best of seeds 0..k-1 relative to the K-start best; the
smallest k within 0.5 % is the K that reproduces the K-start answer (``k_reproducible``).
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np
from rich.console import Console

from biooc.bench import SCENARIOS, save_rows, table

# (scenario, variant): the shipped muscle-driven scenarios, with the variant issue 14 names
STARTS_SCENARIOS = (
    ("arm_lift", None),
    ("weight_lift", None),
    ("weight_lift", "mass_10"),
    ("shelf", None),
    ("arm26_reach", None),
    ("throw", None),
    ("shotput", None),
)
NEAR_BEST_FRACTION = 0.01  # "within 1 % of the best"
REPRODUCIBLE_FRACTION = 0.005  # a K is enough when its best is within 0.5 % of the overall best
STARTS_COLUMNS = ("scenario", "n_starts", "n_succeeded", "best", "median", "worst",
                  "fraction_within_1_percent", "best_seed", "k_reproducible",
                  "wall_time_s")  # fmt: skip


def label(name: str, variant: str | None) -> str:
    """A scenario's name in the table: ``weight_lift-mass_10`` for a variant."""
    return name + (f"-{variant}" if variant else "")


def relative_gap(value: float, best: float) -> float:
    """(value - best) / |best|, dimensionless; |best| is kept off zero (1e-300)."""
    return (value - best) / max(abs(best), 1e-300)


def _succeeded(start: dict) -> bool:
    return bool(start["success"]) and math.isfinite(start["objective"])


def starts_row(scenario: str, starts: list[dict]) -> dict:
    """The spread of one scenario's starts.

    Parameters
    ----------
    scenario
        The scenario's label.
    starts
        One dict per start, in seed order: ``seed``, ``success`` (bool), ``objective`` (the
        criterion's unit; may be negative, e.g. minus a speed), optionally ``status``,
        ``iterations``, ``wall_time_s``.

    Returns
    -------
    dict
        ``scenario``, ``n_starts``, ``n_succeeded``; ``best``, ``median``, ``worst`` of the
        successful starts' objectives (NaN when none succeeded); ``fraction_within_1_percent``:
        the fraction of all starts that succeeded with an objective at most best + 1 % |best|;
        ``best_seed``; ``best_of_first_k_rel``: for k = 1..n_starts, the best of the first k
        starts relative to the overall best (:func:`relative_gap`; None while none of them
        succeeded); ``k_reproducible``: the smallest k whose gap is at most 0.5 % (None when
        nothing succeeded); ``starts``: the rows given.
    """
    ok = [r for r in starts if _succeeded(r)]
    row = {"scenario": scenario, "n_starts": len(starts), "n_succeeded": len(ok)}
    if not ok:
        nan = float("nan")
        return {**row, "best": nan, "median": nan, "worst": nan,
                "fraction_within_1_percent": 0.0, "best_seed": None,
                "best_of_first_k_rel": [None] * len(starts), "k_reproducible": None,
                "starts": starts}  # fmt: skip
    objectives = [r["objective"] for r in ok]
    best_start = min(ok, key=lambda r: r["objective"])
    best = best_start["objective"]
    near = sum(v <= best + NEAR_BEST_FRACTION * abs(best) for v in objectives)
    curve: list[float | None] = []
    running = math.inf
    for r in starts:
        if _succeeded(r):
            running = min(running, r["objective"])
        curve.append(relative_gap(running, best) if math.isfinite(running) else None)
    k = next(i + 1 for i, g in enumerate(curve) if g is not None and g <= REPRODUCIBLE_FRACTION)
    return {
        **row,
        "best": float(best),
        "median": float(np.median(objectives)),
        "worst": float(max(objectives)),
        "fraction_within_1_percent": near / len(starts),
        "best_seed": best_start["seed"],
        "best_of_first_k_rel": curve,
        "k_reproducible": k,
        "starts": starts,
    }


def solve_starts(name: str, variant: str | None, n_starts: int, workers: int | None) -> list[dict]:
    """One scenario from seeds 0..n_starts-1 at its shipped N, as ``biooc solve --starts``.

    Returns
    -------
    list of dict
        One row per start: ``seed``, ``status``, ``success``, ``iterations``, ``objective``,
        ``wall_time_s`` (Ipopt, s); all ``error`` when no start produced a result.
    """
    from biooc.errors import BioocError
    from biooc.run.solve import run_solve

    with tempfile.TemporaryDirectory(prefix="biooc-starts-bench-") as tmp:
        try:
            _, outcome = run_solve(
                SCENARIOS / f"{name}.yaml",
                output=Path(tmp) / "best.h5",
                variant=variant,
                starts=n_starts,
                workers=workers,
            )
        except BioocError as exc:
            nan = float("nan")
            return [{"seed": s, "status": "error", "success": False, "iterations": -1,
                     "objective": nan, "wall_time_s": nan, "error": str(exc)}
                    for s in range(n_starts)]  # fmt: skip
    return outcome.rows


def starts_table(
    console: Console,
    n_starts: int,
    out: Path,
    names: list[str] | None = None,
    workers: int | None = None,
) -> list[dict]:
    """Solve every scenario of :data:`STARTS_SCENARIOS` (or those whose :func:`label` is in
    ``names``) from ``n_starts`` starts, print the table and write the rows to ``out`` after
    each scenario (so an interrupted run keeps what it measured).

    Returns
    -------
    list of dict
        One :func:`starts_row` per scenario, plus ``wall_time_s``: the scenario's whole
        multi-start (build, solves and write), s.
    """
    if n_starts < 2:
        raise ValueError(f"--starts-table needs at least 2 starts, got {n_starts}")
    chosen = [(n, v) for n, v in STARTS_SCENARIOS if names is None or label(n, v) in names]
    rows = []
    for name, variant in chosen:
        console.print(f"{label(name, variant)}: {n_starts} starts ...")
        start = time.perf_counter()
        starts = solve_starts(name, variant, n_starts, workers)
        row = starts_row(label(name, variant), starts)
        row["wall_time_s"] = time.perf_counter() - start
        rows.append(row)
        save_rows(console, out, rows)
    console.print(table(f"muscle-driven scenarios from {n_starts} starts", rows, STARTS_COLUMNS))
    for r in rows:
        gaps = ", ".join("-" if g is None else f"{100 * g:.3g}" for g in r["best_of_first_k_rel"])
        console.print(f"{r['scenario']}: best of the first k starts - best, % of |best|: {gaps}")
    return rows
