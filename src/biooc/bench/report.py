"""Benchmark of the report: the wall time of :func:`biooc.report.site.build_site` for a set of
result files (the issue asks under 30 s for ten results), and for the shipped scenarios'
results (:func:`report_speed`, part of ``make bench``).

``python -m biooc.bench.report FILES... [--out DIR]`` prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from biooc.bench import SCENARIOS


def bench_report(paths: list[str | Path], out_dir: str | Path | None = None) -> dict:
    """Build the report site of ``paths`` once and time it.

    Returns ``{"n_results", "n_pages", "n_figures", "seconds", "seconds_per_result"}``.
    """
    from biooc.report.site import build_site

    with tempfile.TemporaryDirectory(prefix="biooc-report-bench-") as tmp:
        target = Path(out_dir) if out_dir else Path(tmp) / "site"
        start = time.perf_counter()
        site = build_site(paths, target)
        seconds = time.perf_counter() - start
    return {
        "n_results": len(paths),
        "n_pages": len(site.pages),
        "n_figures": site.n_figures,
        "seconds": round(seconds, 3),
        "seconds_per_result": round(seconds / max(len(paths), 1), 3),
    }


def report_speed(n_results: int = 10) -> dict:
    """Wall time of ``biooc report`` for ``n_results`` results of the shipped scenarios (each
    solved, or simulated, at its own settings into a temporary directory first)."""
    import tempfile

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


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, default=None, help="keep the site in this directory")
    args = parser.parse_args(argv)
    print(json.dumps(bench_report(args.files, args.out)))


if __name__ == "__main__":
    main()
