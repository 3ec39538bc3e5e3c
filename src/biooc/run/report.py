"""``biooc report`` (a table of result files and the report site) and ``biooc export``."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn
from rich.table import Table

from biooc.run.console import console


def _solver_cells(stored) -> tuple[str, str, str]:
    """(status, criterion, objective) of an optimal control result, blanks otherwise."""
    if stored.solver is None:
        return "", "", ""
    s = stored.solver
    return s.status, s.criterion, f"{s.objective:.6g}"


def _present(value, name: str):
    """``value``; KeyError naming the diagnostic when the file lacks it (None)."""
    if value is None:
        raise KeyError(name)
    return value


def report_results(
    paths: list[Path], *, output: Path | None = None, site: bool = True, workers: int | None = None
) -> None:
    """Print a table summarising result files, then (``site``) build the report site in
    ``output`` (default ``report/`` beside the first file), see :mod:`biooc.report.site`,
    drawing the result pages on ``workers`` processes (default: one per core).

    Raises
    ------
    ResultError
        If a file is missing, not a biooc result, or lacks a dataset or attribute the table
        needs.
    """
    from biooc.errors import ResultError
    from biooc.results.read import read_result
    from biooc.results.stored import Kind

    table = Table(title="biooc results")
    for col in (
        "file",
        "scenario",
        "kind",
        "integrator",
        "steps",
        "max |g|",
        "max momentum res.",
        "energy drift (J)",
        "max |Echec| (J)",
        "wall time (s)",
        "solver status",
        "criterion",
        "objective",
    ):
        table.add_column(col)
    for path in paths:
        stored = read_result(path)
        d = stored.diagnostics
        try:
            E = _present(d.energy_total, "energy_total")
            if stored.kind is Kind.MUSCLE_EXAMPLE:
                # E changes by the muscle work; its balance error is Echec (6.14)
                echec = np.max(np.abs(_present(d.energy_error, "energy_error")))
                residuals = ("", "", "", f"{echec:.2e}")
            else:
                residuals = (
                    f"{_present(d.max_constraint_residual, 'max_constraint_residual'):.2e}",
                    f"{_present(d.max_momentum_residual, 'max_momentum_residual'):.2e}",
                    f"{E[-1] - E[0]:+.3e}",
                    "",
                )
            row = (
                Path(path).name,
                stored.provenance.scenario_name,
                str(stored.kind),
                stored.provenance.integrator,
                str(stored.n_steps),
                *residuals,
                f"{_present(d.wall_time_s, 'wall_time_s'):.2f}",
                *_solver_cells(stored),
            )
        except KeyError as exc:
            msg = f"{path}: incomplete biooc result ({exc.args[0] if exc.args else exc})"
            raise ResultError(msg) from exc
        table.add_row(*row)
    Console(width=None if sys.stdout.isatty() else 220).print(table)
    if site:
        _build_report_site(paths, output, workers)


def _build_report_site(paths: list[Path], output: Path | None, workers: int | None) -> None:
    from biooc.report.site import build_site
    from biooc.sweep.executors import default_workers

    out = Path(output) if output else Path(paths[0]).parent / "report"
    with Progress(
        TextColumn("[bold]report[/]"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.description}"),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    ) as bar:
        task = bar.add_task("", total=len(paths))
        site = build_site(
            paths,
            out,
            progress=lambda label: bar.update(task, advance=1, description=label),
            workers=workers or default_workers(),
        )
    console.print(f"wrote {len(site.pages)} pages and {site.n_figures} figures to {site.index}")


def run_export(path: Path, fmt: str, *, output: Path | None = None) -> Path:
    """``biooc export``: a result as CSV or OpenSim Storage (.sto); returns the file."""
    from biooc.report.export import export_result

    out = export_result(path, fmt, output)
    console.print(f"wrote {out}")
    return out
