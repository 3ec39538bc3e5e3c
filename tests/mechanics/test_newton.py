"""The chunked Newton loop of the variational integrator against the plain Python loop:
the same trajectory, iterations, errors and residuals, Ctrl-C within a chunk, and its speed."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biooc.errors import SimulationError
from biooc.mechanics import newton
from biooc.mechanics.discrete import DiscreteMechanics
from biooc.mechanics.simulate import diagnose, simulate_variational
from biooc.scenario.build import build_simulation
from biooc.scenario.load import load_scenario
from biooc.transcription import cache_compile, cache_store

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def setup_of(name: str, variant: str | None = None, **overrides):
    return build_simulation(load_scenario(SCENARIOS / name, variant=variant).spec, **overrides)


def both(setup, **kw):
    """(chunked, python loop) trajectories of a setup, each with a fresh DiscreteMechanics."""
    args = (setup.chain, setup.q0, setup.nu0, setup.dt, setup.n_steps, setup.torque)
    chunked = simulate_variational(*args, dm=DiscreteMechanics(setup.chain), **kw)
    plain = simulate_variational(*args, dm=DiscreteMechanics(setup.chain), python_loop=True, **kw)
    return chunked, plain


def assert_same(chunked, plain):
    assert np.abs(chunked.q - plain.q).max() <= 1e-12
    assert np.abs(chunked.u - plain.u).max() <= 1e-12
    assert np.array_equal(chunked.newton_iterations, plain.newton_iterations)
    assert np.abs(chunked.p - plain.p).max() <= 1e-12 * np.abs(plain.p).max()
    assert np.abs(chunked.lam - plain.lam).max() <= 1e-12 * np.abs(plain.lam).max()


@pytest.mark.parametrize(
    ("name", "variant"),
    [("pendulum3.yaml", None), ("pyramids_cardan.yaml", "torque_independent")],
)
def test_chunks_give_the_trajectory_of_the_python_loop(name, variant):
    """500 steps of the chaotic pendulum, and the pyramids under torques (8 dof)."""
    setup = setup_of(name, variant)
    chunked, plain = both(setup)
    assert chunked.n_steps == setup.n_steps == 500
    assert_same(chunked, plain)
    diag = diagnose(setup.chain, chunked)
    scale = np.abs(diag.angular_momentum).max()
    print(
        f"\n{name}: max |q - q_python| {np.abs(chunked.q - plain.q).max():.1e}, max |g| "
        f"{diag.max_constraint_residual:.1e}, momentum residual rel. "
        f"{diag.max_momentum_residual / scale:.1e}"
    )
    assert diag.max_constraint_residual <= 1e-13
    assert diag.max_momentum_residual <= 1e-13 * scale


def test_steps_beyond_the_unrolled_iterations_are_handed_back(monkeypatch):
    """With 3 unrolled iterations the pyramids' steps needing 4 or 5 go to the Python loop;
    the result is the same and the progress reaches the last step."""
    monkeypatch.setattr(newton, "UNROLLED_ITERATIONS", 3)
    setup = setup_of("pyramids_cardan.yaml", duration=10.0)
    chunked, plain = both(setup)
    assert (chunked.newton_iterations > 3).sum() >= 10  # a mixture of both kinds of step
    assert_same(chunked, plain)


def test_progress_is_reported_after_every_chunk():
    setup = setup_of("pendulum3.yaml")
    done: list[int] = []
    simulate_variational(
        setup.chain, setup.q0, setup.nu0, setup.dt, setup.n_steps, setup.torque,
        progress=done.append,
    )  # fmt: skip
    assert done[0] == 1 and done[-1] == setup.n_steps
    assert np.all(np.diff(done) > 0)


@pytest.mark.parametrize("n_steps", [1, 2, 3, 17, 70])
def test_short_runs_and_chunk_tails(n_steps):
    """A first step only, one chunk step, and runs that end in smaller chunks."""
    setup = setup_of("pendulum3.yaml")
    args = (setup.chain, setup.q0, setup.nu0, setup.dt, n_steps, setup.torque)
    chunked = simulate_variational(*args)
    plain = simulate_variational(*args, python_loop=True)
    assert chunked.q.shape == (n_steps + 1, setup.chain.n_q)
    assert_same(chunked, plain)


def test_newton_failure_in_a_chunk_names_the_step_as_the_python_loop_does():
    """The pyramids need up to 5 iterations a step: with 4 allowed, a later step fails."""
    setup = setup_of("pyramids_cardan.yaml")
    messages = []
    for python_loop in (False, True):
        with pytest.raises(SimulationError, match=r"Newton did not converge at step") as err:
            simulate_variational(
                setup.chain, setup.q0, setup.nu0, setup.dt, setup.n_steps, setup.torque,
                max_iter=4, python_loop=python_loop,
            )  # fmt: skip
        messages.append(str(err.value))
    assert messages[0] == messages[1]
    assert "step 1 " not in messages[0]


class SigintError(Exception):
    pass


def test_sigint_stops_the_loop_within_a_second():
    """SIGINT while the chunks run (the CLI raises from its handler, as here) stops the
    simulation at the end of the current chunk."""
    setup = setup_of("pendulum3.yaml")
    sent: list[float] = []

    def send() -> None:
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(0.05, send)

    def progress(n: int) -> None:
        if n == 1:  # the loop has started: the signal arrives during a chunk
            timer.start()
        if sent and time.perf_counter() - sent[0] > 1.0:
            msg = f"still running 1 s after SIGINT, at step {n}; handler ran at {handled}"
            raise AssertionError(msg)

    handled: list[float] = []

    def handler(signum, frame):
        handled.append(time.perf_counter())
        raise SigintError

    previous = signal.signal(signal.SIGINT, handler)
    try:
        with pytest.raises(SigintError):
            simulate_variational(
                setup.chain, setup.q0, setup.nu0, setup.dt, 100_000, setup.torque,
                progress=progress,
            )  # fmt: skip
        latency = time.perf_counter() - sent[0]
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    print(f"\nstopped {latency * 1e3:.0f} ms after SIGINT")
    assert latency < 1.0


def steps_per_second(setup, repeats: int, compile=None) -> float:
    """The best of ``repeats`` runs with functions already built (as in a long session)."""
    dm = DiscreteMechanics(setup.chain)
    args = (setup.chain, setup.q0, setup.nu0, setup.dt, setup.n_steps, setup.torque)
    simulate_variational(*args, dm=dm, compile=compile)
    runs = (simulate_variational(*args, dm=dm, compile=compile) for _ in range(repeats))
    return max(setup.n_steps / r.wall_time_s for r in runs)


def test_throughput_is_well_above_the_python_loop():
    """A bound a loaded machine meets: the Python loop did 800 steps/s on this scenario."""
    rate = steps_per_second(setup_of("pendulum3.yaml"), repeats=3)
    print(f"\npendulum3: {rate:.0f} steps/s")
    assert rate >= 2500


@pytest.fixture
def cache_root(tmp_path, monkeypatch):
    monkeypatch.setenv("BIOOC_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("BIOOC_CACHE", "on")
    monkeypatch.setenv("BIOOC_COMPILE", "background")
    return tmp_path / "cache"


@pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")
def test_compiled_newton_steps_give_the_same_trajectory(cache_root):
    """``biooc simulate``'s compiled Newton step (compiled once into the cache, then loaded)
    gives pendulum3's trajectory, momenta and multipliers of the interpreted one exactly."""
    setup = setup_of("pendulum3.yaml")
    args = (setup.chain, setup.q0, setup.nu0, setup.dt, 60, setup.torque)
    plain = simulate_variational(*args, dm=DiscreteMechanics(setup.chain))
    compiled = simulate_variational(
        *args, dm=DiscreteMechanics(setup.chain), compile=cache_compile.compiled_function
    )
    assert len([e for e in cache_store.entries(cache_root) if e.compiled]) == 2  # start, trial
    again = simulate_variational(
        *args, dm=DiscreteMechanics(setup.chain), compile=cache_compile.compiled_function
    )
    for traj in (compiled, again):
        for field in ("q", "p", "lam", "u"):
            assert np.array_equal(getattr(traj, field), getattr(plain, field)), field


def test_compiled_function_falls_back_to_the_function(cache_root, monkeypatch):
    """Without a compiler ``compiled_function`` gives the function itself; with one, a
    compiled equal one, stored once (the damaged-entry checks are those of the derivative
    cache, ``tests/transcription/test_cache.py``)."""
    x = ca.SX.sym("x", 2)
    fn = ca.Function("toy_step", [x], [ca.sin(x) * x[0]])
    with monkeypatch.context() as m:
        m.setattr(cache_compile, "compiler", lambda: None)
        assert cache_compile.compiled_function(fn) is fn
    if cache_compile.compiler() is None:
        return
    x0 = [0.3, 2.0]
    compiled = cache_compile.compiled_function(fn)
    assert compiled is not fn and np.allclose(compiled(x0).full(), fn(x0).full(), rtol=1e-15)
    key = cache_compile.function_key(fn)
    assert (cache_root / key).is_dir() and (cache_root / f"{key}.compiled").is_dir()
    assert [e.name for e in cache_store.entries(cache_root)] == ["toy_step"]


@pytest.mark.slow
@pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")
def test_throughput_of_the_pendulum_reaches_ten_thousand_steps_per_second(cache_root):
    """The goal of issue 13 on an idle machine: 1e4 steps/s for pendulum3 (dt 1e-2), with
    the compiled Newton step ``biooc simulate`` uses."""
    rate = steps_per_second(
        setup_of("pendulum3.yaml"), repeats=5, compile=cache_compile.compiled_function
    )
    print(f"\npendulum3: {rate:.0f} steps/s")
    assert rate >= 1e4
