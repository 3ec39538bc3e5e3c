"""Sweeps on a real Dask cluster (scheduler and two workers on 127.0.0.1): the same
objectives as on local processes, and a worker killed mid-sweep does not lose a task."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from biooc.sweep.runner import run_sweep
from tests.sweep.conftest import SEEDS, write_sweep


def test_dask_sweep_equals_the_local_sweep(dask_cluster, local_sweep, tmp_path):
    sweep = write_sweep(tmp_path / "sweep.yaml", [0.0, -1.0])
    report = run_sweep(sweep, output=tmp_path / "out", scheduler=dask_cluster.address, quiet=True)
    assert [t.key for t in report.tasks] == [t.key for t in local_sweep.tasks]
    local_pids = {o.worker for o in local_sweep.outcomes if o.success}
    for mine, local in zip(report.outcomes, local_sweep.outcomes, strict=True):
        assert mine.status == local.status
        assert mine.error == local.error
        if local.success:
            assert mine.objective == pytest.approx(local.objective, abs=1e-10)
            assert mine.iterations == local.iterations
            assert mine.worker not in local_pids  # really solved elsewhere
    assert (tmp_path / "out" / "summary.csv").is_file()
    assert report.best_files and all(p.is_file() for p in report.best_files.values())


def test_a_worker_killed_mid_sweep_loses_no_task(dask_cluster, local_sweep, tmp_path):
    client = dask_cluster.client
    sweep = write_sweep(tmp_path / "sweep.yaml", [0.0], name="reach_kill")
    result: dict = {}

    def run() -> None:
        try:
            result["report"] = run_sweep(
                sweep, output=tmp_path / "out", scheduler=dask_cluster.address, quiet=True
            )
        except BaseException as exc:  # re-raised in the test's thread below
            result["error"] = exc

    pids = client.run(os.getpid)  # worker address -> worker process (not its nanny)
    thread = threading.Thread(target=run)
    thread.start()
    killed = None
    try:
        deadline = time.monotonic() + 60
        while killed is None and time.monotonic() < deadline and thread.is_alive():
            for address, keys in client.processing().items():
                running = [k for k in keys if str(k).startswith("biooc-")]
                if running:
                    os.kill(pids[address], signal.SIGKILL)
                    killed = (pids[address], running)
                    break
            time.sleep(0.02)
    finally:
        thread.join(timeout=180)
    assert not thread.is_alive()
    if "error" in result:
        raise result["error"]
    assert killed is not None, "no task was seen running"
    report = result["report"]
    assert len(report.outcomes) == SEEDS
    assert report.all_succeeded, [o.error for o in report.outcomes]
    by_key = {t.key: o for t, o in zip(local_sweep.tasks, local_sweep.outcomes, strict=True)}
    for task, out in zip(report.tasks, report.outcomes, strict=True):
        assert out.objective == pytest.approx(by_key[task.key].objective, abs=1e-10)
        assert (tmp_path / "out" / task.filename).is_file()
        # no result came from the killed worker: its task was run again elsewhere
        assert not out.worker.endswith(f":{killed[0]}")
    # the nanny replaced the killed worker
    client.wait_for_workers(2, timeout=60)


# ----------------------------------------------------------------------------- lost clusters
# (issue 15.6) a scheduler killed mid-sweep, or a cluster without workers, ends the sweep
# after BIOOC_DASK_TIMEOUT_S with one line (exit 1) and a summary of what finished


def _connected(address: str, n_workers: int, timeout: float = 120) -> None:
    from dask.distributed import Client

    deadline = time.monotonic() + timeout
    while True:
        try:
            with Client(address, timeout=5, set_as_default=False) as client:
                if n_workers:
                    client.wait_for_workers(n_workers, timeout=timeout)
                return
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)


def test_a_cluster_without_workers_ends_the_sweep_after_the_timeout(tmp_path, monkeypatch):
    from biooc.sweep.spec import ClusterLostError
    from tests.sweep.conftest import _stop, start_dask

    address, processes = start_dask(tmp_path, n_workers=0)
    try:
        _connected(address, 0)
        monkeypatch.setenv("BIOOC_DASK_TIMEOUT_S", "2")
        sweep = write_sweep(tmp_path / "sweep.yaml", [0.0], name="no_workers")
        start = time.monotonic()
        with pytest.raises(ClusterLostError) as info:
            run_sweep(sweep, output=tmp_path / "out", scheduler=address, quiet=True)
        assert time.monotonic() - start < 60
    finally:
        for proc in processes:
            _stop(proc)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"the Dask scheduler at {address} has had no worker for 2 s; ")
    assert f"0 of {SEEDS} tasks finished" in message
    summary = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert len(summary) == 1 + SEEDS
    assert all("not run: the Dask scheduler" in row for row in summary[1:])


def test_a_scheduler_killed_mid_sweep_ends_it_with_one_line_and_the_summary(tmp_path):
    import subprocess
    import sys

    from tests.sweep.conftest import _stop, start_dask

    address, processes = start_dask(tmp_path, n_workers=1)
    out = tmp_path / "out"
    try:
        _connected(address, 1)
        sweep = write_sweep(tmp_path / "sweep.yaml", [0.0], name="killed")
        proc = subprocess.Popen(
            [sys.executable, "-m", "biooc", "sweep", sweep, "-o", out, "--scheduler", address],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "BIOOC_DASK_TIMEOUT_S": "3"},
        )
        deadline = time.monotonic() + 300
        while not list((out / "tasks").glob("*.h5")) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.1)
        finished = sorted(p.name for p in (out / "tasks").glob("*.h5"))
        assert finished, "no task finished"
        processes[0].send_signal(signal.SIGKILL)  # the scheduler
        _, stderr = proc.communicate(timeout=120)
    finally:
        for p in processes:
            _stop(p)
    assert proc.returncode == 1, stderr
    assert "Traceback" not in stderr
    last = stderr.splitlines()[-1]
    assert last.startswith(f"error: lost the Dask scheduler at {address} (no connection for 3 s)")
    assert "lists the others as not run" in last
    rows = (out / "summary.csv").read_text().splitlines()[1:]
    assert len(rows) == SEEDS
    done = [r for r in rows if ",True," in r]
    assert len(done) >= len(finished)
    assert all("not run: lost the Dask scheduler" in r for r in rows if r not in done)
