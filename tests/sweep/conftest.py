"""Fixtures of the sweep tests: a small reach sweep run on local processes, and a real Dask
cluster (a ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1)."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
REACH = SCENARIOS / "reach.yaml"
NODES = 8
SEEDS = 3


def write_sweep(path: Path, payloads: list[float], name: str = "reach_small") -> Path:
    """A sweep of the reach at N = 8: the hand's payload (kg) times seeds 0..2."""
    path.write_text(
        f"biooc_sweep: 1\n"
        f"name: {name}\n"
        f"scenarios: [{REACH}]\n"
        f"nodes: {NODES}\n"
        f"parameters:\n"
        f"  model.bodies[hand].payload: {payloads}\n"
        f"seeds: {SEEDS}\n"
    )
    return path


@pytest.fixture(scope="session")
def local_sweep(tmp_path_factory):
    """The reach sweep with payloads 0 kg and -1 kg (invalid: three failing tasks) on two
    local worker processes."""
    from biooc.sweep.runner import run_sweep

    tmp = tmp_path_factory.mktemp("local_sweep")
    sweep = write_sweep(tmp / "sweep.yaml", [0.0, -1.0])
    return run_sweep(sweep, output=tmp / "out", workers=2, quiet=True)


@dataclass
class DaskCluster:
    address: str
    client: object
    processes: list[subprocess.Popen]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=15)


def start_dask(tmp: Path, n_workers: int) -> tuple[str, list[subprocess.Popen]]:
    """A ``dask scheduler`` and ``n_workers`` single-threaded workers (each with its nanny)
    from this venv, logging into ``tmp``; returns (address, processes), scheduler first.
    The caller stops them (:func:`_stop`)."""
    dask = Path(sys.executable).parent / "dask"
    address = f"tcp://127.0.0.1:{_free_port()}"
    processes: list[subprocess.Popen] = []

    def start(name: str, *args: str) -> None:
        log = (tmp / f"{name}.log").open("w")
        processes.append(
            subprocess.Popen(
                [str(dask), *args],
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=tmp,
                env={**os.environ, "PYTHONWARNINGS": "ignore"},
            )
        )
        log.close()

    start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":")[-1],
          "--no-dashboard")  # fmt: skip
    for k in range(n_workers):
        start(f"worker{k}", "worker", address, "--nthreads", "1", "--nworkers", "1",
              "--no-dashboard", "--local-directory", str(tmp / f"w{k}"))  # fmt: skip
    return address, processes


@pytest.fixture(scope="session")
def dask_cluster(tmp_path_factory):
    """A scheduler and two single-threaded workers (each with its nanny), from this venv;
    stopped (SIGTERM, then SIGKILL) at the end of the session whatever happens."""
    from dask.distributed import Client

    dask = Path(sys.executable).parent / "dask"
    tmp = tmp_path_factory.mktemp("dask")
    address = f"tcp://127.0.0.1:{_free_port()}"
    processes: list[subprocess.Popen] = []
    client = None

    def start(name: str, *args: str) -> None:
        log = (tmp / f"{name}.log").open("w")
        processes.append(
            subprocess.Popen(
                [str(dask), *args],
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=tmp,
                env={**os.environ, "PYTHONWARNINGS": "ignore"},
            )
        )
        log.close()

    try:
        start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":")[-1],
              "--no-dashboard")  # fmt: skip
        for k in range(2):
            start(f"worker{k}", "worker", address, "--nthreads", "1", "--nworkers", "1",
                  "--no-dashboard", "--local-directory", str(tmp / f"w{k}"))  # fmt: skip
        deadline = time.monotonic() + 60
        while client is None:
            try:
                client = Client(address, timeout=5, set_as_default=False)
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        client.wait_for_workers(2, timeout=90)
        yield DaskCluster(address=address, client=client, processes=processes)
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close()
        for proc in reversed(processes):
            _stop(proc)
