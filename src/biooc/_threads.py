"""One BLAS and OpenMP thread per biooc process unless the user asks for more: imported by the
command line before numpy and CasADi load (the libraries read these variables once, when
they load). A single-start solve then runs the same floating-point operations as each worker
of ``--starts K`` or a sweep (:func:`init_worker`), so a result does not
depend on a machine's core count, and on 2 cores it is as fast or faster (the threads of
one KKT solve mostly wait for each other: 6.5 s of system time in reach's at N = 208 with
the default threads, 1.0 s with one, the same wall time).

It also keeps the memory that a process frees for its own reuse (:func:`keep_freed_memory`):
MUMPS allocates and frees its factor storage at every factorisation of Ipopt's KKT system,
and glibc serves blocks that large with fresh ``mmap`` pages, which the kernel must map and
zero each time."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

# glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
TRIM_THRESHOLD_BYTES = 256 * 1024 * 1024

for _name in THREAD_VARIABLES:
    os.environ.setdefault(_name, "1")


def keep_freed_memory() -> bool:
    """Serve every allocation from the heap and keep up to ``TRIM_THRESHOLD_BYTES`` of freed
    memory in it, with glibc's ``mallopt``; a no-op (False) on other C libraries.

    Reach at N = 104 / 208 (37 / 50 Ipopt iterations): 0.43 / 1.28 s of system time in the
    KKT solves before, 0.02 / 0.04 s after, and 10 % less wall time; the peak resident memory
    is the same (the heap only keeps what the process used anyway)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # musl and other C libraries have no mallopt
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    return bool(mallopt(_M_MMAP_MAX, 0)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))


keep_freed_memory()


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
