"""``make bench``: timings, iterations and objectives of the torque-driven scenarios, the
refinement study of reach, the replay of the reach optimum through accurate continuous
dynamics, and the forward simulation speed. Prints a table, writes results/bench.json.

Run as ``python -m biooc.bench [--out results/bench.json]``. ``python -m biooc.bench
--multistart 13`` instead solves each of :data:`COARSE_PROBLEMS` from 13 starts: the
best-known objectives behind the tests' bounds (results/multistart.json).
"""

from __future__ import annotations

import argparse
import itertools
import json
import platform
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from biooc.results.atomic import write_atomically

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
TORQUE_SCENARIOS = ("reach", "reach_mintime", "finger_grasp", "steering")
MUSCLE_SCENARIOS = ("arm_lift", "weight_lift", "shelf", "throw", "shotput")


def _solve(
    name: str,
    steps: int | None = None,
    criterion: str | None = None,
    variant: str | None = None,
    muscle_path: str | None = None,
    solver: dict | None = None,
    overrides: dict | None = None,
    perturb_seed: int | None = None,
    perturbation: float = 0.1,
    ipopt: dict | None = None,
):
    from biooc.pipeline import pipeline

    pipe = pipeline()
    start = time.perf_counter()
    loaded = pipe.load(
        SCENARIOS / f"{name}.yaml",
        criterion=criterion,
        variant=variant,
        overrides=overrides,
        steps=steps,
    )
    if muscle_path is not None:
        loaded.spec.model.muscle_path = muscle_path
    if solver:
        loaded.spec.solver = loaded.spec.solver.model_copy(update=solver)
    if ipopt:  # further Ipopt options, kept with the scenario's own
        options = {**loaded.spec.solver.options, **ipopt}
        loaded.spec.solver = loaded.spec.solver.model_copy(update={"options": options})
    setup = pipe.build(loaded)
    motion = pipe.solve(loaded, setup, seed=perturb_seed, perturbation=perturbation).motion
    return loaded, setup, motion, time.perf_counter() - start


def scenario_row(name: str, variant: str | None = None) -> dict:
    """Benchmark figures of one scenario's default problem."""
    _, _, motion, total = _solve(name, variant=variant)
    res, d = motion.result, motion.diagnostics
    L = max(float(np.abs(d.angular_momentum).max()), 1e-300)
    row = {
        "scenario": name + (f" ({variant})" if variant else ""),
        "status": res.status,
        "iterations": res.iterations,
        "ipopt_wall_time_s": res.wall_time_s,
        "total_wall_time_s": total,
        "nlp_function_share": res.nlp_function_time_s / res.wall_time_s if res.wall_time_s else 0,
        "objective": res.objective,
        "final_point_error_m": motion.final_point_error,
        "final_momentum_Ns": motion.final_momentum,
        "max_constraint_residual": d.max_constraint_residual,
        "momentum_residual_rel": d.max_momentum_residual / L,
    }
    if motion.muscles:
        acts = np.concatenate([m["activation"] for m in motion.muscles.values()])
        forces = np.concatenate([m["force"] for m in motion.muscles.values()])
        row["activation_range"] = [float(acts.min()), float(acts.max())]
        row["min_muscle_force_N"] = float(forces.min())
    if res.terms.get("throw_distance") is not None:
        row["final_hand_speed_along_throw_m_s"] = -res.terms["throw_distance"]
    return row


def path_modes(
    scenarios: tuple[str, ...] = ("shelf", "throw"),
    modes: tuple[str, ...] = ("line", "wrap", "smooth"),
    max_cpu_time_s: float = 150.0,
) -> list[dict]:
    """The muscle path modes side by side on the same problems: success, iterations, wall time,
    objective. ``line`` and ``smooth`` (:mod:`biooc.muscles.smooth_path`, what the
    scenarios ship with) run with the exact Hessian. ``wrap`` (Table 6.2) runs twice: with the
    exact Hessian (built per node function, :mod:`biooc.transcription.separable`; on the whole
    expanded graph it took about a minute and 7 GB for 8 steps of shelf) and with Ipopt's
    limited-memory Hessian, each capped at ``max_cpu_time_s``."""
    rows = []
    for name in scenarios:
        for mode in modes:
            hessians = ("exact", "limited-memory") if mode == "wrap" else ("exact",)
            for hessian in hessians:
                solver = None
                if mode == "wrap":
                    solver = {"hessian": hessian, "options": {"max_cpu_time": max_cpu_time_s}}
                _, _, motion, total = _solve(name, muscle_path=mode, solver=solver)
                res = motion.result
                rows.append(
                    {
                        "scenario": name,
                        "path": mode,
                        "hessian": res.options.get("hessian", res.options["hessian_approximation"]),
                        "status": res.status,
                        "success": res.success,
                        "iterations": res.iterations,
                        "total_wall_time_s": total,
                        "objective": res.objective,
                    }
                )
    return rows


def report_speed(n_results: int = 10) -> dict:
    """Wall time of ``biooc report`` for ``n_results`` results of the shipped scenarios (each
    solved, or simulated, at its own settings into a temporary directory first)."""
    import tempfile

    from biooc.report.bench import bench_report
    from biooc.run.simulate import run_simulation
    from biooc.run.solve import run_solve
    from biooc.scenario.load import load_scenario

    with tempfile.TemporaryDirectory(prefix="biooc-bench-") as tmp:
        files = []
        for scenario in sorted(SCENARIOS.glob("*.yaml"))[:n_results]:
            out = Path(tmp) / f"{scenario.stem}.h5"
            if load_scenario(scenario).spec.problem is None:
                run_simulation(scenario, output=out, quiet=True)
            else:
                run_solve(scenario, output=out, quiet=True)
            files.append(out)
        return {"scenarios": [f.stem for f in files], **bench_report(files)}


def reach_refinement(steps=(26, 52, 104)) -> list[dict]:
    """Optimal effort of reach at refined grids, and the replay error of each optimum."""
    from biooc.mechanics.minimal import replay
    from biooc.transcription.dmocc import body_point_numeric

    rows = []
    for n in steps:
        _, setup, motion, total = _solve("reach", steps=n)
        problem, traj = setup.problem, motion.trajectory
        q = replay(problem.chain, problem.q_init, np.zeros(problem.chain.n_q), traj.tau, traj.dt)
        target = problem.final_points[0]
        miss = np.linalg.norm(
            body_point_numeric(problem.chain, q[-1], target.body, target.point) - target.target
        )
        drift = max(
            np.linalg.norm(
                body_point_numeric(problem.chain, q[k], "hand", np.zeros(3))
                - body_point_numeric(problem.chain, traj.q[k], "hand", np.zeros(3))
            )
            for k in range(len(q))
        )
        rows.append(
            {
                "steps": n,
                "status": motion.result.status,
                "objective": motion.result.objective,
                "iterations": motion.result.iterations,
                "total_wall_time_s": total,
                "replay_final_miss_m": float(miss),
                "replay_max_hand_deviation_m": float(drift),
            }
        )
    return rows


def simulation_speed() -> dict:
    """Steps per second of the variational integrator on pendulum3 (5 s, dt 1e-2)."""
    from biooc.mechanics.discrete import DiscreteMechanics
    from biooc.mechanics.simulate import simulate
    from biooc.scenario.build import build_simulation
    from biooc.scenario.load import load_scenario

    setup = build_simulation(load_scenario(SCENARIOS / "pendulum3.yaml").spec)
    dm = DiscreteMechanics(setup.chain)
    simulate(setup.chain, setup.q0, setup.nu0, setup.dt, 5, setup.torque, dm=dm)  # warm-up
    traj = simulate(setup.chain, setup.q0, setup.nu0, setup.dt, setup.n_steps, setup.torque, dm=dm)
    return {
        "scenario": "pendulum3",
        "steps": traj.n_steps,
        "steps_per_second": traj.n_steps / traj.wall_time_s,
        "mean_newton_iterations": float(traj.newton_iterations.mean()),
    }


def throw_speed_row(name: str, variant: str | None = None, overrides: dict | None = None) -> dict:
    """A throw's (7.14) optimum checked against the continuous dynamics: the final speed, the
    final speed with the last interval integrated continuously from its start node, and the
    largest one-interval hand defect
    (:func:`biooc.results.checks.end_effector_after_intervals`; the end effector of the throws
    is the hand's centre of mass)."""
    from biooc.results.checks import end_effector_after_intervals

    direction = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    loaded, setup, motion, total = _solve(name, variant=variant, overrides=overrides)
    problem, traj = setup.problem, motion.trajectory
    acts = np.column_stack([motion.muscles[m.name]["activation"] for m in problem.muscles])
    nodes, ends = end_effector_after_intervals(problem, traj.q, traj.p, traj.tau, traj.dt, acts)
    n = problem.n_steps
    bound = loaded.spec.problem.max_increment_deg
    return {
        "scenario": name + (f" ({variant})" if variant else ""),
        "steps": n,
        "max_increment_deg": bound or "none",
        "cap_deg_per_15_steps": bound * n / 15 if bound else "none",
        "status": motion.result.status,
        "iterations": motion.result.iterations,
        "total_wall_time_s": total,
        "duration_s": traj.dt * n,
        "final_speed_m_s": float(direction @ (nodes[-1] - nodes[-2]) / traj.dt),
        "continuous_final_speed_m_s": float(direction @ (ends[-1] - nodes[-2]) / traj.dt),
        "max_interval_defect_m": float(np.linalg.norm(ends - nodes[1:], axis=1).max()),
    }


def throw_speed_study(
    cases=(
        ("throw", 15, 20.0),
        ("throw", 15, 45.0),
        ("throw", 15, None),
        ("throw", 30, 20.0),
        ("throw", 30, 45.0),
        ("throw", 60, 45.0),
        ("shotput", 15, 20.0),
        ("shotput", 15, 45.0),
        ("shotput", 15, None),
        ("shotput", 30, 20.0),
        ("shotput", 30, 45.0),
        ("shotput", 30, None),
    ),
) -> list[dict]:
    """How fast can the reference arm throw? throw and shotput at N steps over the same range
    of durations (dt_range scaled by 15 / N) and with the per-step increment bound scaled to
    the same joint speed (``cap`` deg per N = 15 step; None: no bound), each optimum checked
    against the continuous dynamics (:func:`throw_speed_row`)."""
    rows = []
    for name, n, cap in cases:
        f = n / 15
        overrides = {
            "problem.steps": n,
            "problem.dt_range": [0.0175 / f, 0.0225 / f],
            "problem.max_increment_deg": None if cap is None else cap / f,
        }
        rows.append(throw_speed_row(name, overrides=overrides))
    return rows


# The coarse problems whose best-known objectives the tests use as bounds
# (tests/solve/test_solve.py, tests/integration/test_muscle_oc.py, tests/muscles/test_throw_shape.py):
# name -> keyword arguments of _solve.
COARSE_PROBLEMS = {
    "reach": {"name": "reach", "steps": 10},
    "reach_mintime": {"name": "reach_mintime", "steps": 10},
    "finger_grasp": {"name": "finger_grasp", "steps": 8},
    "steering": {"name": "steering", "steps": 10},
    "arm_lift-line": {"name": "arm_lift", "steps": 10, "muscle_path": "line"},
    "weight_lift-line": {"name": "weight_lift", "steps": 10, "muscle_path": "line"},
    "weight_lift-mass_10-line": {
        "name": "weight_lift",
        "variant": "mass_10",
        "steps": 16,
        "muscle_path": "line",
    },
    "shelf-line": {"name": "shelf", "steps": 10, "muscle_path": "line"},
    "throw-line": {"name": "throw", "steps": 10, "muscle_path": "line"},
    "shotput-line": {"name": "shotput", "steps": 12, "muscle_path": "line"},
    "throw": {"name": "throw", "steps": 15},
    "shotput": {"name": "shotput", "steps": 15},
    "shotput-unbounded": {
        "name": "shotput",
        "steps": 15,
        "overrides": {"problem.max_increment_deg": None},
    },
}


def multistart(problem: str, seeds=range(13), perturbation: float = 0.1, measure=None) -> dict:
    """Best-known objective of one of :data:`COARSE_PROBLEMS` by multi-start.

    The problem is solved from the scenario's own guess (seed 0) and from seeded
    perturbations of it (:func:`biooc.solve.driver.perturb_guess`; a seed gives the same
    guess on every machine), each with its first-order conditions recomputed
    (:func:`biooc.solve.optimality.first_order_optimality`). Size 0.1 explores other local
    optima; a size near round-off (1e-9) instead samples where the unperturbed start can end
    on other machines, whose BLAS kernels change Ipopt's path by round-off. Starts perturbed
    by less than 1e-6 keep the objective scaling of the unperturbed one
    (``obj_scaling_factor`` = 1 / |f(x0)|): an objective that vanishes at the guess (the
    throws' final speed from rest) would otherwise be scaled by 1e8 and more, a different
    path for another reason than round-off.

    Parameters
    ----------
    problem
        A key of :data:`COARSE_PROBLEMS`.
    seeds
        The starts; 0 is the unperturbed guess.
    perturbation
        Size of the perturbations (fraction of the ranges, see ``perturb_guess``).
    measure
        Optional ``measure(motion) -> dict`` whose items are added to each start's row.

    Returns
    -------
    dict
        ``starts``: one row per seed (status, iterations, objective, stationarity,
        complementarity, primal infeasibility, wall time); ``best`` and ``best_seed``: the
        lowest objective of the starts that end in ``Solve_Succeeded``; ``spread``: the lowest
        and highest of those.
    """
    from biooc.solve.optimality import first_order_optimality

    ipopt = None
    if perturbation < 1e-6:
        # the scaling solve_nlp derives from the unperturbed guess, found without iterating
        _, _, guess, _ = _solve(**COARSE_PROBLEMS[problem], ipopt={"max_iter": 0})
        ipopt = {"obj_scaling_factor": guess.result.options["obj_scaling_factor"]}
    rows = []
    for seed in seeds:
        _, _, motion, total = _solve(
            **COARSE_PROBLEMS[problem],
            perturb_seed=seed,
            perturbation=perturbation,
            ipopt=ipopt if seed else None,
        )
        res = motion.result
        kkt = first_order_optimality(motion.transcription, res)
        rows.append(
            {
                "seed": seed,
                "status": res.status,
                "iterations": res.iterations,
                "objective": res.objective,
                "stationarity": kkt.stationarity,
                "complementarity": kkt.complementarity,
                "primal_infeasibility": kkt.primal_infeasibility,
                "total_wall_time_s": total,
                **(measure(motion) if measure else {}),
            }
        )
    ok = [r for r in rows if r["status"] == "Solve_Succeeded"]
    best = min(ok, key=lambda r: r["objective"], default=None)
    objectives = [r["objective"] for r in ok]
    return {
        "problem": problem,
        "seeds": list(seeds),
        "perturbation": perturbation,
        "starts": rows,
        "best": best["objective"] if best else float("nan"),
        "best_seed": best["seed"] if best else None,
        "spread": [min(objectives), max(objectives)] if ok else [],
    }


def _table(title: str, rows: list[dict], columns: tuple[str, ...]) -> Table:
    table = Table(title=title)
    for col in columns:
        table.add_column(col)
    for r in rows:
        table.add_row(*[f"{r[c]:.5g}" if isinstance(r[c], float) else str(r[c]) for c in columns])
    return table


def _multistart_main(
    console: Console, seeds: int, problems: str | None, perturbation: float, out: Path
) -> None:
    names = problems.split(",") if problems else list(COARSE_PROBLEMS)
    unknown = sorted(set(names) - set(COARSE_PROBLEMS))
    if unknown:
        raise SystemExit(f"unknown problems {unknown}; known: {', '.join(COARSE_PROBLEMS)}")
    rows = []
    for name in names:
        console.print(f"multi-start {name} ...")
        r = multistart(name, range(seeds), perturbation)
        starts = [s for s in r["starts"] if s["status"] == "Solve_Succeeded"]
        plain = r["starts"][0]
        rows.append(
            {
                "problem": name,
                "succeeded": f"{len(starts)}/{len(r['starts'])}",
                "best": r["best"],
                "best_seed": r["best_seed"],
                "worst": r["spread"][1] if r["spread"] else float("nan"),
                "seed_0": plain["objective"],
                "seed_0_status": plain["status"],
                "max_stationarity": max((s["stationarity"] for s in starts), default=0.0),
                "detail": r,
            }
        )
    cols = ("problem", "succeeded", "best", "best_seed", "worst", "seed_0", "seed_0_status",
            "max_stationarity")  # fmt: skip
    title = f"multi-start, seeds 0-{seeds - 1}, perturbation {perturbation:g}"
    console.print(_table(title, rows, cols))
    from biooc import __version__

    meta = {
        "biooc": __version__,
        "python": platform.python_version(),
        "seeds": seeds,
        "perturbation": perturbation,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = json.dumps({"machine": meta, "problems": rows}, indent=2)
    write_atomically(out, lambda tmp: tmp.write_text(payload))
    console.print(f"wrote {out}")


CACHE_SCENARIOS = TORQUE_SCENARIOS + MUSCLE_SCENARIOS


def _timed_command(args: list[str], env: dict) -> tuple[float, float, int]:
    """(wall time s, peak memory MB, exit code) of one command in a child process."""
    import os
    import subprocess

    start = time.perf_counter()
    proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return time.perf_counter() - start, usage.ru_maxrss / 1024, proc.returncode


def cache_table(names=CACHE_SCENARIOS, steps: dict | None = None) -> list[dict]:
    """Whole ``biooc solve`` commands per scenario, each in a fresh process: without the cache
    (everything built), cold (an empty cache: built, then compiled before the solve,
    ``BIOOC_COMPILE=wait``) and warm (the compiled cache filled by the cold run). Per run:
    the whole command, Ipopt's wall time, construction = the rest (imports included),
    iterations, objective and peak memory of the solve process (the compiler's not
    counted)."""
    import os
    import sys
    import tempfile

    import h5py

    rows = []
    for name in names:
        with tempfile.TemporaryDirectory(prefix="biooc-cache-bench-") as tmp:
            out = Path(tmp) / "r.h5"
            cmd = [sys.executable, "-m", "biooc", "solve", str(SCENARIOS / f"{name}.yaml"), "-o", str(out)]
            if steps and name in steps:
                cmd += ["--nodes", str(steps[name])]
            runs = (
                ("uncached", {"BIOOC_CACHE": "off"}),
                ("cold", {"BIOOC_COMPILE": "wait"}),
                ("warm", {"BIOOC_COMPILE": "wait"}),
            )
            for label, extra in runs:
                env = dict(os.environ, BIOOC_CACHE_DIR=str(Path(tmp) / "cache"), **extra)
                wall, mem, code = _timed_command(cmd, env)
                row = {"scenario": name, "run": label, "exit_code": code,
                       "whole_command_s": wall, "peak_memory_MB": mem}  # fmt: skip
                if out.is_file():
                    with h5py.File(out, "r") as f:
                        a = f["solver"].attrs
                        row.update(status=str(a["status"]), iterations=int(a["iterations"]),
                                   objective=float(a["objective"]),
                                   ipopt_s=float(a["wall_time_s"]))  # fmt: skip
                        row["construction_s"] = wall - row["ipopt_s"]
                    out.unlink()
                rows.append(row)
    return rows


_SCALING_CHILD = """
import json, resource, sys, time
from biooc.pipeline import pipeline
from biooc.solve.ipopt import build_solver
from biooc.solve.driver import solver_options
pipe = pipeline()
loaded = pipe.load(sys.argv[1], steps=int(sys.argv[2]))
setup = pipe.build(loaded)
start = time.perf_counter()
tr, _ = pipe.transcription(setup.problem)
build_solver(tr, solver_options(loaded.spec).ipopt_options())
construction = time.perf_counter() - start
motion = pipe.solve(loaded, setup).motion
res = motion.result
print(json.dumps({"construction_s": construction, "ipopt_s": res.wall_time_s,
                  "iterations": res.iterations, "status": res.status, "objective": res.objective,
                  "peak_memory_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def scaling_table(name: str = "reach", steps=(13, 26, 52, 104, 208)) -> list[dict]:
    """Construction (transcription, derivative functions and the Ipopt solver, with the
    derivative cache off), Ipopt's time per iteration and peak memory against N, each N in a
    fresh process."""
    import os
    import subprocess
    import sys

    rows = []
    env = dict(os.environ, BIOOC_CACHE="off")
    for n in steps:
        proc = subprocess.run(
            [sys.executable, "-c", _SCALING_CHILD, str(SCENARIOS / f"{name}.yaml"), str(n)],
            capture_output=True, text=True, env=env, check=True,
        )  # fmt: skip
        row = {"scenario": name, "steps": n, **json.loads(proc.stdout.strip().splitlines()[-1])}
        row["ipopt_per_iteration_ms"] = 1e3 * row["ipopt_s"] / max(row["iterations"], 1)
        rows.append(row)
    return rows


def _save_rows(console: Console, out: Path, rows: list[dict]) -> None:
    """Write benchmark rows as JSON, atomically."""
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = json.dumps(rows, indent=2)
    write_atomically(out, lambda tmp: tmp.write_text(payload))
    console.print(f"wrote {out}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="JSON file (results/bench.json, results/multistart.json)")
    parser.add_argument(
        "--multistart",
        type=int,
        metavar="SEEDS",
        help="only the multi-start of the coarse test problems (seeds 0..SEEDS-1) behind the "
        "tests' best-known objectives; --out defaults to results/multistart.json",
    )
    parser.add_argument(
        "--problems",
        help="with --multistart: comma-separated keys of COARSE_PROBLEMS; with --cache: "
        "scenario names",
    )
    parser.add_argument(
        "--perturbation",
        type=float,
        default=0.1,
        help="with --multistart: size of the perturbed starts (1e-9: round-off)",
    )
    parser.add_argument(
        "--cache",
        action="store_true",
        help="only the cache table: every scenario uncached, cold and warm (whole commands); "
        "--out defaults to results/cache_bench.json",
    )
    parser.add_argument(
        "--scaling", action="store_true",
        help="only the construction / Ipopt-per-iteration / memory table of reach against N",
    )  # fmt: skip
    args = parser.parse_args(argv)
    console = Console(width=160)
    if args.scaling:
        rows = scaling_table()
        cols = ("steps", "status", "iterations", "objective", "construction_s", "ipopt_s",
                "ipopt_per_iteration_ms", "peak_memory_MB")  # fmt: skip
        console.print(_table("reach against N", rows, cols))
        _save_rows(console, Path(args.out or "results/scaling_bench.json"), rows)
        return
    if args.cache:
        names = args.problems.split(",") if args.problems else list(CACHE_SCENARIOS)
        rows = cache_table(names)
        cols = ("scenario", "run", "status", "iterations", "objective", "whole_command_s",
                "ipopt_s", "construction_s", "peak_memory_MB")  # fmt: skip
        for r in rows:
            for c in cols:
                r.setdefault(c, "-")
        console.print(_table("the compiled cache: whole biooc solve commands", rows, cols))
        _save_rows(console, Path(args.out or "results/cache_bench.json"), rows)
        return
    if args.multistart is not None:
        out = Path(args.out or "results/multistart.json")
        _multistart_main(console, args.multistart, args.problems, args.perturbation, out)
        return
    rows = []
    for name in TORQUE_SCENARIOS:
        console.print(f"solving {name} ...")
        rows.append(scenario_row(name))
    scenario_cols = (
        "scenario",
        "status",
        "iterations",
        "ipopt_wall_time_s",
        "total_wall_time_s",
        "nlp_function_share",
        "objective",
        "final_point_error_m",
        "momentum_residual_rel",
    )
    console.print(_table("torque-driven scenarios", rows, scenario_cols))
    console.print("reach refinement ...")
    refinement = reach_refinement()
    refinement_cols = (
        "steps",
        "status",
        "objective",
        "iterations",
        "total_wall_time_s",
        "replay_final_miss_m",
        "replay_max_hand_deviation_m",
    )
    console.print(
        _table(
            "reach: refinement and replay through continuous dynamics (DOP853)",
            refinement,
            refinement_cols,
        )
    )
    objs = [r["objective"] for r in refinement]
    changes = [abs(b - a) for a, b in itertools.pairwise(objs)]
    console.print(f"effort changes under refinement: {[f'{c:.4g}' for c in changes]}")
    console.print("muscle-driven scenarios ...")
    muscle_rows = [scenario_row(n) for n in MUSCLE_SCENARIOS]
    muscle_rows += [scenario_row("weight_lift", v) for v in ("mass_5", "mass_10")]
    console.print(_table("muscle-driven scenarios", muscle_rows, scenario_cols))
    for r in muscle_rows:
        if "final_hand_speed_along_throw_m_s" in r:
            console.print(
                f"{r['scenario']}: final hand speed along the throw direction "
                f"{r['final_hand_speed_along_throw_m_s']:.2f} m/s"
            )
    console.print("throw and shot put speeds under refinement ...")
    speeds = throw_speed_study()
    speeds += [throw_speed_row(name, variant="fine") for name in ("throw", "shotput")]
    speed_cols = ("scenario", "steps", "max_increment_deg", "cap_deg_per_15_steps", "status",
                  "iterations",
                  "total_wall_time_s", "final_speed_m_s", "continuous_final_speed_m_s",
                  "max_interval_defect_m")  # fmt: skip
    console.print(_table("throw and shot put: speed, refinement, physics", speeds, speed_cols))
    console.print("muscle path modes (shelf, throw) ...")
    modes = path_modes()
    mode_cols = ("scenario", "path", "hessian", "status", "iterations", "total_wall_time_s")
    console.print(_table("muscle path modes side by side", modes, (*mode_cols, "objective")))
    from biooc.muscles.paths_bench import bench_cylinder_wrap

    wrap = bench_cylinder_wrap(n=200)
    console.print(f"cylinder_wrap: {wrap}")
    console.print("report of 10 results ...")
    report = report_speed(10)
    console.print(f"biooc report: {report}")
    speed = simulation_speed()
    console.print(f"variational integrator: {speed['steps_per_second']:.0f} steps/s on pendulum3")
    out = {
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "scenarios": rows,
        "muscle_scenarios": muscle_rows,
        "cylinder_wrap": wrap,
        "path_modes": modes,
        "throw_speed_study": speeds,
        "report": report,
        "reach_refinement": refinement,
        "refinement_changes": changes,
        "simulation": speed,
    }
    path = Path(args.out or "results/bench.json")
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(path, lambda tmp: tmp.write_text(json.dumps(out, indent=2)))
    console.print(f"wrote {path}")


if __name__ == "__main__":
    main()
