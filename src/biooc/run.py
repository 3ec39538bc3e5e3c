"""Library functions behind the CLI commands: load, build, run, write, summarise."""

from __future__ import annotations

import os
import platform
import sys
from dataclasses import dataclass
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
    from biooc.scenario.example import is_example_file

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

    loaded = load_scenario(scenario, variant=variant)
    try:
        setup = build_simulation(loaded.spec, integrator=integrator, dt=dt, duration=duration)
    except BioocError as exc:
        raise with_file(exc, loaded.path) from None
    out = Path(output) if output else Path(loaded.spec.output.file)
    if output is None:
        out = derived_output(out, variant)
    _check_output_dir(out)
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
    """``biooc simulate`` of a muscle example file (E1, E2; :mod:`biooc.scenario.example`)."""
    from biooc.errors import ScenarioError
    from biooc.muscles.examples import simulate_arm_lift, simulate_point_mass
    from biooc.results.example_result import write_example_result
    from biooc.scenario.example import load_example, with_simulation

    if variant is not None:
        raise ScenarioError("muscle example files have no variants", path=f"{scenario}: variant")
    loaded = with_simulation(
        load_example(scenario), integrator=integrator, dt=dt, duration=duration
    )
    spec = loaded.spec
    sim = spec.simulation
    out = Path(output) if output else Path(spec.output.file)
    _check_output_dir(out)
    ex = spec.example
    import contextlib

    busy = f"{spec.name}: {sim.integrator}, {sim.n_steps} steps"
    show = not quiet and console.is_terminal
    with console.status(busy) if show else contextlib.nullcontext():
        if ex.kind == "point_mass":
            run = simulate_point_mass(
                ex.mass, ex.gearing, sim.dt, sim.duration, sim.integrator,
                rtol=sim.rtol, atol=sim.atol,
            )  # fmt: skip
        else:
            run = simulate_arm_lift(
                sim.dt, sim.duration, sim.integrator, stimulus=ex.stimulus, period=ex.period,
                rtol=sim.rtol, atol=sim.atol,
            )  # fmt: skip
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


def _solver_cells(f) -> tuple[str, str, str]:
    """(status, criterion, objective) of an optimal control result, blanks otherwise."""
    if "solver" not in f:
        return "", "", ""
    s = f["solver"].attrs
    return str(s["status"]), str(s["criterion"]), f"{s['objective']:.6g}"


def report_results(paths: list[Path], *, output: Path | None = None, site: bool = True) -> None:
    """Print a table summarising result files, then (``site``) build the report site in
    ``output`` (default ``report/`` beside the first file), see :mod:`biooc.report.site`.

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
        "max |Echec| (J)",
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
                if str(f.attrs["kind"]) == "muscle_example":
                    # E changes by the muscle work; its balance error is Echec (6.14)
                    echec = np.max(np.abs(np.asarray(d["energy_error"])))
                    residuals = ("", "", "", f"{echec:.2e}")
                else:
                    residuals = (
                        f"{d.attrs['max_constraint_residual']:.2e}",
                        f"{d.attrs['max_momentum_residual']:.2e}",
                        f"{E[-1] - E[0]:+.3e}",
                        "",
                    )
                row = (
                    Path(path).name,
                    str(f.attrs["scenario_name"]),
                    str(f.attrs["kind"]),
                    str(f.attrs.get("integrator", "")),
                    str(len(f["time"]) - 1),
                    *residuals,
                    f"{d.attrs['wall_time_s']:.2f}",
                    *_solver_cells(f),
                )
            except KeyError as exc:
                msg = f"{path}: incomplete biooc result ({exc.args[0] if exc.args else exc})"
                raise ResultError(msg) from exc
            table.add_row(*row)
    Console(width=None if sys.stdout.isatty() else 220).print(table)
    if site:
        _build_report_site(paths, output)


def _build_report_site(paths: list[Path], output: Path | None) -> None:
    from biooc.report.site import build_site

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
            paths, out, progress=lambda label: bar.update(task, advance=1, description=label)
        )
    console.print(f"wrote {len(site.pages)} pages and {site.n_figures} figures to {site.index}")


def run_export(path: Path, fmt: str, *, output: Path | None = None) -> Path:
    """``biooc export``: a result as CSV or OpenSim Storage (.sto); returns the file."""
    from biooc.report.export import export_result

    out = export_result(path, fmt, output)
    console.print(f"wrote {out}")
    return out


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
        "package_versions": _package_versions(),
        "python_version": platform.python_version(),
        "platform": platform.platform(),
        "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE", ""),
    }


def _package_versions() -> str:
    """JSON {distribution: version} of biooc's runtime dependencies as installed: the
    versions that actually ran (compare constraints.txt)."""
    import json
    import re
    from importlib import metadata

    names = ["biooc"]
    for req in metadata.requires("biooc") or []:
        if "extra ==" not in req:
            names.append(re.split(r"[ <>=!~;\[]", req, maxsplit=1)[0])
    versions = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return json.dumps(versions, sort_keys=True)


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
    """Build and solve a loaded scenario's problem (:mod:`biooc.pipeline`); returns
    (setup, OptimalMotion)."""
    from biooc.pipeline import pipeline

    pipe = pipeline()
    setup = pipe.build(loaded, steps)
    criterion = " + ".join(c.name for c in setup.problem.criteria)
    progress, report = _ipopt_progress(f"{loaded.spec.name} [{criterion}]", quiet)
    with progress:
        solved = pipe.solve(loaded, setup, init=init, report=report)
    return setup, solved.motion


def write_motion(out: Path, loaded, setup, motion) -> Path:
    """Write an optimal control result atomically."""
    from biooc.pipeline import Solved, pipeline

    solved = Solved(loaded, setup, motion, built=False)
    return pipeline().write(out, solved, _provenance(loaded, setup))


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
    """Refuse an output that is not a regular file or absent, before any work
    (:func:`biooc.results.atomic.check_output_file`)."""
    from biooc.results.atomic import check_output_file

    check_output_file(out)


def derived_output(base: Path, *parts: str | None) -> Path:
    """``base`` with ``-part`` suffixes (variant, criterion) added to its stem, in the same
    directory. Each part is reduced to letters, digits, ``_``, ``-`` and ``.``, so that a name
    from the command line or a scenario cannot climb out of the directory (``../x``)."""
    import re

    def clean_part(part: str) -> str:
        part = re.sub(r"[^A-Za-z0-9_.-]|\.\.+", "_", part)
        return re.sub(r"_+", "_", part).strip("._") or "_"

    clean = [clean_part(p) for p in parts if p]
    if not clean:
        return base
    return base.with_name(f"{base.stem}-{'-'.join(clean)}{base.suffix}")


def partial_output(out: Path) -> Path:
    """The partial result of an interrupted solve: ``NAME.partial.h5`` next to ``out``."""
    return out.with_name(f"{out.stem}.partial{out.suffix or '.h5'}")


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

    loaded = load_scenario(scenario, variant=variant, criterion=criterion)
    out = Path(output) if output else Path(loaded.spec.output.file)
    if output is None:
        out = derived_output(out, variant, criterion)
    _check_output_dir(out)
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
        setup, motion = solve_scenario(loaded, steps=nodes, init=init, quiet=quiet)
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
        console.print(_summary_line(loaded.spec.name, motion) + f" Wrote {out}", soft_wrap=True)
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

    import h5py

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
            errors = "; ".join(f"seed {t.seed}: {o.error}" for t, o in zip(tasks, outcomes,
                                                                           strict=True))  # fmt: skip
            from biooc.errors import BioocError

            raise BioocError(f"no start produced a result: {errors}")
        source = Path(tmp) / f"start-{chosen['seed']}.h5"

        def write(path: Path) -> None:
            shutil.copyfile(source, path)
            _store_starts(path, rows, chosen["seed"])

        write_atomically(out, write)
    if not quiet:
        console.print(
            f"{name}: best of {starts} starts is seed {chosen['seed']} ({chosen['status']}); "
            + spread_line(rows) + f". Wrote {out}",
            soft_wrap=True,
        )
    result = SimpleNamespace(success=chosen["success"], status=chosen["status"])
    return out, StartsOutcome(result, rows, best["seed"] if best else None)


def _store_starts(path: Path, rows: list[dict], best_seed: int) -> None:
    """``solver/starts``: one entry per start, with units; the spread as attributes."""
    import h5py

    ok = sorted(r["objective"] for r in rows if r["success"])
    with h5py.File(path, "a") as f:
        if "sweep" in f:
            del f["sweep"]  # the task bookkeeping of the worker
        g = f["solver"].create_group("starts")
        columns = {
            "seed": ("1", np.array([r["seed"] for r in rows], np.int64)),
            "success": ("1", np.array([r["success"] for r in rows], bool)),
            "iterations": ("1", np.array([r["iterations"] for r in rows], np.int64)),
            "objective": ("the criterion's unit", np.array([r["objective"] for r in rows])),
            "wall_time_s": ("s", np.array([r["wall_time_s"] for r in rows])),
        }
        for key, (unit, data) in columns.items():
            ds = g.create_dataset(key, data=data)
            ds.attrs["unit"] = unit
        ds = g.create_dataset("status", data=np.array([r["status"] for r in rows], dtype="S"))
        ds.attrs["unit"] = "Ipopt's return status"
        g.attrs["best_seed"] = best_seed
        g.attrs["n_starts"] = len(rows)
        g.attrs["n_succeeded"] = len(ok)
        if ok:
            g.attrs["best"] = ok[0]
            g.attrs["median"] = float(np.median(ok))
            g.attrs["within_1_percent"] = int(sum(v <= ok[0] + 0.01 * abs(ok[0]) for v in ok))
        g.attrs["unit"] = "best, median: the criterion's unit; counts: 1"
        g.attrs["summary"] = spread_line(rows)


COMPARE_SCENARIOS = (
    "shotput", "throw", "shelf", "weight_lift", "arm_lift", "reach", "steering", "finger_grasp",
)  # fmt: skip
"""The shipped optimal-control scenarios of the thesis that ``biooc compare`` runs without a
scenario argument (the most expensive first, so that the workers finish together)."""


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

    base = load_scenario(scenario, variant=variant)
    name = base.spec.name + (f"-{variant}" if variant else "")
    for c in criteria:  # every criterion valid before anything runs
        load_scenario(scenario, variant=variant, criterion=c)
    from biooc.solve.linear_solvers import check_linear_solver

    where = f"{base.path}: solver.linear_solver"
    check_linear_solver(base.spec.solver.linear_solver, where=where)
    if base.spec.problem is not None:  # the budget before any task runs (exit 2)
        from biooc.scenario.budget import check_nlp_budget

        model, steps = base.spec.model, nodes or base.spec.problem.steps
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
        title = "every scenario: criteria compared (rows: scenario, optimised for; columns: evaluated)"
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
    elbow = chain.joint_by_name.get("elbow")
    if elbow is None or elbow.kind != "cardan":
        # the sweep is the thesis' elbow (flexion, pronation); an imported OpenSim model's
        # moment arms are checked against OpenSim's own (python -m biooc.osim_bench)
        known = ", ".join(f"{j.name} ({j.kind})" for j in chain.joints)
        msg = (
            "biooc muscles sweeps the thesis' elbow, a cardan joint named 'elbow'; this model "
            f"has none (joints: {known})"
        )
        raise ScenarioError(msg, path=f"{scenario}: model.joints")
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
    _check_output_dir(path)
    plot_sweep(sweep, path)
    out.print(f"wrote {path}")
    return path


def show_cache() -> None:
    """``biooc cache info``: the cache directory, its entries and the compiler."""
    from biooc.transcription.cache import cache_dir, compile_mode, compiler, enabled, entries

    root = cache_dir()
    items = entries(root)
    total = sum(e.size_bytes for e in items)
    cc = compiler() or "none (node functions run uncompiled)"
    state = "on" if enabled() else "off (BIOOC_CACHE)"
    out = Console(width=None if sys.stdout.isatty() else 160)
    out.print(
        f"cache {root}: {state}; {len(items)} entries, {total / 1e6:.1f} MB; "
        f"{sum(e.compiled for e in items)} compiled; compiler {cc}; compile {compile_mode()}",
        soft_wrap=True,
    )
    if items:
        table = Table("node function", "compiled", "size_MB", "created", "key")
        for e in items:
            table.add_row(e.name, "yes" if e.compiled else "no", f"{e.size_bytes / 1e6:.2f}",
                          e.created, e.key[:16])  # fmt: skip
        out.print(table)
