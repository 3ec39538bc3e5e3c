"""A sweep on local worker processes: one result per task, failures as rows, the best per
cell, the summary, resuming, and the ``biooc sweep`` command."""

from __future__ import annotations

import csv
import importlib.util
import shutil

import h5py
import numpy as np
import pytest

from biooc.sweep.runner import run_sweep
from biooc.sweep.tasks import outcome_from_file
from tests.cli.test_cli import assert_one_line_error, biooc_cli
from tests.sweep.conftest import SEEDS, write_sweep


def _rows(report):
    with (report.out_dir / "summary.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_failing_tasks_are_rows_and_the_others_complete(local_sweep):
    report = local_sweep
    assert len(report.tasks) == 2 * SEEDS
    good = [o for t, o in zip(report.tasks, report.outcomes, strict=True) if t.overrides[0][1] == 0]
    bad = [o for t, o in zip(report.tasks, report.outcomes, strict=True) if t.overrides[0][1] < 0]
    assert all(o.success and o.status == "Solve_Succeeded" for o in good)
    for o in bad:
        assert o.status == "error" and not o.success
        assert "model.bodies[2].payload: must be >= 0" in o.error
        assert "the sweep sets model.bodies[hand].payload = -1.0" in o.error
    rows = _rows(report)
    assert len(rows) == 2 * SEEDS
    for row in rows:
        failed = row["param:model.bodies[hand].payload"] == "-1.0"
        assert row["status"] == ("error" if failed else "Solve_Succeeded")
        assert (row["error"] != "") == failed
        assert (row["file"] == "") == failed
        if not failed:
            assert int(row["iterations"]) > 0 and float(row["wall_time_s"]) > 0
    assert report.n_failed == SEEDS and not report.all_succeeded


def test_one_result_per_task_storing_its_key(local_sweep):
    report = local_sweep
    for task, out in zip(report.tasks, report.outcomes, strict=True):
        path = report.out_dir / task.filename
        if not out.success:
            assert not path.exists()
            continue
        with h5py.File(path, "r") as f:
            assert f["sweep"].attrs["task_key"] == task.key
            assert f["sweep"].attrs["seed"] == task.seed
            assert f["solver"].attrs["objective"] == out.objective
            assert f["solver"].attrs["success"]
            assert f["scenario"].attrs["source"] == task.scenario_path
            guess = f["solver"].attrs["guess"]
            assert ("perturbed" in guess) == (task.seed != 0)
    # the seeds start from different guesses: the iterates differ
    objectives = [o.objective for o in report.outcomes if o.success]
    assert len(set(objectives)) > 1


def test_seed_zero_equals_a_plain_solve(local_sweep, tmp_path):
    """Solving in a worker process changes nothing: seed 0 is ``biooc solve``'s optimum."""
    from biooc.run.solve import run_solve

    task, out = next(
        (t, o) for t, o in zip(local_sweep.tasks, local_sweep.outcomes, strict=True)
        if t.seed == 0 and o.success
    )  # fmt: skip
    _, motion = run_solve(task.scenario_path, output=tmp_path / "r.h5", nodes=8, quiet=True)
    assert out.objective == pytest.approx(motion.result.objective, abs=1e-10)
    assert out.iterations == motion.result.iterations


def test_best_per_cell_is_the_lowest_objective(local_sweep):
    report = local_sweep
    assert len(report.best) == 1  # the failing cell has no best
    ((cell, i),) = report.best.items()
    ok = [o.objective for t, o in zip(report.tasks, report.outcomes, strict=True) if o.success]
    assert report.outcomes[i].objective == min(ok)
    with (
        h5py.File(report.best_files[cell], "r") as best,
        h5py.File(report.out_dir / report.tasks[i].filename, "r") as task_file,
    ):
        assert best["sweep"].attrs["task_key"] == report.tasks[i].key
        assert np.array_equal(best["q"][()], task_file["q"][()])
    assert [r["best"] for r in _rows(report)].count("True") == 1


def test_parquet_summary_when_pyarrow_is_importable(local_sweep):
    parquet = local_sweep.out_dir / "summary.parquet"
    has_pyarrow = importlib.util.find_spec("pyarrow") is not None
    assert parquet.exists() == has_pyarrow
    if has_pyarrow:
        import pyarrow.parquet as pq

        table = pq.read_table(parquet).to_pylist()
        assert [r["task"] for r in table] == [r["task"] for r in _rows(local_sweep)]
        assert [r["objective"] for r in table] == [o.objective for o in local_sweep.outcomes]


def test_rerun_skips_valid_results_and_redoes_broken_ones(local_sweep, tmp_path):
    out_dir = tmp_path / "out"
    shutil.copytree(local_sweep.out_dir, out_dir)
    tasks = local_sweep.tasks
    solved = [i for i, o in enumerate(local_sweep.outcomes) if o.success]
    # one result truncated (a crash while copying it by hand), one belonging to another task
    broken, foreign = solved[0], solved[1]
    path = out_dir / tasks[broken].filename
    path.write_bytes(path.read_bytes()[:1000])
    shutil.copyfile(out_dir / tasks[solved[2]].filename, out_dir / tasks[foreign].filename)
    assert outcome_from_file(tasks[broken], path) is None
    sweep = write_sweep(tmp_path / "sweep.yaml", [0.0, -1.0])
    report = run_sweep(sweep, output=out_dir, workers=2, quiet=True)
    resumed = {i for i, o in enumerate(report.outcomes) if o.resumed}
    assert resumed == set(solved) - {broken, foreign}
    for i in (broken, foreign):
        assert report.outcomes[i].objective == pytest.approx(
            local_sweep.outcomes[i].objective, abs=1e-10
        )
        with h5py.File(out_dir / tasks[i].filename, "r") as f:
            assert f["sweep"].attrs["task_key"] == tasks[i].key
    assert [r["resumed"] for r in _rows(report)].count("True") == len(solved) - 2


def test_cli_sweep_exit_codes_and_errors(local_sweep, tmp_path):
    out_dir = tmp_path / "out"
    shutil.copytree(local_sweep.out_dir, out_dir)
    sweep = write_sweep(tmp_path / "sweep.yaml", [0.0, -1.0])
    # every solve resumed; the failing tasks run again and fail again: exit code 1
    proc = biooc_cli("sweep", sweep, "-o", out_dir, "--workers", "1")
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"{SEEDS} of {2 * SEEDS} tasks have a valid result, skipped" in proc.stderr
    assert f"warning: {SEEDS} of {2 * SEEDS} tasks failed" in proc.stderr
    assert "must be >= 0" in proc.stderr
    # a bad sweep file: one located line, exit code 2
    bad = tmp_path / "bad.yaml"
    bad.write_text(sweep.read_text().replace("seeds:", "sedes:"))
    line = assert_one_line_error(biooc_cli("sweep", bad), 2)
    assert f"{bad}:7:1: sedes: unknown key 'sedes'" in line
    proc = biooc_cli("sweep", sweep, "--workers", "0")  # a usage error, as typer prints it
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "--workers" in proc.stderr and "must be at least 1, got 0" in proc.stderr


def test_unreachable_scheduler_is_a_one_line_error():
    from biooc.sweep.executors import DaskExecutor
    from biooc.sweep.spec import SweepError

    with pytest.raises(SweepError, match="cannot connect to the Dask scheduler at tcp://127"):
        DaskExecutor("tcp://127.0.0.1:9", timeout_s=1.0)


@pytest.mark.parametrize(
    ("signame", "code"),
    [("SIGINT", 130), ("SIGTERM", 143)],  # Ctrl-C to the group; a job manager's SIGTERM
)
def test_ctrl_c_stops_the_workers_and_writes_the_summary(tmp_path, signame, code):
    import os
    import signal
    import subprocess
    import sys

    import psutil

    sweep = write_sweep(tmp_path / "sweep.yaml", [0.0])
    out_dir = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "biooc", "sweep", str(sweep), "-o", str(out_dir), "--workers", "1"],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's Ctrl-C reaches it
    )
    try:
        lines = []
        for line in proc.stderr:  # wait for the first finished task
            lines.append(line)
            if "Solve_Succeeded" in line:
                break
        workers = psutil.Process(proc.pid).children(recursive=True)
        assert workers, "no worker process"
        if signame == "SIGINT":
            os.killpg(proc.pid, signal.SIGINT)
        else:  # to the sweep's own process only: it stops its workers
            proc.send_signal(signal.SIGTERM)
        rest = proc.stderr.read()
        assert proc.wait(timeout=60) == code, "".join(lines) + rest
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
        proc.stderr.close()
    assert "Traceback" not in rest
    assert "run again to resume" in rest
    _, alive = psutil.wait_procs(workers, timeout=10)
    assert not alive
    with (out_dir / "summary.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    statuses = [r["status"] for r in rows]
    assert len(rows) == SEEDS and statuses.count("Solve_Succeeded") >= 1
    assert "not run" in statuses
    for r in rows:
        if r["status"] == "Solve_Succeeded":
            with h5py.File(r["file"], "r") as f:
                assert f["solver"].attrs["success"]
