"""Interrupts: SIGINT (Ctrl-C) and SIGTERM stop every ``biooc`` command within about a
second, with exit code 130 (SIGINT) or 143 (SIGTERM) and nothing half-written.

Python runs a signal handler only between bytecodes of the main thread, so a handler alone
misses two cases: a long call into CasADi's C++ (building or compiling a large function),
and an exception raised by the handler inside SWIG's argument conversion, which swallows it.
:func:`install` therefore also lets the C-level handler write the signal's number to a pipe
(``signal.set_wakeup_fd``) that a watchdog thread reads. Unless the interrupt is taken in
hand within :data:`GRACE_S` (:func:`acknowledge`: the sweep writes its summary, ``solve``
its partial result) the watchdog ends the process itself, first waiting for any atomic
write in progress (:func:`protect`) so that no file is left half-written. Nothing else can
be half-written: every file is written atomically (:mod:`biooc.results.atomic`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time

from biooc.errors import InterruptError

__all__ = [
    "GRACE_S",
    "acknowledge",
    "deferred",
    "deferring",
    "exit_code",
    "install",
    "last_signal",
    "protect",
    "raise_if_requested",
]

GRACE_S = 0.8
"""Seconds the main thread has to take an interrupt in hand before the watchdog exits."""

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State:
    def __init__(self) -> None:
        self.signum: int | None = None
        self.at = 0.0
        self.acknowledged = False
        self.protected = 0
        self.deferring = 0
        self.lock = threading.Lock()


_state = _State()


def signal_name(signum: int) -> str:
    return signal.Signals(signum).name


def exit_code(signum: int | None = None) -> int:
    """128 + the signal number: 130 for SIGINT, 143 for SIGTERM (130 when none arrived)."""
    signum = signum if signum is not None else _state.signum
    return 128 + (signum or signal.SIGINT)


def last_signal() -> int | None:
    """The number of the last SIGINT or SIGTERM this process received, or None."""
    return _state.signum


def note(signum: int) -> None:
    """Record that ``signum`` arrived (handlers other than this module's call it too)."""
    with _state.lock:
        if _state.signum is None or _state.acknowledged:
            _state.at = time.monotonic()
        _state.signum = signum
        _state.acknowledged = False


def acknowledge() -> None:
    """The main thread has the interrupt in hand (it is stopping, writing what it keeps):
    the watchdog leaves it the time it needs."""
    with _state.lock:
        _state.acknowledged = True


def raise_if_requested() -> None:
    """Raise :class:`InterruptError` when an interrupt arrived and was not taken in hand
    (a checkpoint for loops whose handler exception may have been swallowed)."""
    if _state.signum is not None and not _state.acknowledged:
        raise InterruptError(f"interrupted ({signal_name(_state.signum)})")


@contextlib.contextmanager
def protect():
    """While the block runs (an atomic write), the watchdog does not end the process."""
    with _state.lock:
        _state.protected += 1
    try:
        yield
    finally:
        with _state.lock:
            _state.protected -= 1


@contextlib.contextmanager
def deferred():
    """Within the block (a short solve by a library that catches what its callbacks raise:
    casadi's Ipopt turns an exception raised in its evaluations into a warning on stderr and
    a failed status), the handlers only note SIGINT and SIGTERM; at the block's end a noted
    interrupt is raised as :class:`InterruptError`. The watchdog still ends the process if
    the block outlasts :data:`GRACE_S`."""
    with _state.lock:
        _state.deferring += 1
    try:
        yield
    finally:
        with _state.lock:
            _state.deferring -= 1
    raise_if_requested()


def deferring() -> bool:
    """Whether a :func:`deferred` block is running (a handler then only notes the signal)."""
    return _state.deferring > 0


def _handler(signum, frame) -> None:
    note(signum)
    if deferring():
        return
    raise InterruptError(f"interrupted ({signal_name(signum)})")


def _watchdog(fd: int) -> None:
    while True:
        try:
            data = os.read(fd, 64)
        except InterruptedError:
            continue
        except OSError:
            return
        if not data:
            return
        signum = data[-1]
        if signum not in SIGNALS:
            continue
        note(signum)  # the Python handler may not run (a long C++ call) or be swallowed
        while True:
            time.sleep(0.05)
            with _state.lock:
                if _state.acknowledged:
                    break
                late = time.monotonic() - _state.at > GRACE_S
                if late and not _state.protected:
                    name = signal_name(_state.signum or signum)
                    code = exit_code(_state.signum or signum)
                    try:
                        os.write(2, f"error: interrupted ({name})\n".encode())
                    finally:
                        os._exit(code)


_installed = False


def install() -> None:
    """Handle SIGINT and SIGTERM in this process (the main thread of the ``biooc``
    command): raise :class:`InterruptError` where Python can, and let the watchdog end the
    process where it cannot."""
    global _installed
    if _installed or threading.current_thread() is not threading.main_thread():
        return
    for signum in SIGNALS:
        signal.signal(signum, _handler)
    r, w = os.pipe()
    os.set_blocking(w, False)
    signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    threading.Thread(target=_watchdog, args=(r,), name="biooc-interrupts", daemon=True).start()
    _installed = True
