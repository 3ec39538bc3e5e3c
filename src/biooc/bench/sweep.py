"""Sweep benchmark: the long throw from 8 starts (``scenarios/sweeps/throw_seeds.yaml``) on 1
and on 2 local worker processes.

Reports the best final hand speed (the throw's objective (7.14) is minus the final hand
velocity along (e2 + e3)/sqrt(2), m/s), its spread over the seeds that converged, and the
speedup of 2 workers over 1 (wall time of the whole sweep, worker start-up included)::

    python -m biooc.bench.sweep [--out results/sweep_bench.json] [--workers 1,2]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

SWEEP = Path(__file__).resolve().parents[3] / "scenarios" / "sweeps" / "throw_seeds.yaml"


def bench_sweep(sweep: Path = SWEEP, workers: tuple[int, ...] = (1, 2)) -> dict:
    """Run ``sweep`` once per worker count (fresh output directories, nothing resumed).

    Returns
    -------
    dict
        Per worker count: wall time (s), tasks, succeeded, best speed (m/s), speeds by
        seed, the summed task time (s) and the concurrency (summed task time / wall time);
        and ``speedup`` (time of the fewest workers / time of the most).
    """
    from biooc.sweep.runner import run_sweep

    out: dict = {"sweep": str(sweep), "runs": {}}
    for n in workers:
        with tempfile.TemporaryDirectory(prefix="biooc-sweep-bench-") as tmp:
            start = time.perf_counter()
            report = run_sweep(sweep, output=Path(tmp), workers=n, quiet=True)
            wall = time.perf_counter() - start
        speeds = {
            t.seed: -o.objective
            for t, o in zip(report.tasks, report.outcomes, strict=True)
            if o is not None and o.success
        }
        out["runs"][n] = {
            "workers": n,
            "wall_time_s": wall,
            "tasks": len(report.tasks),
            "succeeded": len(speeds),
            "best_speed_m_per_s": max(speeds.values()) if speeds else None,
            "best_seed": max(speeds, key=speeds.get) if speeds else None,
            "spread_m_per_s": max(speeds.values()) - min(speeds.values()) if speeds else None,
            "speed_by_seed_m_per_s": speeds,
            "solve_time_s": sum(o.task_time_s or 0.0 for o in report.outcomes if o is not None),
        }
        # sum of the tasks' own times over the wall time: how many ran at once on average
        # (the speedup falls below it when other processes take the cores)
        out["runs"][n]["concurrency"] = out["runs"][n]["solve_time_s"] / wall
    lo, hi = min(workers), max(workers)
    if lo != hi:
        out["speedup"] = out["runs"][lo]["wall_time_s"] / out["runs"][hi]["wall_time_s"]
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="write the figures as JSON")
    parser.add_argument("--workers", default="1,2", help="worker counts, e.g. 1,2")
    parser.add_argument("--sweep", type=Path, default=SWEEP)
    args = parser.parse_args(argv)
    workers = tuple(int(w) for w in args.workers.split(","))
    result = bench_sweep(args.sweep, workers)
    for n, run in result["runs"].items():
        seeds = ", ".join(f"{s}: {v:.4f}" for s, v in run["speed_by_seed_m_per_s"].items())
        print(
            f"{n} worker(s): {run['wall_time_s']:.1f} s for {run['tasks']} tasks, "
            f"{run['succeeded']} converged; best final hand speed "
            f"{run['best_speed_m_per_s']:.4f} m/s (seed {run['best_seed']}), spread "
            f"{run['spread_m_per_s']:.4f} m/s; concurrency {run['concurrency']:.2f}; "
            f"speeds by seed {{{seeds}}}"
        )
    if "speedup" in result:
        print(f"speedup of {max(workers)} workers over {min(workers)}: {result['speedup']:.2f}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
