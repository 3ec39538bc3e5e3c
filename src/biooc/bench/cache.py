"""The compiled derivative cache and the construction cost: whole ``biooc solve`` commands
uncached, cold and warm (``--cache``), and construction, Ipopt per iteration and memory
against N (``--scaling``), each in a fresh process.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from biooc.bench import MUSCLE_SCENARIOS, SCENARIOS, TORQUE_SCENARIOS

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


def _stop_background_compiler(cache: Path) -> None:
    """Stop the background compiler a cold run left in ``cache`` (it is safe to stop at any
    moment) and wait until it is gone."""
    import os
    import signal

    pid = 0
    for _ in range(50):  # the detached compiler takes its lock a moment after it starts
        try:
            pid = int((cache / ".lock-compiler").read_text().strip() or "0")
        except (OSError, ValueError):
            pid = 0
        if pid:
            break
        time.sleep(0.1)
    if not pid:
        return
    try:
        os.kill(pid, signal.SIGTERM)
    except OSError:
        return
    for _ in range(300):
        try:
            os.kill(pid, 0)
        except OSError:
            return
        time.sleep(0.1)


def cache_table(names=CACHE_SCENARIOS, steps: dict | None = None) -> list[dict]:
    """Whole ``biooc solve`` commands per scenario, each in a fresh process: without the cache
    (everything built), cold as by default (an empty cache: built and solved uncompiled while
    the compiler starts in the background, which is then stopped), cold with
    ``BIOOC_COMPILE=wait`` (an empty cache: built, then compiled before the solve) and warm
    (the compiled cache filled by that run). Per run:
    the whole command; from the result file construction (the transcription, its derivatives
    and the Ipopt solver: in a warm run the cached start), compilation and Ipopt's wall time;
    the rest (imports, loading, the guess, checks, writing); iterations, objective and peak
    memory of the solve process and the processes it waited for (with ``wait``, the C
    compiler; not the background compiler)."""
    import os
    import sys
    import tempfile

    from biooc.results.read import read_result

    rows = []
    for name in names:
        with tempfile.TemporaryDirectory(prefix="biooc-cache-bench-") as tmp:
            out = Path(tmp) / "r.h5"
            scenario = str(SCENARIOS / f"{name}.yaml")
            # one start: a scenario's solver.starts would time K solves
            cmd = [sys.executable, "-m", "biooc", "solve", scenario, "-o", str(out)]
            cmd += ["--starts", "1"]
            if steps and name in steps:
                cmd += ["--nodes", str(steps[name])]
            runs = (
                ("uncached", "cache", {"BIOOC_CACHE": "off"}),
                ("cold_background", "background", {"BIOOC_COMPILE": "background"}),
                ("cold", "cache", {"BIOOC_COMPILE": "wait"}),
                ("warm", "cache", {"BIOOC_COMPILE": "wait"}),
            )
            for label, cache_name, extra in runs:
                cache = Path(tmp) / cache_name
                env = dict(os.environ, BIOOC_CACHE_DIR=str(cache), **extra)
                wall, mem, code = _timed_command(cmd, env)
                if label == "cold_background":
                    _stop_background_compiler(cache)  # not to share the cores with the next runs
                row = {"scenario": name, "run": label, "exit_code": code,
                       "whole_command_s": wall, "peak_memory_MB": mem}  # fmt: skip
                if out.is_file():
                    s = read_result(out, arrays=False).solver
                    row.update(status=s.status, iterations=s.iterations, objective=s.objective,
                               ipopt_s=s.wall_time_s,
                               construction_s=float(s.attrs["construction_time_s"]),
                               compilation_s=float(s.attrs["compilation_time_s"]))  # fmt: skip
                    # imports, loading, the guess, checks and writing
                    row["rest_s"] = wall - row["ipopt_s"] - row["construction_s"] - row[
                        "compilation_s"]  # fmt: skip
                    out.unlink()
                rows.append(row)
    return rows


_SCALING_CHILD = """
import json, resource, sys, time
import biooc._threads  # one BLAS/OpenMP thread, as biooc solve runs (before numpy loads)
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


def scaling_table(
    name: str = "reach", steps=(13, 26, 52, 104, 208), repeats: int = 3
) -> list[dict]:
    """Construction (transcription, derivative functions and the Ipopt solver, with the
    derivative cache off), Ipopt's time per iteration and peak memory against N, each N
    ``repeats`` times in a fresh process. The times are the least of the repeats: on this
    2-core VM one process's times vary by up to a third, and the least is the estimate least
    disturbed by the machine (the repeats' spread is kept, ``*_spread``)."""
    import os
    import subprocess
    import sys

    rows = []
    env = dict(os.environ, BIOOC_CACHE="off")
    for n in steps:
        runs = []
        for _ in range(repeats):
            proc = subprocess.run(
                [sys.executable, "-c", _SCALING_CHILD, str(SCENARIOS / f"{name}.yaml"), str(n)],
                capture_output=True, text=True, env=env, check=True,
            )  # fmt: skip
            runs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        row = {"scenario": name, "steps": n, "repeats": repeats, **runs[0]}
        for key in ("construction_s", "ipopt_s", "peak_memory_MB"):
            values = [r[key] for r in runs]
            row[key] = min(values) if key != "peak_memory_MB" else max(values)
            row[f"{key}_spread"] = [min(values), max(values)]
        # the same process on the same inputs: the same iterations (else the row says so)
        row["iterations_of_repeats"] = sorted({r["iterations"] for r in runs})
        row["ipopt_per_iteration_ms"] = 1e3 * row["ipopt_s"] / max(row["iterations"], 1)
        rows.append(row)
    return rows
