"""Where sweep tasks run: a local process pool (the default, nothing to set up) or an existing
Dask distributed cluster (``--scheduler tcp://HOST:PORT``).

Both yield ``(task, outcome)`` pairs as tasks finish. A worker that dies is retried: the
local pool is restarted (at most :data:`POOL_RESTARTS` times) and Dask's scheduler
reschedules the tasks of a lost worker itself (up to its ``allowed-failures``, 3 by default);
a task that still cannot run comes back as a failed outcome with the reason.
"""

from __future__ import annotations

import contextlib
import logging
import math
import multiprocessing
import os
import time
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from biooc._threads import init_worker, stop_pool
from biooc.sweep.spec import SweepError
from biooc.sweep.tasks import Task, TaskOutcome, run_task

__all__ = ["DaskExecutor", "LocalExecutor", "default_workers", "make_executor"]

POOL_RESTARTS = 3

DASK_TIMEOUT_S = 30.0
"""Seconds a sweep waits for a lost Dask scheduler to come back, or for a cluster without
workers to get one, before it ends (``BIOOC_DASK_TIMEOUT_S`` replaces it)."""

POLL_S = 1.0  # how often the cluster's health is looked at while tasks run


def default_workers() -> int:
    """The number of cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _failed(task: Task, message: str) -> TaskOutcome:
    return TaskOutcome(key=task.key, name=task.name, status="error", error=message)


class LocalExecutor:
    """A pool of ``workers`` processes on this machine (spawned, one BLAS thread each)."""

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and workers < 1:
            msg = f"--workers must be at least 1, got {workers}"
            raise SweepError(msg)
        self.workers = workers or default_workers()
        self.description = f"{self.workers} local worker{'s' * (self.workers > 1)}"
        self._pool: ProcessPoolExecutor | None = None

    @property
    def slots(self) -> int:
        """How many tasks run at the same time."""
        return self.workers

    def _new_pool(self, n_tasks: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=max(1, min(self.workers, n_tasks)),
            # spawn, not fork: forking a process that runs threads (rich, CasADi) is unsafe
            mp_context=multiprocessing.get_context("spawn"),
            initializer=init_worker,
        )

    def run(self, tasks: list[Task]) -> Iterator[tuple[Task, TaskOutcome]]:
        """Run the tasks, yielding each as it finishes (in completion order)."""
        todo = list(tasks)
        restarts = 0
        while todo:
            self._pool = self._new_pool(len(todo))
            futures = {self._pool.submit(run_task, t): t for t in todo}
            todo = []
            try:
                pending = set(futures)
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in done:
                        task = futures[fut]
                        try:
                            yield task, fut.result()
                        except BrokenProcessPool:
                            todo.append(task)
            except BaseException:  # Ctrl-C, or the consumer stopped: stop the running solves
                self.close()
                raise
            finally:
                if self._pool is not None:
                    # every future is done, the workers idle: wait for them, so that no pool
                    # thread is left to the interpreter's exit (a traceback on stderr there)
                    self._pool.shutdown(wait=True, cancel_futures=True)
                    self._pool = None
            if todo:
                restarts += 1
                if restarts > POOL_RESTARTS:
                    for task in todo:
                        msg = (
                            f"a worker process died {restarts} times (killed, or out of "
                            "memory); task not run"
                        )
                        yield task, _failed(task, msg)
                    return

    def close(self) -> None:
        """Stop the pool, terminating workers that are still solving."""
        if self._pool is not None:
            stop_pool(self._pool)
            self._pool = None


def dask_timeout_s() -> float:
    """How long a sweep waits for a lost Dask scheduler or for a worker before it gives up
    (s): :data:`DASK_TIMEOUT_S`, or the environment variable ``BIOOC_DASK_TIMEOUT_S``."""
    raw = os.environ.get("BIOOC_DASK_TIMEOUT_S", "")
    try:
        value = float(raw) if raw.strip() else DASK_TIMEOUT_S
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        msg = f"environment variable BIOOC_DASK_TIMEOUT_S={raw!r} must be a positive number of s"
        raise SweepError(msg)
    return value


class DaskExecutor:
    """Tasks submitted to a running Dask distributed scheduler through ``Client``.

    The workers must run the same biooc (and CasADi, Ipopt) as the client: results are
    then identical to a local run's. Result files come back to the client as bytes.

    When the scheduler cannot be reached, or has no worker, for :func:`dask_timeout_s`
    (default :data:`DASK_TIMEOUT_S`), the tasks that did not finish come back as failed
    outcomes ("not run") and :attr:`lost` says why; the sweep writes its summary and ends
    with that line (exit code 1).
    """

    def __init__(self, address: str, *, timeout_s: float = 20.0) -> None:
        try:
            from dask.distributed import Client
        except ImportError as exc:  # pragma: no cover - a dependency of biooc
            msg = f"--scheduler needs dask.distributed ({exc})"
            raise SweepError(msg) from exc
        self.timeout_s = dask_timeout_s()
        # distributed logs every failed reconnection with its traceback; the sweep says it
        # in one line instead
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        try:
            self.client = Client(address, timeout=timeout_s, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            msg = f"cannot connect to the Dask scheduler at {address}: {exc}"
            raise SweepError(" ".join(msg.split())) from None
        self.address = address
        self.description = f"Dask scheduler {address}"
        self.lost = ""
        self._slots = 1
        self._slots = self.slots

    @property
    def slots(self) -> int:
        """Threads of the cluster's workers (the last known number once it is lost)."""
        with contextlib.suppress(Exception):  # the client's cached view: no round trip
            workers = self.client.scheduler_info().get("workers", {}).values()
            self._slots = max(1, sum(int(w.get("nthreads", 1)) for w in workers))
        return self._slots

    def _trouble(self) -> str:
        """What is wrong with the cluster now, or ""."""
        if self.client.status != "running":
            return (
                f"lost the Dask scheduler at {self.address} (no connection for "
                f"{self.timeout_s:g} s)"
            )
        workers = self.client.scheduler_info().get("workers", {})
        if not workers:
            return (
                f"the Dask scheduler at {self.address} has had no worker for {self.timeout_s:g} s"
            )
        return ""

    def run(self, tasks: list[Task]) -> Iterator[tuple[Task, TaskOutcome]]:
        """Submit every task, yield each as it finishes; when the cluster is lost, yield the
        others as not run."""
        import uuid
        from concurrent.futures import CancelledError

        from dask.distributed import as_completed

        run_id = uuid.uuid4().hex[:8]
        futures = {
            self.client.submit(run_task, t, key=f"biooc-{t.name}-{run_id}", pure=False): t
            for t in tasks
        }
        ready = as_completed(list(futures), loop=self.client.loop)
        pending, orphaned = set(futures), []
        trouble_since = None
        checked = time.monotonic()
        try:
            while pending or orphaned:
                done = []
                with contextlib.suppress(Exception):  # the connection may be gone
                    if ready.has_ready():
                        done = ready.next_batch(block=False)
                if not done:
                    time.sleep(POLL_S / 10)
                for fut in done:
                    pending.discard(fut)
                    task = futures[fut]
                    try:
                        outcome = fut.result()
                    except CancelledError:  # the scheduler went away with it
                        orphaned.append(task)
                        continue
                    except Exception as exc:  # e.g. KilledWorker: its workers died too often
                        text = f"dask: {type(exc).__name__}: {exc}"
                        outcome = _failed(task, " ".join(text.split()))
                    with contextlib.suppress(Exception):
                        fut.release()
                    yield task, outcome
                if time.monotonic() - checked < POLL_S:
                    continue
                checked = time.monotonic()
                trouble = self._trouble()
                if not trouble:
                    trouble_since = None
                    if not (orphaned and not pending):
                        continue
                    trouble, trouble_since = "the Dask scheduler cancelled the tasks", -math.inf
                trouble_since = time.monotonic() if trouble_since is None else trouble_since
                if time.monotonic() - trouble_since >= self.timeout_s:
                    self.lost = trouble
                    for task in [*orphaned, *(futures[f] for f in pending)]:
                        yield task, _failed(task, f"not run: {trouble}")
                    return
        finally:
            for fut in futures:
                with contextlib.suppress(Exception):
                    if not fut.done():
                        fut.cancel()

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.client.close(timeout=5)


def make_executor(workers: int | None = None, scheduler: str | None = None):
    """A :class:`DaskExecutor` when ``scheduler`` is given, else a :class:`LocalExecutor`."""
    if scheduler:
        return DaskExecutor(scheduler)
    return LocalExecutor(workers)
