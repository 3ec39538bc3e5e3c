"""``biooc solve``: one start through the pipeline, or K starts on local workers with the
best feasible optimum written."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biooc.pipeline import summary_line, write_motion
from biooc.results.atomic import check_output_file
from biooc.results.starts import write_starts
from biooc.run.console import console, derived_output, ipopt_progress, partial_output


def solve_scenario(loaded, *, init: Path | None = None, quiet: bool = False):
    """Build and solve a loaded scenario's problem (:mod:`biooc.pipeline`); returns
    (setup, OptimalMotion)."""
    from biooc.pipeline import pipeline

    pipe = pipeline()
    setup = pipe.build(loaded)
    criterion = " + ".join(c.name for c in setup.problem.criteria)
    progress, report = ipopt_progress(f"{loaded.spec.name} [{criterion}]", quiet)
    with progress:
        solved = pipe.solve(loaded, setup, init=init, report=report)
    return setup, solved.motion


def run_solve(
    scenario: Path,
    *,
    output: Path | None = None,
    criterion: str | None = None,
    nodes: int | None = None,
    init: Path | None = None,
    variant: str | None = None,
    quiet: bool = False,
    keep_partial: bool = False,
    starts: int | None = None,
    workers: int | None = None,
) -> tuple[Path, object]:
    """``biooc solve``: solve, write, print the summary; returns (file, OptimalMotion).

    Raises
    ------
    InterruptError
        On SIGINT (Ctrl-C): Ipopt stops at its next iteration and nothing is written, except
        with ``keep_partial`` the last iterate to :func:`partial_output` (solver/success
        false, status ``interrupted``). A file already at the target is left untouched.
    """
    from biooc.errors import InterruptError
    from biooc.scenario.load import load_scenario
    from biooc.solve.ipopt import stop_on_interrupt

    loaded = load_scenario(scenario, variant=variant, criterion=criterion, steps=nodes)
    out = Path(output) if output else Path(loaded.spec.output.file)
    if output is None:
        out = derived_output(out, variant, criterion)
    check_output_file(out)
    from biooc.solve.linear_solvers import check_linear_solver

    where = f"{loaded.path}: solver.linear_solver"
    check_linear_solver(loaded.spec.solver.linear_solver, where=where)
    k = starts if starts is not None else loaded.spec.solver.starts
    if k > 1:
        if init is not None:
            from biooc.errors import ScenarioError

            msg = "--init starts from one result: give --starts 1 with it"
            raise ScenarioError(msg, path=f"{loaded.path}: solver.starts")
        return _run_starts(loaded, scenario, out, k, criterion=criterion, nodes=nodes,
                           variant=variant, workers=workers, quiet=quiet)  # fmt: skip
    with stop_on_interrupt() as interrupt:
        setup, motion = solve_scenario(loaded, init=init, quiet=quiet)
    if interrupt.requested:
        msg = f"interrupted after {motion.result.iterations} Ipopt iterations; "
        if keep_partial:
            partial = write_motion(partial_output(out), loaded, setup, motion)
            msg += f"wrote the partial result {partial} (solver/success = false)"
        else:
            msg += f"nothing was written ({out} is unchanged; --keep-partial keeps the iterate)"
        raise InterruptError(msg)
    write_motion(out, loaded, setup, motion)
    if not quiet:
        console.print(summary_line(loaded.spec.name, motion) + f" Wrote {out}", soft_wrap=True)
    return out, motion


@dataclass
class StartsOutcome:
    """The best of K starts (``result.success`` / ``result.status`` as a motion's) and the
    spread: one row per start (seed, status, success, iterations, objective, wall_time_s)."""

    result: object
    rows: list
    best_seed: int | None


def spread_line(rows: list[dict]) -> str:
    """best, median and how many starts landed within 1 % of the best (successes only)."""
    ok = sorted(r["objective"] for r in rows if r["success"])
    if not ok:
        return f"{len(rows)} starts, none succeeded"
    best, median = ok[0], float(np.median(ok))
    near = sum(v <= best + 0.01 * abs(best) for v in ok)
    return (
        f"{len(rows)} starts, {len(ok)} succeeded: best {best:.6g}, median {median:.6g}, "
        f"{near} within 1 % of the best"
    )


def _run_starts(loaded, scenario: Path, out: Path, starts: int, *, criterion, nodes, variant,
                workers, quiet):  # fmt: skip
    """K deterministic starts (seed 0 the plain guess, the others perturbed) as tasks on local
    worker processes; the best feasible optimum is written with ``solver/starts``."""
    import shutil
    import tempfile
    from types import SimpleNamespace

    from biooc.errors import InterruptError
    from biooc.results.atomic import write_atomically
    from biooc.sweep.executors import default_workers, make_executor
    from biooc.sweep.runner import execute
    from biooc.sweep.tasks import Task

    name = loaded.spec.name
    tasks = [
        Task(
            scenario_path=str(scenario),
            scenario_text=loaded.text,
            variant=variant,
            criterion=criterion,
            nodes=nodes,
            seed=seed,
            cell="starts",
            filename=f"start-{seed}.h5",
        )
        for seed in range(starts)
    ]
    n_workers = workers or min(starts, default_workers())
    with tempfile.TemporaryDirectory(prefix="biooc-starts-") as tmp:
        outcomes, interrupted = execute(
            tasks, Path(tmp), lambda: make_executor(n_workers, None), resume=False, quiet=quiet,
            label=f"{name} starts", line=lambda o: o.summary or f"{o.name}: failed: {o.error}",
        )  # fmt: skip
        if interrupted:
            msg = f"interrupted; nothing was written ({out} is unchanged)"
            raise InterruptError(msg)
        rows = [
            {
                "seed": t.seed,
                "status": o.status,
                "success": bool(o.success),
                "iterations": -1 if o.iterations is None else int(o.iterations),
                "objective": float("nan") if o.objective is None else float(o.objective),
                "wall_time_s": float("nan") if o.wall_time_s is None else float(o.wall_time_s),
            }
            for t, o in zip(tasks, outcomes, strict=True)
        ]
        ok = [r for r in rows if r["success"]]
        best = min(ok, key=lambda r: r["objective"]) if ok else None
        chosen = best or next((r for r in rows if r["status"] != "error"), None)
        if chosen is None:
            pairs = zip(tasks, outcomes, strict=True)
            errors = "; ".join(f"seed {t.seed}: {o.error}" for t, o in pairs)
            from biooc.errors import BioocError

            raise BioocError(f"no start produced a result: {errors}")
        source = Path(tmp) / f"start-{chosen['seed']}.h5"

        def write(path: Path) -> None:
            shutil.copyfile(source, path)
            write_starts(path, rows, chosen["seed"], spread_line(rows))

        write_atomically(out, write)
    if not quiet:
        console.print(
            f"{name}: best of {starts} starts is seed {chosen['seed']} ({chosen['status']}); "
            + spread_line(rows)
            + f". Wrote {out}",
            soft_wrap=True,
        )
    result = SimpleNamespace(success=chosen["success"], status=chosen["status"])
    return out, StartsOutcome(result, rows, best["seed"] if best else None)
