"""The ``biooc`` command line. Each command parses, calls one library function and maps the
outcome to an exit code: 0 success, 1 failure, 2 bad input (scenario), 3 simulation failed,
4 result file problem. ``--debug`` shows tracebacks."""

from __future__ import annotations

import sys
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from biooc import __version__
from biooc.errors import BioocError

app = typer.Typer(
    name="biooc",
    help="Predict optimal human arm and finger motion with structure-preserving mechanics.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

_state = {"debug": False}


class Integrator(str, Enum):
    variational = "variational"
    rk4 = "rk4"
    dop853 = "dop853"
    radau = "radau"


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


def _fail(exc: BioocError) -> None:
    if _state["debug"]:
        raise exc
    typer.echo(f"error: {exc}", err=True)
    raise typer.Exit(exc.exit_code)


@app.command()
def simulate(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML file.")],
    output: Annotated[
        Optional[Path], typer.Option("-o", "--output", help="Result file (.h5).")  # noqa: UP045
    ] = None,
    integrator: Annotated[
        Optional[Integrator],  # noqa: UP045
        typer.Option("--integrator", help="Override the scenario's integrator."),
    ] = None,
    dt: Annotated[Optional[float], typer.Option("--dt", help="Time step in s.")] = None,  # noqa: UP045
    duration: Annotated[
        Optional[float], typer.Option("--duration", help="Duration in s.")  # noqa: UP045
    ] = None,
    variant: Annotated[
        Optional[str], typer.Option("--variant", help="Apply a variant of the scenario.")  # noqa: UP045
    ] = None,
) -> None:
    """Forward-simulate a scenario and write an HDF5 result."""
    from biooc.run import run_simulation

    if dt is not None and not dt > 0:
        raise typer.BadParameter(f"must be positive, got {dt}", param_hint="--dt")
    if duration is not None and not duration > 0:
        raise typer.BadParameter(f"must be positive, got {duration}", param_hint="--duration")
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
    output: Annotated[
        Optional[Path], typer.Option("-o", "--output", help="Result file (.h5).")  # noqa: UP045
    ] = None,
    criterion: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option("--criterion", help="Optimise this criterion instead of the scenario's."),
    ] = None,
    nodes: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option("--nodes", help="Number of time steps N (N+1 nodes)."),
    ] = None,
    init: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--init", help="Start from a previous result file (.h5)."),
    ] = None,
    variant: Annotated[
        Optional[str], typer.Option("--variant", help="Apply a variant of the scenario.")  # noqa: UP045
    ] = None,
) -> None:
    """Solve a scenario's optimal control problem (DMOCC, Ipopt) and write an HDF5 result.

    Exit code 0 when Ipopt succeeds, 1 when it ends without success (the result is still
    written, with its status).
    """
    from biooc.run import run_solve

    if nodes is not None and nodes < 4:
        raise typer.BadParameter(f"must be at least 4, got {nodes}", param_hint="--nodes")
    try:
        _, motion = run_solve(
            scenario, output=output, criterion=criterion, nodes=nodes, init=init, variant=variant
        )
    except BioocError as exc:
        _fail(exc)
    if not motion.result.success:
        typer.echo(f"error: Ipopt ended with {motion.result.status}", err=True)
        raise typer.Exit(1)


@app.command()
def compare(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML file with a problem section.")],
    criteria: Annotated[
        str, typer.Option("--criteria", help="Comma-separated criteria, e.g. effort,jerk.")
    ],
    output: Annotated[
        Optional[Path], typer.Option("-o", "--output", help="Output directory.")  # noqa: UP045
    ] = None,
    nodes: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option("--nodes", help="Number of time steps N (N+1 nodes)."),
    ] = None,
    variant: Annotated[
        Optional[str], typer.Option("--variant", help="Apply a variant of the scenario.")  # noqa: UP045
    ] = None,
) -> None:
    """Solve once per criterion; print and save (CSV) every criterion on every result."""
    from biooc.run import run_compare

    names = [c.strip() for c in criteria.split(",") if c.strip()]
    if not names:
        raise typer.BadParameter("give at least one criterion", param_hint="--criteria")
    try:
        run_compare(scenario, names, output=output, nodes=nodes, variant=variant)
    except BioocError as exc:
        _fail(exc)


@app.command()
def muscles(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML file with model.muscles.")],
    output: Annotated[
        Optional[Path], typer.Option("-o", "--output", help="Plot file (.png).")  # noqa: UP045
    ] = None,
    variant: Annotated[
        Optional[str], typer.Option("--variant", help="Apply a variant of the scenario.")  # noqa: UP045
    ] = None,
) -> None:
    """Moment arms and lengths of the muscles over the elbow's range, checked against Murray
    et al. (1995); flags jumps (paths flipping sides); plots them."""
    from biooc.run import run_muscles

    try:
        run_muscles(scenario, output=output, variant=variant)
    except BioocError as exc:
        _fail(exc)


@app.command()
def report(
    results: Annotated[list[Path], typer.Argument(help="Result files (.h5).")],
) -> None:
    """Summarise result files: scenario, integrator, residuals, energy behaviour."""
    from biooc.run import report_results

    try:
        report_results(results)
    except BioocError as exc:
        _fail(exc)


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        sys.exit(130)
