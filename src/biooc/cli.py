"""The ``biooc`` command line. Each command parses, calls one library function and maps the
outcome to an exit code: 0 success, 1 the computation did not succeed (Ipopt did not
converge, Newton failed, ``check`` found a problem), 2 bad input or usage (scenario, options,
result files), 130 interrupted (SIGINT), 143 terminated (SIGTERM). ``--debug`` shows
tracebacks."""

from __future__ import annotations

import os
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

import biooc._threads  # noqa: F401  (before numpy and CasADi load)
from biooc import __version__
from biooc.errors import BioocError, InterruptError
from biooc.mechanics.integrators import Integrator

app = typer.Typer(
    name="biooc",
    help="Predict optimal human arm and finger motion with structure-preserving mechanics.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

_state = {"debug": False}


# options several commands share
def _file_output(value: Optional[str]) -> Optional[Path]:  # noqa: UP045
    """A file output exactly as given: pathlib would turn ``dir/`` into the file ``dir``."""
    if value is None:
        return None
    if not value or value.endswith(("/", os.sep)):
        msg = f"{value!r} names a directory (it ends in a separator); give a file name"
        raise typer.BadParameter(msg)
    return Path(value)


ResultFileOption = Annotated[
    Optional[str],  # noqa: UP045 - a str, so that a trailing separator is seen
    typer.Option("-o", "--output", help="Result file (.h5).", callback=_file_output),
]
VariantOption = Annotated[
    Optional[str], typer.Option("--variant", help="Apply a variant of the scenario.")  # noqa: UP045
]
NodesOption = Annotated[
    Optional[int],  # noqa: UP045
    typer.Option("--nodes", help="Number of time steps N (N+1 nodes)."),
]
WorkersOption = Annotated[
    Optional[int],  # noqa: UP045
    typer.Option("--workers", help="Local worker processes (default: one per core)."),
]
SchedulerOption = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option("--scheduler", help="Run on a Dask cluster: tcp://HOST:PORT."),
]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"biooc {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        Optional[bool],  # noqa: UP045 - typer needs Optional here on 3.10
        typer.Option("--version", callback=_version, is_eager=True, help="Show the version."),
    ] = None,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors.")] = False,
) -> None:
    _state["debug"] = debug


EXIT_CODES = (0, 1, 2, 130, 143)
"""The documented exit codes: success, not converged/failed, bad input or usage, interrupted
(SIGINT), terminated (SIGTERM)."""


def _fail(exc: BioocError) -> None:
    from biooc import interrupts

    if isinstance(exc, InterruptError):  # exiting now: the interrupt watchdog may stand down
        interrupts.acknowledge()
    elif interrupts.last_signal() is not None:
        # an error after an interrupt that a library caught (casadi's Ipopt, solving the
        # guess's inverse kinematics, turns it into NonIpopt_Exception_Thrown) is the
        # interrupt's doing
        interrupts.acknowledge()
        typer.echo(_interrupted_line(interrupts), err=True)
        raise typer.Exit(interrupts.exit_code())
    if _state["debug"]:
        raise exc
    typer.echo(f"error: {exc}", err=True)
    raise typer.Exit(exc.exit_code if exc.exit_code in EXIT_CODES else 2)


@app.command()
def simulate(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML file.")],
    output: ResultFileOption = None,
    integrator: Annotated[
        Optional[Integrator],  # noqa: UP045
        typer.Option("--integrator", help="Override the scenario's integrator."),
    ] = None,
    dt: Annotated[Optional[float], typer.Option("--dt", help="Time step in s.")] = None,  # noqa: UP045
    duration: Annotated[
        Optional[float], typer.Option("--duration", help="Duration in s.")  # noqa: UP045
    ] = None,
    variant: VariantOption = None,
) -> None:
    """Forward-simulate a scenario and write an HDF5 result."""
    from biooc.run.simulate import run_simulation

    for hint, value in (("--dt", dt), ("--duration", duration)):
        if value is not None and not 0 < value < float("inf"):
            raise typer.BadParameter(f"must be positive and finite, got {value}", param_hint=hint)
    try:
        run_simulation(
            scenario,
            output=output,
            integrator=integrator.value if integrator else None,
            dt=dt,
            duration=duration,
            variant=variant,
        )
    except BioocError as exc:
        _fail(exc)


@app.command()
def solve(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML file with a problem section.")],
    output: ResultFileOption = None,
    criterion: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option("--criterion", help="Optimise this criterion instead of the scenario's."),
    ] = None,
    nodes: NodesOption = None,
    init: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--init", help="Start from a previous result file (.h5)."),
    ] = None,
    variant: VariantOption = None,
    keep_partial: Annotated[
        bool,
        typer.Option(
            "--keep-partial",
            help="On Ctrl-C, write the last iterate to NAME.partial.h5 (solver/success false, "
            "status 'interrupted').",
        ),
    ] = False,
    starts: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option(
            "--starts",
            help="Solve from K deterministic starts (seed 0 the plain guess, the others "
            "perturbed) on local worker processes and write the best feasible optimum, with "
            "every start in solver/starts (default: the scenario's solver.starts).",
        ),
    ] = None,
    workers: WorkersOption = None,
) -> None:
    """Solve a scenario's optimal control problem (DMOCC, Ipopt) and write an HDF5 result.

    Exit code 0 when Ipopt succeeds, 1 when it ends without success (the result is still
    written, with solver/success = false), 2 on bad input, 130 when interrupted (Ctrl-C stops
    Ipopt at its next iteration; nothing is written unless --keep-partial).
    """
    from biooc.run.solve import run_solve

    if starts is not None and not 1 <= starts <= 64:
        raise typer.BadParameter(f"must be between 1 and 64, got {starts}", param_hint="--starts")
    _check_workers(workers, None)
    try:
        out, motion = run_solve(
            scenario,
            output=output,
            criterion=criterion,
            nodes=nodes,
            init=init,
            variant=variant,
            keep_partial=keep_partial,
            starts=starts,
            workers=workers,
        )
    except BioocError as exc:
        _fail(exc)
    if not motion.result.success:
        typer.echo(
            f"warning: Ipopt did not converge ({motion.result.status}); {out} was written "
            "with solver/success = false",
            err=True,
        )
        raise typer.Exit(1)


@app.command()
def compare(
    criteria: Annotated[
        str, typer.Option("--criteria", help="Comma-separated criteria, e.g. effort,jerk.")
    ],
    scenario: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Argument(
            help="Scenario YAML file with a problem section (default: every shipped "
            "optimal-control scenario, written to results/compare/)."
        ),
    ] = None,
    output: Annotated[
        Optional[Path], typer.Option("-o", "--output", help="Output directory.")  # noqa: UP045
    ] = None,
    nodes: NodesOption = None,
    variant: VariantOption = None,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Solve once per criterion (in parallel); print and save (CSV) every criterion on every
    result. Without a scenario: every shipped optimal-control scenario, one table.

    Exit code 0 when every solve succeeds, 1 when one failed or did not converge (its row says
    why), 2 on bad input, 130 when interrupted.
    """
    from biooc.run.compare import run_compare

    names = [c.strip() for c in criteria.split(",") if c.strip()]
    if not names:
        raise typer.BadParameter("give at least one criterion", param_hint="--criteria")
    _check_workers(workers, scheduler)
    if scenario is None and variant is not None:
        raise typer.BadParameter(
            "a variant belongs to one scenario: give it", param_hint="--variant"
        )
    try:
        csv_path, all_succeeded = run_compare(
            scenario,
            names,
            output=output,
            nodes=nodes,
            variant=variant,
            workers=workers,
            scheduler=scheduler,
        )
    except BioocError as exc:
        _fail(exc)
    if not all_succeeded:
        typer.echo(f"warning: a solve failed or did not converge; see {csv_path}", err=True)
        raise typer.Exit(1)


def _check_workers(workers: int | None, scheduler: str | None) -> None:
    if workers is not None and workers < 1:
        raise typer.BadParameter(f"must be at least 1, got {workers}", param_hint="--workers")
    if workers is not None and scheduler:
        msg = "give --workers (local processes) or --scheduler (a Dask cluster), not both"
        raise typer.BadParameter(msg, param_hint="--workers")


@app.command()
def sweep(
    sweep_file: Annotated[Path, typer.Argument(help="Sweep YAML file.")],
    output: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("-o", "--output", help="Output directory (default: the file's output)."),
    ] = None,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
    max_tasks: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option(
            "--max-tasks",
            help="Budget: most tasks (default 1000), and 500 nodes per task in all.",
        ),
    ] = None,
) -> None:
    """Run a sweep: every combination of scenarios, criteria, N, parameter values and seeds
    is one solve. Writes DIR/tasks/<task>.h5, the best result per cell in DIR/best/, and
    DIR/summary.csv (and .parquet with pyarrow). A rerun skips tasks with a valid result.

    Exit code 0 when every task succeeds, 1 when a task failed or did not converge (the
    summary says which and why), 2 on a bad sweep file or options, 130 when interrupted
    (the summary of the finished tasks is written).
    """
    from biooc.scenario.budget import DEFAULT_MAX_TASKS
    from biooc.sweep.runner import run_sweep

    _check_workers(workers, scheduler)
    if max_tasks is not None and max_tasks < 1:
        raise typer.BadParameter(f"must be at least 1, got {max_tasks}", param_hint="--max-tasks")
    try:
        report = run_sweep(
            sweep_file,
            output=output,
            workers=workers,
            scheduler=scheduler,
            max_tasks=max_tasks or DEFAULT_MAX_TASKS,
        )
    except BioocError as exc:
        _fail(exc)
    if not report.all_succeeded:
        n = len(report.tasks)
        typer.echo(
            f"warning: {report.n_failed} of {n} tasks failed or did not converge; see "
            f"{report.summary_files[0]}",
            err=True,
        )
        raise typer.Exit(1)


@app.command()
def muscles(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML file with model.muscles.")],
    output: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option("-o", "--output", help="Plot file (.png).", callback=_file_output),
    ] = None,
    variant: VariantOption = None,
) -> None:
    """Moment arms and lengths of the muscles over the elbow's range, checked against Murray
    et al. (1995); flags jumps (paths flipping sides); plots them."""
    from biooc.run.muscles import run_muscles

    try:
        run_muscles(scenario, output=output, variant=variant)
    except BioocError as exc:
        _fail(exc)


@app.command()
def report(
    results: Annotated[list[Path], typer.Argument(help="Result files (.h5).")],
    output: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("-o", "--output", help="Site directory (default: report/ by the first file)."),
    ] = None,
    workers: WorkersOption = None,
) -> None:
    """Summarise result files and build a static report site (index, one page per result with
    figures and a 3D view, a comparison page per scenario); works offline from file://. The
    result pages' figures are drawn on --workers local processes."""
    from biooc.run.report import report_results

    _check_workers(workers, None)
    try:
        report_results(results, output=output, workers=workers)
    except BioocError as exc:
        _fail(exc)


class ExportFormat(str, Enum):
    csv = "csv"
    sto = "sto"


@app.command()
def export(
    result: Annotated[Path, typer.Argument(help="Result file (.h5).")],
    fmt: Annotated[ExportFormat, typer.Option("--format", help="csv or sto (OpenSim Storage).")],
    output: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option(
            "-o",
            "--output",
            help="Output file (default: FILE with .csv or .sto).",
            callback=_file_output,
        ),
    ] = None,
) -> None:
    """Export joint angles, torques, activations and muscle forces as CSV or OpenSim .sto."""
    from biooc.run.report import run_export

    try:
        run_export(result, fmt.value, output=output)
    except BioocError as exc:
        _fail(exc)


@app.command("import")
def import_model(
    model: Annotated[Path, typer.Argument(help="OpenSim 4 model file (.osim).")],
    output: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option(
            "-o",
            "--output",
            help="YAML file to write (default: standard output).",
            callback=_file_output,
        ),
    ] = None,
) -> None:
    """Write the explicit model section of an OpenSim model, with the source of every number."""
    from biooc.scenario.osim_yaml import write_model_yaml

    try:
        text, warning = write_model_yaml(model, output)
    except BioocError as exc:
        _fail(exc)
    if warning:
        typer.echo(f"warning: {warning}", err=True)
    if output is None:
        typer.echo(text, nl=False)


@app.command()
def check(
    results: Annotated[list[Path], typer.Argument(help="Result files (.h5).")],
    replay: Annotated[
        bool,
        typer.Option(
            "--replay",
            help="Also re-simulate the stored controls (continuous dynamics, DOP853 rtol "
            "1e-10; variational integrator at a 10x finer step) and report the deviation.",
        ),
    ] = False,
) -> None:
    """Recompute the constraint residual, the discrete momentum balance and the bounds of
    result files from their q, controls and model, and compare with the stored diagnostics.

    Exit code 0 when every file is sound, 1 when a problem is found (one line per problem),
    2 when a file cannot be read.
    """
    from biooc.run.check import run_check

    try:
        sound = run_check(results, replay=replay)
    except BioocError as exc:
        _fail(exc)
    if not sound:
        raise typer.Exit(1)


cache_app = typer.Typer(
    help="The cache of built and compiled node functions (BIOOC_CACHE_DIR moves it).",
    no_args_is_help=True,
)
app.add_typer(cache_app, name="cache")


@cache_app.command("info")
def cache_info() -> None:
    """Show where the cache is, its entries (node function, compiled or not, size) and the
    compiler used."""
    from biooc.run.cache import show_cache

    show_cache()


@cache_app.command("clear")
def cache_clear() -> None:
    """Delete every cache entry; the next solve of each structure builds it again."""
    from biooc.transcription.cache_store import cache_dir, clear

    n = clear()
    typer.echo(f"removed {n} entries from {cache_dir()}")


def main() -> None:
    """Console-script entry point. Ctrl-C (SIGINT) and SIGTERM raise
    :class:`~biooc.errors.InterruptError` (exit 130 or 143) rather than click's
    ``Aborted!`` (exit 1), and stop the command within a second wherever it is
    (:mod:`biooc.interrupts`); ``biooc solve`` replaces the handler while Ipopt runs, so that
    Ipopt stops at its next iteration."""
    from biooc import interrupts

    interrupts.install()  # SIGINT and SIGTERM, with a watchdog for long C++ calls
    try:
        code = app(standalone_mode=False)
    except (KeyboardInterrupt, InterruptError):
        _interrupted(interrupts)
    except Exception as exc:
        if interrupts.last_signal() is not None:
            # the handler's exception, raised inside a library that swallowed it (casadi
            # while it imports), can leave that library half-initialised: what fails after
            # an interrupt is the interrupt's doing
            _interrupted(interrupts)
        if not _is_click_error(exc):
            raise
        sys.exit(_usage_error(exc))
    sys.exit(code if isinstance(code, int) else 0)


def _interrupted(interrupts) -> None:
    typer.echo(_interrupted_line(interrupts), err=True)
    sys.exit(interrupts.exit_code())


def _interrupted_line(interrupts) -> str:
    return f"error: interrupted ({interrupts.signal_name(interrupts.exit_code() - 128)})"


def _is_click_error(exc: BaseException) -> bool:
    # typer vendors click: its exception classes are found through typer's own BadParameter
    names = {"ClickException", "Abort"}
    return any(c.__name__ in names for c in type(exc).__mro__)


def _usage_error(exc) -> int:
    """Print a click usage error as one line with one hint (house style: not typer's box of
    five lines); returns the exit code."""
    if type(exc).__name__ == "NoArgsIsHelpError":  # bare ``biooc``: the help, as before
        typer.echo(exc.ctx.get_help() if exc.ctx else str(exc), err=True)
        return 2
    if type(exc).__name__ == "Abort":
        typer.echo("error: aborted", err=True)
        return 1
    message = " ".join(exc.format_message().split())
    ctx = getattr(exc, "ctx", None)
    hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
    typer.echo(f"error: {message}{hint}", err=True)
    return exc.exit_code if exc.exit_code in EXIT_CODES else 2
