"""``biooc compare``: every criterion of a scenario (or of every shipped scenario) solved and
evaluated by the others, as one job on local workers; a CSV table."""

from __future__ import annotations

import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

from biooc.run.console import console

COMPARE_SCENARIOS = (
    "shotput", "throw", "shelf", "weight_lift", "arm_lift", "reach", "steering", "finger_grasp",
)  # fmt: skip


def shipped_scenario_dir() -> Path:
    """``scenarios/`` of the working directory where there is one, else the project's."""
    here = Path("scenarios")
    if (here / "reach.yaml").is_file():
        return here
    return Path(__file__).resolve().parents[2] / "scenarios"


def _compare_tasks(scenario: Path, criteria: list[str], nodes, variant, prefix: str = ""):
    """(name, tasks) of one scenario's compare: one task per criterion."""
    from biooc.scenario.load import load_scenario
    from biooc.sweep.tasks import Task

    base = load_scenario(scenario, variant=variant, steps=nodes)
    name = base.spec.name + (f"-{variant}" if variant else "")
    for c in criteria:  # every criterion valid before anything runs
        load_scenario(scenario, variant=variant, criterion=c, steps=nodes)
    from biooc.solve.linear_solvers import check_linear_solver

    where = f"{base.path}: solver.linear_solver"
    check_linear_solver(base.spec.solver.linear_solver, where=where)
    if base.spec.problem is not None:  # the budget before any task runs (exit 2)
        from biooc.scenario.budget import check_nlp_budget

        model, steps = base.spec.model, base.spec.problem.steps
        check_nlp_budget(len(model.bodies), steps, len(model.muscles), where=str(base.path))
    tasks = [
        Task(
            scenario_path=str(scenario),
            scenario_text=base.text,
            variant=variant,
            criterion=crit,
            nodes=nodes,
            cell=f"{prefix}{crit}",
            filename=f"{name}-{crit}.h5",
            evaluate=tuple(criteria),
        )
        for crit in criteria
    ]
    return name, base, tasks


def _compare_rows(tasks, outcomes, out_dir: Path, criteria: list[str], spiral: bool) -> list[dict]:
    rows = []
    for task, out in zip(tasks, outcomes, strict=True):
        row = {
            "scenario": Path(task.scenario_path).stem,
            "criterion": task.criterion,
            "status": out.status,
            "success": out.success,
            "iterations": out.iterations,
            "wall_time_s": None if out.wall_time_s is None else round(out.wall_time_s, 3),
            "task_time_s": None if out.task_time_s is None else round(out.task_time_s, 3),
            "objective": out.objective,
            "built": out.built,
            "worker": out.worker,
            "file": str(out_dir / task.filename) if out.status != "error" else "",
        }
        row.update({f"value:{k}": out.values.get(k) for k in criteria})
        if spiral:
            row["log_spiral_rms_m"] = out.metrics.get("log_spiral_rms_m")
        row["error"] = out.error
        rows.append(row)
    return rows


def _cell(v) -> str:
    return "-" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)


def run_compare(
    scenario: Path | None,
    criteria: list[str],
    *,
    output: Path | None = None,
    nodes: int | None = None,
    variant: str | None = None,
    quiet: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
) -> tuple[Path, bool]:
    """``biooc compare``: one result per criterion and a summary table (CSV and rich).

    Without a scenario, every scenario of :data:`COMPARE_SCENARIOS` in one job, written to
    ``results/compare/`` with one table scenario x optimised criterion x evaluated criterion.
    The solves are sweep tasks (:mod:`biooc.sweep`): in parallel on ``workers`` local
    processes (default: one per core) or on the Dask cluster at ``scheduler``; on a worker,
    criteria sharing a constraint set share one build (:mod:`biooc.pipeline`). A criterion
    whose solve fails is a row with its message. Returns (CSV file, every solve succeeded).
    """
    from biooc.sweep.executors import make_executor
    from biooc.sweep.runner import execute
    from biooc.sweep.summary import write_csv

    if scenario is None:
        root = shipped_scenario_dir()
        groups = [
            _compare_tasks(root / f"{s}.yaml", criteria, nodes, variant=None, prefix=f"{s}-")
            for s in COMPARE_SCENARIOS
        ]
        name, out_dir = "compare", Path(output) if output else Path("results") / "compare"
        title = (
            "every scenario: criteria compared (rows: scenario, optimised for; columns: evaluated)"
        )
        spiral = False
    else:
        group = _compare_tasks(scenario, criteria, nodes, variant)
        groups = [group]
        name = group[0]
        out_dir = Path(output) if output else Path("results") / f"{name}-compare"
        title = f"{name}: criteria compared (rows: optimised for; columns: evaluated)"
        ps = group[1].spec.problem
        spiral = ps is not None and ps.log_spiral is not None
    tasks = [t for _, _, ts in groups for t in ts]
    names = {t.filename: n for n, _, ts in groups for t in ts}

    def line(o):
        stem = o.name
        scen = next((n for f, n in names.items() if Path(f).stem == stem), name)
        if o.summary:
            return o.summary.replace(o.name, f"{scen} [{stem.removeprefix(scen + '-')}]", 1)
        return f"{o.name}: failed: {o.error}"

    outcomes, interrupted = execute(
        tasks,
        out_dir,
        lambda: make_executor(workers, scheduler),
        resume=False,
        quiet=quiet,
        label=f"{name} compare",
        line=line,
    )
    if interrupted:
        from biooc.sweep.spec import SweepInterruptedError

        done = [t.filename for t, o in zip(tasks, outcomes, strict=True) if o is not None]
        msg = f"interrupted; written to {out_dir}: {', '.join(done) or 'nothing'}"
        raise SweepInterruptedError(msg)
    rows = _compare_rows(tasks, outcomes, out_dir, criteria, spiral)
    csv_path = write_csv(out_dir / f"{name}-compare.csv", rows)
    table = Table(title=title)
    cols = (["scenario"] if scenario is None else []) + [
        "criterion", "status", "iterations", "wall_time_s"
    ]  # fmt: skip
    cols += [k for k in rows[0] if k.startswith("value:") or k == "log_spiral_rms_m"]
    for c in cols:
        table.add_column(c.removeprefix("value:"))
    for row in rows:
        table.add_row(*[_cell(row[c]) for c in cols])
    Console(width=None if sys.stdout.isatty() else 200).print(table)
    for row in rows:
        if row["error"]:
            console.print(f"{row['scenario']} [{row['criterion']}] failed: {row['error']}",
                          soft_wrap=True)  # fmt: skip
    if not quiet:
        built = sum(bool(r["built"]) for r in rows)
        console.print(f"wrote {csv_path} ({len(rows)} solves, {built} NLP builds)")
    return csv_path, all(bool(r["success"]) for r in rows)
