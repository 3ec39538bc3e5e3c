"""One BLAS and OpenMP thread per biooc process unless the user asks for more: imported by the
command line before numpy and CasADi load (the libraries read these variables once, when
they load). A single-start solve then runs the same floating-point operations as each worker
of ``--starts K`` or a sweep (:func:`biooc.sweep.tasks.init_worker`), so a result does not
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
    Ctrl-C left to the parent, which stops its pool."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
