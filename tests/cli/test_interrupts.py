"""SIGINT and SIGTERM stop every command within a second (issue 15.5), with exit code 130
or 143 and nothing half-written: early in ``simulate`` (while CasADi builds the Newton
chunks, where SWIG swallowed the handler's exception), in the middle of the loop, inside a
long C call (the watchdog of :mod:`biooc.interrupts`), but never inside an atomic write."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tests.cli.test_cli import PENDULUM, assert_one_line_error, leftovers

LIMIT_S = 1.5  # the documented second, plus the test's own scheduling on a loaded machine


def _start(*args: str | Path, code: str | None = None) -> subprocess.Popen:
    cmd = [sys.executable, "-c", code] if code else [sys.executable, "-m", "biooc", *args]
    return subprocess.Popen(
        [*cmd, *map(str, args)] if code else cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _signal_and_time(proc: subprocess.Popen, sig: int) -> tuple[float, str, str]:
    """Send ``sig``; returns (seconds until the process ended, stdout, stderr)."""
    start = time.monotonic()
    proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return time.monotonic() - start, out, err


def _wait_for(proc: subprocess.Popen, library: str, timeout: float = 60) -> None:
    maps = Path(f"/proc/{proc.pid}/maps")
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        if library in maps.read_text():
            return
        time.sleep(0.02)
    pytest.fail(f"{library} was never loaded")


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("after_s", [0.0, 0.3, 1.5])
def test_simulate_stops_within_a_second_at_any_time(tmp_path, sig, code, after_s):
    """``after_s`` after CasADi is loaded: while the chain and the Newton chunks are built
    (a SIGINT there was lost before), and during the stepping loop."""
    out = tmp_path / "p.h5"
    proc = _start("simulate", PENDULUM, "--dt", "1e-4", "--duration", "4", "-o", out)
    _wait_for(proc, "casadi")
    time.sleep(after_s)
    elapsed, _, stderr = _signal_and_time(proc, sig)
    line = assert_one_line_error(proc, code, stderr)
    assert elapsed < LIMIT_S, elapsed
    assert line.startswith("error: interrupted")
    assert not out.exists()
    assert leftovers(tmp_path) == []


WATCHDOG = textwrap.dedent(
    """
    import os, sys, time
    import casadi as ca
    import numpy as np
    from biooc import interrupts
    x = ca.SX.sym("x", 60)
    e = x
    for _ in range(6):
        e = ca.sin(ca.mtimes(ca.DM(np.random.default_rng(0).random((60, 60))), e)) + e
    interrupts.install()
    print("ready", flush=True)
    if sys.argv[1] == "c_call":  # one long CasADi call (several s) that Python cannot interrupt
        try:
            ca.hessian(ca.sumsqr(e), x)
        except Exception:
            pass
        print("the call ended", flush=True)
    elif sys.argv[1] == "swallowed":  # SWIG swallows the handler's exception
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            try:
                time.sleep(0.01)
            except Exception:
                pass
    else:  # an atomic write in progress (a temporary file) is waited for
        tmp = sys.argv[2]
        try:
            with interrupts.protect():
                open(tmp, "w").close()
                try:
                    ca.hessian(ca.sumsqr(e), x)  # the slow write
                finally:
                    os.unlink(tmp)
        except Exception:
            sys.exit(interrupts.exit_code())
    print("not stopped", flush=True)
    """
)


@pytest.mark.parametrize("case", ["c_call", "swallowed"])
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_the_watchdog_ends_what_python_cannot_interrupt(case, sig, code):
    proc = _start(case, code=WATCHDOG)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.3)  # inside the call
    elapsed, out, err = _signal_and_time(proc, sig)
    assert proc.returncode == code, err
    assert elapsed < LIMIT_S
    assert "not stopped" not in out
    assert "the call ended" not in out
    assert err.strip() == f"error: interrupted ({signal.Signals(sig).name})"


def test_the_watchdog_waits_for_an_atomic_write(tmp_path):
    """A signal during a protected write: the watchdog does not end the process while the
    temporary file exists; the write's own cleanup runs, then the process exits with 143."""
    tmp = tmp_path / ".r.h5.tmp"
    proc = _start("protected", tmp, code=WATCHDOG)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.3)
    _, out, err = _signal_and_time(proc, signal.SIGTERM)
    assert proc.returncode == 143, err
    assert not tmp.exists()  # not cut short at the watchdog's grace time
    assert "not stopped" not in out


def test_install_is_only_for_the_main_thread():
    import threading

    from biooc import interrupts

    before = signal.getsignal(signal.SIGTERM)
    t = threading.Thread(target=interrupts.install)
    t.start()
    t.join()
    assert signal.getsignal(signal.SIGTERM) is before
    assert not interrupts._installed


def test_an_error_after_a_swallowed_interrupt_is_the_interrupt(monkeypatch, capsys):
    """A SIGINT whose exception a library swallowed (casadi while it imports, in a run of
    test_simulate_stops_within_a_second_at_any_time) leaves that library half-initialised;
    the error that follows (here an AttributeError) ends the command as interrupted."""
    from biooc import cli, interrupts

    def app(**kw):
        interrupts.note(signal.SIGINT)
        raise AttributeError("module 'casadi' has no attribute 'inf'")

    monkeypatch.setattr(interrupts, "install", lambda: None)
    monkeypatch.setattr(cli, "app", app)
    monkeypatch.setattr(interrupts, "_state", interrupts._State())
    with pytest.raises(SystemExit) as exited:
        cli.main()
    assert exited.value.code == 130
    assert capsys.readouterr().err.strip() == "error: interrupted (SIGINT)"


def test_a_command_error_after_a_caught_interrupt_is_the_interrupt(monkeypatch, capsys):
    """A SIGINT during the guess's inverse kinematics, which casadi's Ipopt catches and turns
    into NonIpopt_Exception_Thrown (a run of test_sigint_before_ipopt_starts_stops_at_once
    under Prescott), fails the command with a GuessError: it ends as interrupted, 130."""
    import typer

    from biooc import cli, interrupts
    from biooc.errors import GuessError

    monkeypatch.setattr(interrupts, "_state", interrupts._State())
    interrupts.note(signal.SIGINT)
    with pytest.raises(typer.Exit) as exited:
        cli._fail(GuessError("inverse kinematics of the target failed: NonIpopt_Exception_Thrown"))
    assert exited.value.exit_code == 130
    assert capsys.readouterr().err.strip() == "error: interrupted (SIGINT)"


KICKED_IPOPT = textwrap.dedent(
    """
    import os, signal, sys
    import casadi as ca
    import numpy as np
    from biooc import interrupts
    from biooc.errors import InterruptError
    from biooc.solve.ipopt import stop_on_interrupt

    class Kick(ca.Callback):  # an objective that sends SIGINT at its first evaluation
        def __init__(self):
            ca.Callback.__init__(self)
            self.sent = False
            self.construct("kick", {"enable_fd": True})  # a test's objective, not the model's
        def get_n_in(self): return 1
        def get_n_out(self): return 1
        def get_sparsity_in(self, i): return ca.Sparsity.dense(2, 1)
        def get_sparsity_out(self, i): return ca.Sparsity.dense(1, 1)
        def eval(self, arg):
            if not self.sent:
                self.sent = True
                os.kill(os.getpid(), signal.SIGINT)
            return [ca.sumsqr(arg[0] - 1)]

    kick, x = Kick(), ca.MX.sym("x", 2)
    opts = {"print_time": False,
            "ipopt": {"print_level": 0, "sb": "yes", "hessian_approximation": "limited-memory"}}
    solver = ca.nlpsol("s", "ipopt", {"x": x, "f": kick(x)}, opts)
    with stop_on_interrupt():
        try:
            if sys.argv[1] == "deferred":
                with interrupts.deferred():
                    solver(x0=np.zeros(2))
            else:
                solver(x0=np.zeros(2))
            print("not raised", solver.stats()["return_status"], flush=True)
        except InterruptError as exc:
            print("raised", exc, flush=True)
    """
)


def test_an_interrupt_inside_a_deferred_ipopt_solve_is_raised_after_it():
    """SIGINT inside casadi's Ipopt (the guess's inverse kinematics, outside the main solve):
    raised inside an evaluation, casadi prints its warning on stderr and Ipopt goes on (a
    run of test_sigint_before_ipopt_starts_stops_at_once under two suites at once printed
    it); in :func:`biooc.interrupts.deferred` the handler only notes it, and the block's end
    raises it, with nothing on stderr."""
    plain = subprocess.run(
        [sys.executable, "-c", KICKED_IPOPT, "plain"], capture_output=True, text=True, timeout=60
    )
    assert "WARNING" in plain.stderr  # the failure the deferral prevents
    assert plain.stdout.startswith("not raised")  # and the interrupt is lost
    deferred = subprocess.run(
        [sys.executable, "-c", KICKED_IPOPT, "deferred"], capture_output=True, text=True, timeout=60
    )
    assert deferred.returncode == 0, deferred.stderr
    assert deferred.stdout.strip() == "raised interrupted (SIGINT)"
    assert deferred.stderr == ""


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_while_solve_waits_for_the_compiler_stops_the_command(tmp_path, sig, code):
    """With ``BIOOC_COMPILE=wait`` the compilers run in process groups of their own, so the
    signal reaches biooc only: the compiler stops them, cleans up, leaves no verdict, and
    raises the signal again for the command, which stops as anywhere else (it used to
    solve on, uncompiled)."""
    import os

    from biooc.transcription import cache_compile

    if cache_compile.compiler() is None:
        pytest.skip("needs a C compiler")
    slow = tmp_path / "slowcc"
    slow.write_text(f'#!/bin/sh\nsleep 60\nexec {cache_compile.compiler()} "$@"\n')
    slow.chmod(0o755)
    root, out = tmp_path / "cache", tmp_path / "reach.h5"
    env = dict(os.environ, CC=str(slow), BIOOC_COMPILE="wait", BIOOC_CACHE_DIR=str(root))
    scenario = Path(__file__).resolve().parents[2] / "scenarios" / "reach.yaml"
    proc = subprocess.Popen(
        [sys.executable, "-m", "biooc", "solve", str(scenario), "-o", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    # the compiler's temporary directory (".tmp-KEY-c-"), not the store's
    while not root.is_dir() or not any("-c-" in p.name for p in root.iterdir()):
        assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    time.sleep(0.5)  # the compiler runs
    took, _, err = _signal_and_time(proc, sig)
    assert took < LIMIT_S, err
    assert_one_line_error(proc, code, err)
    assert not out.exists() and not leftovers(tmp_path)
    assert not [p.name for p in root.iterdir() if p.name.startswith(".")]  # no verdict, no temp
