"""Library functions behind the CLI commands: load, build, run, write, summarise."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

console = Console(stderr=True)


def run_simulation(
    scenario: Path,
    *,
    output: Path | None = None,
    integrator: str | None = None,
    dt: float | None = None,
    duration: float | None = None,
    variant: str | None = None,
    quiet: bool = False,
) -> Path:
    """Simulate a scenario and write its result file; returns the file's path."""
    from biooc.mechanics.discrete import DiscreteMechanics
    from biooc.mechanics.simulate import diagnose, simulate
    from biooc.results.hdf5 import write_simulation
    from biooc.scenario.build import build_simulation
    from biooc.scenario.load import load_scenario

    loaded = load_scenario(scenario, variant=variant)
    setup = build_simulation(loaded.spec, integrator=integrator, dt=dt, duration=duration)
    out = Path(output) if output else Path(loaded.spec.output.file)
    if output is None and variant:
        out = out.with_name(f"{out.stem}-{variant}{out.suffix}")
    if not out.parent.is_dir():
        from biooc.errors import ResultError

        msg = f"cannot write {out}: directory {out.parent} does not exist"
        raise ResultError(msg)
    dm = DiscreteMechanics(setup.chain)
    with Progress(
        TextColumn(f"[bold]{loaded.spec.name}[/] {setup.integrator}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("steps"),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        # on a pipe or a log file the transient bar would leave a stray empty line
        disable=quiet or not console.is_terminal,
    ) as bar:
        task = bar.add_task("simulate", total=setup.n_steps)
        kw = dict(setup.options, dm=dm)
        if setup.integrator == "variational":
            kw["progress"] = lambda n: bar.update(task, completed=n)
        traj = simulate(
            setup.chain,
            setup.q0,
            setup.nu0,
            setup.dt,
            setup.n_steps,
            setup.torque,
            integrator=setup.integrator,
            **kw,
        )
        bar.update(task, completed=setup.n_steps)
    diag = diagnose(setup.chain, traj, dm)
    actuated = {ld.joint for ld in loaded.spec.simulation.loads}
    write_simulation(out, loaded=loaded, chain=setup.chain, traj=traj, diag=diag, actuated=actuated)
    if not quiet:
        E = diag.energy_total
        console.print(
            f"{loaded.spec.name}: {setup.integrator}, {traj.n_steps} steps of {setup.dt:g} s in "
            f"{traj.wall_time_s:.2f} s ({traj.n_steps / traj.wall_time_s:.0f} steps/s); "
            f"max |g| {diag.max_constraint_residual:.2e}, max momentum residual "
            f"{diag.max_momentum_residual:.2e} kg m^2/s, energy {E[0]:.6g} -> {E[-1]:.6g} J; "
            f"wrote {out}",
            soft_wrap=True,
        )
    return out


def report_results(paths: list[Path]) -> None:
    """Print a table summarising result files.

    Raises
    ------
    ResultError
        If a file is missing, not a biooc result, or lacks a dataset or attribute the table
        needs.
    """
    from biooc.errors import ResultError
    from biooc.results.hdf5 import read_result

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
        "wall time (s)",
    ):
        table.add_column(col)
    for path in paths:
        with read_result(path) as f:
            try:
                d = f["diagnostics"]
                E = np.asarray(d["energy_total"])
                row = (
                    Path(path).name,
                    str(f.attrs["scenario_name"]),
                    str(f.attrs["kind"]),
                    str(f.attrs.get("integrator", "")),
                    str(len(f["time"]) - 1),
                    f"{d.attrs['max_constraint_residual']:.2e}",
                    f"{d.attrs['max_momentum_residual']:.2e}",
                    f"{E[-1] - E[0]:+.3e}",
                    f"{d.attrs['wall_time_s']:.2f}",
                )
            except KeyError as exc:
                msg = f"{path}: incomplete biooc result ({exc.args[0] if exc.args else exc})"
                raise ResultError(msg) from exc
            table.add_row(*row)
    Console(width=None if sys.stdout.isatty() else 160).print(table)
