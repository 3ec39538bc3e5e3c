"""One BLAS and OpenMP thread per biooc process unless the user asks for more: imported by the
command line before numpy and CasADi load (the libraries read these variables once, when
they load). A single-start solve then runs the same floating-point operations as each worker
of ``--starts K`` or a sweep (:func:`init_worker`), so a result does not
depend on a machine's core count, and on 2 cores it is as fast or faster (the threads of
one KKT solve mostly wait for each other: 6.5 s of system time in reach's at N = 208 with
the default threads, 1.0 s with one, the same wall time)."""

from __future__ import annotations

import os

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

for _name in THREAD_VARIABLES:
    os.environ.setdefault(_name, "1")


def init_worker() -> None:
    """Set up a spawned worker process of biooc's local pools (sweeps, multi-starts, report
    pages): the thread variables above (this module's import, before numpy loads), and
    Ctrl-C left to the parent, which stops its pool (:func:`stop_pool`)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def stop_pool(pool) -> None:
    """Stop a ``ProcessPoolExecutor`` now: terminate the workers still running a task (the
    pool has no public way to; its processes are known) and cancel what has not started."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
