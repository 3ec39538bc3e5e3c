"""Run sweep tasks on an executor: skip tasks whose valid result exists, show progress, write
each result on the client as it arrives, keep the best result per grid cell, write the
summary.

Results travel back to the client: a worker writes its result into a private temporary
directory, returns the file's bytes, and the client writes them atomically (temporary file
and rename) to ``DIR/<task>.h5``. Workers on other machines therefore need no shared file
system and no write access to the output directory.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from biooc.errors import InterruptError
from biooc.scenario.budget import DEFAULT_MAX_TASKS
from biooc.sweep.spec import ClusterLostError, SweepError, SweepInterruptedError, load_sweep
from biooc.sweep.summary import (
    best_per_cell,
    copy_atomic,
    summary_rows,
    write_bytes_atomic,
    write_summary,
)
from biooc.sweep.tasks import Task, TaskOutcome, expand_sweep, outcome_from_file

__all__ = ["SweepReport", "execute", "run_sweep"]

console = Console(stderr=True)


@dataclass
class SweepReport:
    """What a sweep did.

    Attributes
    ----------
    out_dir : the output directory. tasks, outcomes : one outcome per task (None: not run,
    after an interruption). best : cell -> index of its best task. best_files : cell -> the
    copy of its best result. summary_files : summary.csv (and .parquet).
    """

    out_dir: Path
    tasks: list[Task]
    outcomes: list[TaskOutcome | None]
    best: dict[str, int] = field(default_factory=dict)
    best_files: dict[str, Path] = field(default_factory=dict)
    summary_files: list[Path] = field(default_factory=list)
    interrupted: bool = False

    @property
    def n_failed(self) -> int:
        return sum(1 for o in self.outcomes if o is None or not o.success)

    @property
    def n_resumed(self) -> int:
        return sum(1 for o in self.outcomes if o is not None and o.resumed)

    @property
    def all_succeeded(self) -> bool:
        return self.n_failed == 0


def _task_line(out: TaskOutcome) -> str:
    if out.status == "error":
        return f"{out.name}: failed: {out.error}"
    return (
        f"{out.name}: {out.status}, objective {out.objective:.10g} after {out.iterations} "
        f"iterations, {out.task_time_s or 0:.1f} s on {out.worker}"
    )


def _mkdir(path: Path) -> None:
    from biooc.results.atomic import check_output_dir

    check_output_dir(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        msg = f"cannot create the output directory {path}: {exc.strerror or exc}"
        raise SweepError(msg) from exc


def execute(
    tasks: list[Task],
    out_dir: Path,
    make_executor: Callable[[], object],
    *,
    resume: bool = True,
    quiet: bool = False,
    label: str = "sweep",
    line: Callable[[TaskOutcome], str] = _task_line,
) -> tuple[list[TaskOutcome | None], bool]:
    """Run the tasks (those without a valid result when ``resume``) and write their results.

    Parameters
    ----------
    tasks
        The tasks; their ``filename`` is relative to ``out_dir``.
    make_executor
        Called once, only when some task has to run.
    resume
        Skip a task whose result file exists, opens and stores this task's key.
    quiet
        No progress bar and no line per task.
    line
        The line printed per finished task.

    Returns
    -------
    (outcomes in the order of ``tasks``, interrupted)
        After Ctrl-C the executor is shut down and the tasks that did not finish are None.
    """
    _mkdir(out_dir)
    for parent in {(out_dir / t.filename).parent for t in tasks}:
        _mkdir(parent)
    outcomes: list[TaskOutcome | None] = [None] * len(tasks)
    if resume:
        for i, t in enumerate(tasks):
            outcomes[i] = outcome_from_file(t, out_dir / t.filename)
    todo = [i for i, o in enumerate(outcomes) if o is None]
    resumed = len(tasks) - len(todo)
    if resumed and not quiet:
        console.print(f"{label}: {resumed} of {len(tasks)} tasks have a valid result, skipped")
    if not todo:
        return outcomes, False
    executor = make_executor()
    index = {id(tasks[i]): i for i in todo}
    counts = {"done": resumed, "failed": sum(1 for o in outcomes if o and not o.success)}
    progress = Progress(
        TextColumn(f"[bold]{label}[/]"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn(
            "done {task.fields[done]}, failed {task.fields[failed]}, running {task.fields[running]}"
        ),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=quiet or not console.is_terminal,
    )
    interrupted = False
    try:
        with progress:
            bar = progress.add_task(
                label,
                total=len(tasks),
                completed=resumed,
                running=min(len(todo), executor.slots),
                **counts,
            )
            remaining = len(todo)
            for task, out in executor.run([tasks[i] for i in todo]):
                i = index[id(task)]
                if out.result is not None:
                    write_bytes_atomic(out_dir / task.filename, out.result)
                    out.result = None
                outcomes[i] = out
                remaining -= 1
                counts["done"] += 1
                counts["failed"] += not out.success
                progress.update(bar, advance=1, running=min(remaining, executor.slots), **counts)
                if not quiet:
                    progress.console.print(line(out), soft_wrap=True, highlight=False)
    except BaseException as exc:
        # Ctrl-C: KeyboardInterrupt, or the CLI's SIGINT/SIGTERM handler's error (130, 143)
        if not isinstance(exc, KeyboardInterrupt | InterruptError):
            raise
        from biooc import interrupts

        interrupts.acknowledge()  # the summary of the finished tasks is written next
        interrupted = True
    finally:
        executor.close()
    return outcomes, interrupted


def _cell_table(report: SweepReport) -> Table:
    table = Table(title=f"sweep {report.out_dir}: best per cell")
    for col in ("cell", "tasks", "succeeded", "best seed", "best objective", "spread"):
        table.add_column(col)
    cells: dict[str, list[int]] = {}
    for i, t in enumerate(report.tasks):
        cells.setdefault(t.cell, []).append(i)
    for cell, idx in cells.items():
        ok = [report.outcomes[i] for i in idx if report.outcomes[i] and report.outcomes[i].success]
        objs = [o.objective for o in ok if o.objective is not None and math.isfinite(o.objective)]
        b = report.best.get(cell)
        table.add_row(
            cell,
            str(len(idx)),
            str(len(ok)),
            "-" if b is None else str(report.tasks[b].seed),
            "-" if b is None else f"{report.outcomes[b].objective:.10g}",
            f"{max(objs) - min(objs):.4g}" if objs else "-",
        )
    return table


def finish_sweep(report: SweepReport, *, quiet: bool = False) -> SweepReport:
    """Copy the best result of each cell to ``best/<cell>.h5`` and write the summary."""
    report.best = best_per_cell(report.tasks, report.outcomes)
    if report.best:
        _mkdir(report.out_dir / "best")
    for cell, i in report.best.items():
        source = report.out_dir / report.tasks[i].filename
        report.best_files[cell] = copy_atomic(source, report.out_dir / "best" / f"{cell}.h5")
    rows = summary_rows(report.tasks, report.outcomes, report.out_dir, report.best)
    report.summary_files = write_summary(report.out_dir, rows)
    if not quiet:
        Console(width=None if sys.stdout.isatty() else 200).print(_cell_table(report))
        n = len(report.tasks)
        console.print(
            f"{n - report.n_failed} of {n} tasks succeeded ({report.n_resumed} resumed); "
            f"wrote {', '.join(str(p) for p in report.summary_files)}"
        )
    return report


def preflight(spec, max_tasks: int = DEFAULT_MAX_TASKS) -> None:
    """Check a sweep against the budget (:mod:`biooc.scenario.budget`) before its grid is
    expanded: the number of tasks, the sum of N over them and the estimated memory of its
    largest solve per scenario, and that Ipopt can use each scenario's linear solver. A
    scenario that does not load is left to its tasks, which fail with its message.

    Raises
    ------
    BudgetError
        Naming the sweep file, the budget and how to raise it.
    """
    from biooc.errors import BioocError
    from biooc.scenario.budget import check_nlp_budget, check_sweep_budget
    from biooc.scenario.load import load_scenario
    from biooc.solve.linear_solvers import check_linear_solver

    where = str(spec.path)
    n_tasks = spec.n_tasks
    check_sweep_budget(n_tasks, None, max_tasks, where=where)
    per_scenario = n_tasks // len(spec.scenarios)
    total_nodes = 0
    for scenario, text in spec.scenarios:
        try:
            loaded = load_scenario(scenario, variant=spec.file.variant, text=text)
        except BioocError:
            continue
        if loaded.spec.problem is None:
            continue
        steps = [n or loaded.spec.problem.steps for n in spec.nodes]
        total_nodes += per_scenario // len(steps) * sum(steps)
        model = loaded.spec.model
        check_nlp_budget(len(model.bodies), max(steps), len(model.muscles), where=where)
        solver = loaded.spec.solver.linear_solver
        check_linear_solver(solver, where=f"{scenario}: solver.linear_solver")
    check_sweep_budget(n_tasks, total_nodes, max_tasks, where=where)


def run_sweep(
    sweep: Path,
    *,
    output: Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
    max_tasks: int = DEFAULT_MAX_TASKS,
) -> SweepReport:
    """``biooc sweep``: expand a sweep file into tasks, run them, write results and summary.

    Raises
    ------
    BudgetError
        Before anything runs, when the sweep exceeds the budget (:func:`preflight`).
    ScenarioError
        The sweep file is invalid (a task's invalid scenario is a failed row instead).
    SweepError
        The scheduler cannot be reached or the output directory cannot be created.
    SweepInterruptedError
        After Ctrl-C, once the results and the summary of the finished tasks are written.
    ClusterLostError
        When the Dask scheduler or every worker was lost for longer than the timeout, once
        the results and the summary (the tasks that did not finish as not run) are written.
    """
    from biooc.sweep.executors import make_executor

    spec = load_sweep(sweep)
    preflight(spec, max_tasks)
    tasks = expand_sweep(spec)
    out_dir = Path(output) if output else spec.output_dir()
    made = []

    def make():
        made.append(make_executor(workers, scheduler))
        return made[-1]

    outcomes, interrupted = execute(tasks, out_dir, make, quiet=quiet, label=spec.file.name)
    report = SweepReport(out_dir=out_dir, tasks=tasks, outcomes=outcomes, interrupted=interrupted)
    finish_sweep(report, quiet=quiet)
    lost = getattr(made[0], "lost", "") if made else ""
    if lost and not interrupted:
        done = sum(o is not None and not o.error.startswith("not run: ") for o in outcomes)
        msg = (
            f"{lost}; {done} of {len(tasks)} tasks finished, {report.summary_files[0]} lists "
            "the others as not run; run again to resume"
        )
        raise ClusterLostError(msg)
    if interrupted:
        done = sum(o is not None for o in outcomes)
        msg = (
            f"interrupted; {done} of {len(tasks)} tasks finished, their results and "
            f"{report.summary_files[0]} are written; run again to resume"
        )
        raise SweepInterruptedError(msg)
    return report
