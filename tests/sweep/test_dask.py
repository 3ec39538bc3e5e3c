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
