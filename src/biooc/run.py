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
    from biooc.mechanics.simulate import diagnose
    from biooc.results.hdf5 import write_result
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
        traj = setup.run(dm=dm, progress=lambda n: bar.update(task, completed=n))
        bar.update(task, completed=setup.n_steps)
    diag = diagnose(setup.chain, traj, dm)
    actuated = {ld.joint for ld in loaded.spec.simulation.loads}
    write_result(out, loaded=loaded, chain=setup.chain, traj=traj, diag=diag, actuated=actuated)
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


def _solver_cells(f) -> tuple[str, str, str]:
    """(status, criterion, objective) of an optimal control result, blanks otherwise."""
    if "solver" not in f:
        return "", "", ""
    s = f["solver"].attrs
    return str(s["status"]), str(s["criterion"]), f"{s['objective']:.6g}"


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
        "solver status",
        "criterion",
        "objective",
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
                    *_solver_cells(f),
                )
            except KeyError as exc:
                msg = f"{path}: incomplete biooc result ({exc.args[0] if exc.args else exc})"
                raise ResultError(msg) from exc
            table.add_row(*row)
    Console(width=None if sys.stdout.isatty() else 220).print(table)


def _provenance(loaded, setup) -> dict:
    import casadi

    from biooc import __version__
    from biooc.solve.ipopt import ipopt_version

    return {
        "biooc_version": __version__,
        "casadi_version": casadi.__version__,
        "ipopt_version": ipopt_version(),
        "linear_solver": loaded.spec.solver.linear_solver,
        "scenario_sha256": loaded.sha256,
        "numpy_version": np.__version__,
    }


def _ipopt_progress(label: str, quiet: bool):
    """A rich status line showing Ipopt's iterations; returns (context, report callback)."""
    from rich.progress import SpinnerColumn, TimeElapsedColumn

    progress = Progress(
        SpinnerColumn(),
        TextColumn(f"[bold]{label}[/]"),
        TextColumn("{task.description}"),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=quiet or not console.is_terminal,
    )
    task = progress.add_task("starting Ipopt", total=None)

    def report(iteration: int, objective: float, infeasibility: float) -> None:
        progress.update(
            task,
            description=(
                f"iter {iteration:4d}  objective {objective: .6e}  "
                f"infeasibility {infeasibility:.2e}"
            ),
        )

    return progress, report


def solve_scenario(
    loaded, *, steps: int | None = None, init: Path | None = None, quiet: bool = False
):
    """Build and solve a loaded scenario's problem; returns the OptimalMotion."""
    from biooc.scenario.build import build_problem
    from biooc.solve.driver import solve_problem, solver_options

    setup = build_problem(loaded.spec, steps=steps)
    criterion = " + ".join(c.name for c in setup.problem.criteria)
    progress, report = _ipopt_progress(f"{loaded.spec.name} [{criterion}]", quiet)
    with progress:
        motion = solve_problem(
            setup,
            solver_options(loaded.spec),
            guess=loaded.spec.solver.initial_guess,
            init_file=init,
            feasibility_first=loaded.spec.solver.feasibility_first,
            report=report,
        )
    return setup, motion


def write_motion(out: Path, loaded, setup, motion) -> Path:
    """Write an optimal control result atomically."""
    from biooc.results.hdf5 import optimal_control_writer, write_result

    return write_result(
        out,
        loaded=loaded,
        chain=setup.problem.chain,
        traj=motion.trajectory,
        diag=motion.diagnostics,
        kind="optimal_control",
        actuated=set(setup.problem.actuated),
        extra=optimal_control_writer(motion, _provenance(loaded, setup)),
    )


def _summary_line(name: str, motion) -> str:
    res, d = motion.result, motion.diagnostics
    L = max(np.abs(d.angular_momentum).max(), 1e-300)
    return (
        f"{name}: {res.status} after {res.iterations} iterations in {res.wall_time_s:.2f} s; "
        f"objective {res.objective:.6g}; constraint violation {res.constraint_violation:.1e}; "
        f"final point error {motion.final_point_error:.1e} m, final momentum "
        f"{motion.final_momentum:.1e} N s; max |g| {d.max_constraint_residual:.1e}, momentum "
        f"residual {d.max_momentum_residual / L:.1e} rel.; constraints on the stored "
        f"trajectory: " + ", ".join(f"{k} {v:.1e}" for k, v in motion.recovered_violations.items())
    )


def _check_output_dir(out: Path) -> None:
    if not out.parent.is_dir():
        from biooc.errors import ResultError

        msg = f"cannot write {out}: directory {out.parent} does not exist"
        raise ResultError(msg)


def run_solve(
    scenario: Path,
    *,
    output: Path | None = None,
    criterion: str | None = None,
    nodes: int | None = None,
    init: Path | None = None,
    variant: str | None = None,
    quiet: bool = False,
) -> tuple[Path, object]:
    """``biooc solve``: solve, write, print the summary; returns (file, OptimalMotion)."""
    from biooc.scenario.load import load_scenario

    loaded = load_scenario(scenario, variant=variant, criterion=criterion)
    out = Path(output) if output else Path(loaded.spec.output.file)
    if output is None and (variant or criterion):
        suffix = "-".join(x for x in (variant, criterion) if x)
        out = out.with_name(f"{out.stem}-{suffix}{out.suffix}")
    _check_output_dir(out)
    setup, motion = solve_scenario(loaded, steps=nodes, init=init, quiet=quiet)
    write_motion(out, loaded, setup, motion)
    if not quiet:
        console.print(_summary_line(loaded.spec.name, motion) + f" Wrote {out}", soft_wrap=True)
    return out, motion


def run_compare(
    scenario: Path,
    criteria: list[str],
    *,
    output: Path | None = None,
    nodes: int | None = None,
    variant: str | None = None,
    quiet: bool = False,
) -> Path:
    """``biooc compare``: one result per criterion and a summary table (CSV and rich)."""
    import csv

    from biooc.scenario.load import load_scenario
    from biooc.solve.evaluate import criteria_values, log_spiral_rms
    from biooc.transcription.problem import Criterion

    base = load_scenario(scenario, variant=variant)
    name = base.spec.name + (f"-{variant}" if variant else "")
    out_dir = Path(output) if output else Path("results") / f"{name}-compare"
    out_dir.mkdir(parents=True, exist_ok=True)
    loaded_all = [load_scenario(scenario, variant=variant, criterion=c) for c in criteria]
    rows = []
    for crit, loaded in zip(criteria, loaded_all, strict=True):
        setup, motion = solve_scenario(loaded, steps=nodes, quiet=quiet)
        path = write_motion(out_dir / f"{name}-{crit}.h5", loaded, setup, motion)
        evaluated = [Criterion(c, 1.0, base.spec.problem.options_for(c)) for c in criteria]
        values = criteria_values(motion, evaluated)
        row = {
            "criterion": crit,
            "status": motion.result.status,
            "success": motion.result.success,
            "iterations": motion.result.iterations,
            "wall_time_s": round(motion.result.wall_time_s, 3),
            "objective": motion.result.objective,
            "file": str(path),
        }
        row.update({f"value:{k}": v for k, v in values.items()})
        spiral = loaded.spec.problem.log_spiral
        if spiral is not None:
            k = setup.problem.chain.body_index[spiral.body]
            qb = motion.trajectory.q[:, 12 * k : 12 * k + 12]
            pts = qb[:, 0:3] + sum(spiral.point[i] * qb[:, 3 + 3 * i : 6 + 3 * i] for i in range(3))
            row["log_spiral_rms_m"] = log_spiral_rms(
                pts, np.asarray(spiral.center), np.asarray(spiral.normal)
            )
        rows.append(row)
        if not quiet:
            console.print(_summary_line(f"{name} [{crit}]", motion), soft_wrap=True)
    csv_path = out_dir / f"{name}-compare.csv"
    tmp = csv_path.with_name(f".{csv_path.name}.tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(csv_path)
    table = Table(title=f"{name}: criteria compared (rows: optimised for; columns: evaluated)")
    cols = ["criterion", "status", "iterations", "wall_time_s"] + [
        k for k in rows[0] if k.startswith("value:") or k == "log_spiral_rms_m"
    ]
    for c in cols:
        table.add_column(c.removeprefix("value:"))
    for row in rows:
        table.add_row(
            *[f"{row[c]:.4g}" if isinstance(row[c], float) else str(row[c]) for c in cols]
        )
    Console(width=None if sys.stdout.isatty() else 200).print(table)
    if not quiet:
        console.print(f"wrote {csv_path}")
    return csv_path


def run_muscles(scenario: Path, *, output: Path | None = None, variant: str | None = None) -> Path:
    """``biooc muscles``: moment arm table, Murray (1995) check, jump flags and a plot."""
    from biooc.errors import ScenarioError
    from biooc.muscles.report import murray_check, plot_sweep, sweep_moment_arms
    from biooc.scenario.build import build_chain, build_muscles
    from biooc.scenario.load import load_scenario

    loaded = load_scenario(scenario, variant=variant)
    muscles = build_muscles(loaded.spec.model)
    if not muscles:
        msg = "the model has no muscles"
        raise ScenarioError(msg, path=f"{scenario}: model.muscles")
    chain = build_chain(loaded.spec.model)
    sweep = sweep_moment_arms(chain, muscles)
    table = Table(title=f"{loaded.spec.name}: moment arms at 90 deg flexion, neutral pronation")
    for col in ("muscle", "axis", "model (cm)", "Murray 1995 (cm)", "check"):
        table.add_column(col)
    for name, axis, value, ref, ok in murray_check(sweep):
        table.add_row(
            name,
            axis,
            f"{100 * value:+.2f}",
            "-" if ref is None else f"{100 * ref:+.1f}",
            "ok" if ok else "OFF",
        )
    out = Console(width=None if sys.stdout.isatty() else 160)
    out.print(table)
    lengths = Table(title="lengths over the range (m)")
    for col in ("muscle", "min", "max"):
        lengths.add_column(col)
    for k, name in enumerate(sweep.names):
        lengths.add_row(name, f"{sweep.length[k].min():.3f}", f"{sweep.length[k].max():.3f}")
    out.print(lengths)
    jumps = sweep.jumps()
    out.print(
        "no jumps in length or moment arm over the range"
        if not jumps
        else "jumps (a path flipping sides):\n  " + "\n  ".join(jumps)
    )
    path = Path(output) if output else Path("results") / f"{loaded.spec.name}-muscles.png"
    if not path.parent.is_dir():
        from biooc.errors import ResultError

        msg = f"cannot write {path}: directory {path.parent} does not exist"
        raise ResultError(msg)
    plot_sweep(sweep, path)
    out.print(f"wrote {path}")
    return path
