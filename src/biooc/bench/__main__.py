"""``make bench``: timings, iterations and objectives of the torque-driven scenarios, the
refinement study of reach, the replay of the reach optimum through accurate continuous
dynamics, and the forward simulation speed. Prints a table, writes results/bench.json.

Run as ``python -m biooc.bench [--out results/bench.json]``. ``python -m biooc.bench
--multistart 13`` instead solves each of :data:`~biooc.bench.multistart.COARSE_PROBLEMS`
from 13 starts: the best-known objectives behind the tests' bounds (results/multistart.json);
``--starts-table 16`` the spread of 16 starts of each shipped muscle scenario and the K that
reproduces its best (:mod:`biooc.bench.starts`, results/starts_bench.json).
"""

from __future__ import annotations

import argparse
import itertools
import json
import platform
from pathlib import Path

from rich.console import Console

from biooc.bench import MUSCLE_SCENARIOS, TORQUE_SCENARIOS, save_rows, scenario_row, table
from biooc.bench.cache import CACHE_SCENARIOS, cache_table, scaling_table
from biooc.bench.multistart import multistart_main
from biooc.bench.paths import bench_cylinder_wrap, path_modes
from biooc.bench.refinement import reach_refinement, throw_speed_row, throw_speed_study
from biooc.bench.report import report_speed
from biooc.bench.simulation import simulation_speed
from biooc.bench.starts import starts_table
from biooc.results.atomic import write_atomically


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
        "--starts-table",
        type=int,
        metavar="STARTS",
        help="only the spread of STARTS starts (as biooc solve --starts) of every shipped "
        "muscle scenario at its N, and the K that reproduces the best; with --problems: "
        "labels such as weight_lift-mass_10; --out defaults to results/starts_bench.json",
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
        cols = ("steps", "status", "iterations", "objective", "construction_s",
                "construction_s_spread", "ipopt_s", "ipopt_s_spread", "ipopt_per_iteration_ms",
                "peak_memory_MB")  # fmt: skip
        console.print(table("reach against N", rows, cols))
        save_rows(console, Path(args.out or "results/scaling_bench.json"), rows)
        return
    if args.cache:
        names = args.problems.split(",") if args.problems else list(CACHE_SCENARIOS)
        rows = cache_table(names)
        cols = ("scenario", "run", "status", "iterations", "objective", "whole_command_s",
                "construction_s", "compilation_s", "ipopt_s", "rest_s",
                "peak_memory_MB")  # fmt: skip
        for r in rows:
            for c in cols:
                r.setdefault(c, "-")
        console.print(table("the compiled cache: whole biooc solve commands", rows, cols))
        save_rows(console, Path(args.out or "results/cache_bench.json"), rows)
        return
    if args.starts_table is not None:
        names = args.problems.split(",") if args.problems else None
        starts_table(console, args.starts_table, Path(args.out or "results/starts_bench.json"),
                     names)  # fmt: skip
        return
    if args.multistart is not None:
        out = Path(args.out or "results/multistart.json")
        multistart_main(console, args.multistart, args.problems, args.perturbation, out)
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
    console.print(table("torque-driven scenarios", rows, scenario_cols))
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
        table(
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
    console.print(table("muscle-driven scenarios", muscle_rows, scenario_cols))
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
    console.print(table("throw and shot put: speed, refinement, physics", speeds, speed_cols))
    console.print("muscle path modes (shelf, throw) ...")
    modes = path_modes()
    mode_cols = ("scenario", "path", "hessian", "status", "iterations", "total_wall_time_s")
    console.print(table("muscle path modes side by side", modes, (*mode_cols, "objective")))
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
