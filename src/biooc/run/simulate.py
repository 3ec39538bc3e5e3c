"""``biooc simulate``: a forward simulation of a scenario, or of a thesis muscle example."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from biooc.results.atomic import check_output_file
from biooc.run.console import console, derived_output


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
    from biooc.examples.scenario import is_example_file

    if is_example_file(scenario):
        return run_example(
            scenario, output=output, integrator=integrator, dt=dt, duration=duration,
            variant=variant, quiet=quiet,
        )  # fmt: skip
    from biooc.errors import BioocError, with_file
    from biooc.mechanics.discrete import DiscreteMechanics
    from biooc.mechanics.simulate import diagnose
    from biooc.results.hdf5 import write_result
    from biooc.scenario.build import build_simulation
    from biooc.scenario.load import load_scenario
    from biooc.transcription.cache_compile import compiled_function

    loaded = load_scenario(scenario, variant=variant)
    try:
        setup = build_simulation(loaded.spec, integrator=integrator, dt=dt, duration=duration)
    except BioocError as exc:
        raise with_file(exc, loaded.path) from None
    out = Path(output) if output else Path(loaded.spec.output.file)
    if output is None:
        out = derived_output(out, variant)
    check_output_file(out)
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
        traj = setup.run(
            dm=dm, progress=lambda n: bar.update(task, completed=n), compile=compiled_function
        )
        bar.update(task, completed=setup.n_steps)
    diag = diagnose(setup.chain, traj, dm)
    actuated = {ld.joint for ld in loaded.spec.simulation.loads}
    write_result(out, loaded=loaded, chain=setup.chain, traj=traj, diag=diag, actuated=actuated)
    if not quiet:
        E = diag.energy_total
        rate = f"{traj.n_steps / traj.wall_time_s:.0f} steps/s"
        if np.isfinite(traj.stepping_time_s) and traj.stepping_time_s > 0:
            # the steps alone: building or loading the step functions is a one-off
            rate = f"{traj.n_steps / traj.stepping_time_s:.0f} steps/s stepping"
        console.print(
            f"{loaded.spec.name}: {setup.integrator}, {traj.n_steps} steps of {setup.dt:g} s in "
            f"{traj.wall_time_s:.2f} s ({rate}); "
            f"max |g| {diag.max_constraint_residual:.2e}, max momentum residual "
            f"{diag.max_momentum_residual:.2e} kg m^2/s, energy {E[0]:.6g} -> {E[-1]:.6g} J; "
            f"wrote {out}",
            soft_wrap=True,
        )
    return out


def run_example(
    scenario: Path,
    *,
    output: Path | None = None,
    integrator: str | None = None,
    dt: float | None = None,
    duration: float | None = None,
    variant: str | None = None,
    quiet: bool = False,
) -> Path:
    """``biooc simulate`` of a muscle example file (E1, E2; :mod:`biooc.examples.scenario`)."""
    from biooc.errors import ScenarioError
    from biooc.examples.scenario import load_example, simulate_example, with_simulation
    from biooc.results.example_hdf5 import write_example_result

    if variant is not None:
        raise ScenarioError("muscle example files have no variants", path=f"{scenario}: variant")
    loaded = with_simulation(
        load_example(scenario), integrator=integrator, dt=dt, duration=duration
    )
    spec = loaded.spec
    sim = spec.simulation
    out = Path(output) if output else Path(spec.output.file)
    check_output_file(out)
    import contextlib

    busy = f"{spec.name}: {sim.integrator}, {sim.n_steps} steps"
    show = not quiet and console.is_terminal
    with console.status(busy) if show else contextlib.nullcontext():
        run = simulate_example(spec)
    write_example_result(out, loaded, run)
    if not quiet:
        eerr = run.eerr[np.isfinite(run.eerr)]
        line = (
            f"{spec.name}: {sim.integrator}, {sim.n_steps} steps of {sim.dt:g} s in "
            f"{run.wall_time_s:.2f} s; max |Echec| {np.max(np.abs(run.echec)):.2e} J, median "
            f"|Eerr| {np.median(np.abs(eerr)) if eerr.size else float('nan'):.2e} %"
        )
        if run.lchec is not None:
            line += f", max |Lchec| {np.max(np.linalg.norm(run.lchec, axis=1)):.2e} N m s"
        console.print(line + f"; wrote {out}", soft_wrap=True)
    return out
