"""The cache of node-function derivatives: entries are verified (never trusted), filled safely
by several processes at once, left whole when a compiler is stopped, and a compiled solve
gives the optimum of the uncompiled one. A one-body pendulum keeps the C code small."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biooc.transcription import cache, cache_compile, cache_store

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _node_function() -> ca.Function:
    q_prev, q_next, h = ca.SX.sym("q_prev", 3), ca.SX.sym("q_next", 3), ca.SX.sym("dt")
    out = ca.vertcat(ca.sin(q_prev[0]) * q_next[1] / h, ca.sumsqr(q_next - q_prev) * q_prev[2])
    return ca.Function("toy_xxs", [q_prev, q_next, h], [out])


def _same(a: cache_store.NodeDerivatives, b: cache_store.NodeDerivatives) -> None:
    rng = np.random.default_rng(3)
    for role, f in a.functions().items():
        g = b.functions()[role]
        args = [rng.uniform(-1, 1, f.size_in(i)) for i in range(f.n_in())]
        for x, y in zip(f.call(args), g.call(args), strict=True):
            assert np.allclose(np.asarray(x), np.asarray(y), rtol=1e-13, atol=1e-14)
    assert a.jac_sparsity == b.jac_sparsity and a.hess_sparsity == b.hess_sparsity


def test_second_lookup_comes_from_the_cache_and_equals_the_build(root):
    fn = _node_function()
    built = cache.derivatives(fn, 2)
    assert built.source == "built"
    again = cache.derivatives(fn, 2)
    assert again.source == "cache"
    _same(built, again)
    assert [e.name for e in cache_store.entries(root)] == ["toy_xxs"]


def test_derivatives_too_large_to_be_worth_unpacking_are_not_stored(root, monkeypatch):
    """Above MAX_STORED_INSTRUCTIONS the derivatives are built every time, never stored."""
    monkeypatch.setattr(cache_store, "MAX_STORED_INSTRUCTIONS", 5)
    fn = _node_function()
    assert cache.derivatives(fn, 2).source == "built"
    assert cache.derivatives(fn, 2).source == "built"
    assert cache_store.entries(root) == []
    assert not [p for p in root.iterdir() if p.name.startswith(".tmp")]


def test_the_key_depends_on_the_function_and_the_parts():
    fn = _node_function()
    assert cache_store.entry_key(fn, 2) == cache_store.entry_key(_node_function(), 2)
    assert cache_store.entry_key(fn, 2) != cache_store.entry_key(fn, 1)
    other = ca.Function("toy_xxs", fn.sx_in(), [2 * fn.call(fn.sx_in())[0]])
    assert cache_store.entry_key(other, 2) != cache_store.entry_key(fn, 2)


@pytest.mark.parametrize("damage", ["truncate", "flip", "foreign", "meta"])
def test_a_damaged_or_foreign_entry_is_detected_and_rebuilt(root, damage):
    fn = _node_function()
    reference = cache.derivatives(fn, 2)
    key = cache_store.entry_key(fn, 2)
    payload, meta_file = root / key / "functions.casadi", root / key / "meta.json"
    if damage == "truncate":
        payload.write_text(payload.read_text()[: payload.stat().st_size // 2])
    elif damage == "flip":
        text = payload.read_text()
        i = len(text) // 2
        payload.write_text(text[:i] + ("A" if text[i] != "A" else "B") + text[i + 1 :])
    elif damage == "foreign":  # another structure's entry under this key
        other = ca.Function("toy_xxs", fn.sx_in(), [3 * fn.call(fn.sx_in())[0]])
        cache.derivatives(other, 2)
        other_dir = root / cache_store.entry_key(other, 2)
        (root / key / "functions.casadi").write_text((other_dir / "functions.casadi").read_text())
        meta = json.loads(meta_file.read_text())
        meta["sha256"] = json.loads((other_dir / "meta.json").read_text())["sha256"]
        meta["key"] = cache_store.entry_key(other, 2)
        meta_file.write_text(json.dumps(meta))
    else:
        meta_file.write_text("{not json")
    rebuilt = cache.derivatives(fn, 2)
    assert rebuilt.source == "built"  # never trusted: thrown away and built again
    _same(reference, rebuilt)
    assert cache.derivatives(fn, 2).source == "cache"  # and stored again, sound


_FILL = """
import sys
import casadi as ca
sys.path.insert(0, {tests!r})
from test_cache import _node_function
from biooc.transcription import cache
d = cache.derivatives(_node_function(), 2)
print(d.source)
"""


def test_two_processes_filling_the_cache_at_once_both_succeed(root):
    code = _FILL.format(tests=str(Path(__file__).parent))
    env = dict(os.environ)
    procs = [
        subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env)
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=120)[0].strip() for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    assert set(outs) <= {"built", "cache"}
    entries = cache_store.entries(root)
    assert len(entries) == 1
    assert cache.derivatives(_node_function(), 2).source == "cache"
    assert not [p for p in root.iterdir() if p.name.startswith(".")]  # no leftovers


@pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")
def test_compiled_entry_matches_and_is_used(root, monkeypatch):
    fn = _node_function()
    built = cache.derivatives(fn, 2)
    assert cache_compile.compile_entry(root, cache_store.entry_key(fn, 2))
    compiled = cache.derivatives(fn, 2)
    assert compiled.source == "compiled"
    _same(built, compiled)
    assert cache_store.entries(root)[0].compiled
    with monkeypatch.context() as m:  # a compiled entry loads without unpacking the SX
        m.setattr(cache_store.ca, "StringDeserializer", None)
        _same(built, cache.derivatives(fn, 2))
    assert cache_store.clear(root) == 1 and cache_store.entries(root) == []


@pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")
def test_a_damaged_library_is_discarded(root):
    fn = _node_function()
    cache.derivatives(fn, 2)
    key = cache_store.entry_key(fn, 2)
    assert cache_compile.compile_entry(root, key)
    lib = root / f"{key}.compiled" / "functions.so"
    lib.write_bytes(lib.read_bytes()[:1000])
    assert cache.derivatives(fn, 2).source == "cache"  # falls back, uncompiled
    assert not (root / f"{key}.compiled").exists()


def _start_slow_compiler(root: Path, tmp_path: Path, *args: str) -> subprocess.Popen:
    """``python -m biooc.transcription.cache ARGS`` with a C compiler that takes its time
    (it sleeps 30 s first), returned once the compiler's temporary directory is there, so
    that a signal sent next arrives while it runs."""
    slow = tmp_path / "slowcc"
    slow.write_text(f'#!/bin/sh\nsleep 30\nexec {cache_compile.compiler()} "$@"\n')
    slow.chmod(0o755)
    env = dict(os.environ, CC=str(slow))
    proc = subprocess.Popen([sys.executable, "-m", "biooc.transcription.cache", *args], env=env)
    deadline = time.monotonic() + 60
    while not any(p.name.startswith(".tmp-") for p in root.iterdir()):
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.05)
    time.sleep(0.5)
    return proc


@pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")
def test_ctrl_c_during_compilation_leaves_no_partial_entry(root, tmp_path):
    fn = _node_function()
    cache.derivatives(fn, 2)
    key = cache_store.entry_key(fn, 2)
    proc = _start_slow_compiler(root, tmp_path, "compile", key)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 1
    assert not (root / f"{key}.compiled").exists()
    assert not [p for p in root.iterdir() if p.name.startswith(".")]
    assert cache.derivatives(fn, 2).source == "cache"


def _pendulum_swing():
    """A rod on a revolute pivot, swung by 1 rad rest to rest in 0.6 s at minimal effort."""
    from biooc.mechanics.bodies import RigidBody
    from biooc.mechanics.chain import Chain
    from biooc.mechanics.joints import RevoluteJoint
    from biooc.transcription.problem import Criterion, OptimalControlProblem, PointTarget

    rod = RigidBody("rod", 1.2, (0.016, 0.016, 0.0005))
    pivot = RevoluteJoint("pivot", None, "rod", [0.0, 0.0, 0.0], [0.0, 0.0, 0.2],
                          formulation="relative", axis=[1.0, 0.0, 0.0])  # fmt: skip
    chain = Chain([rod], [pivot], gravity=np.array([0.0, 0.0, -9.81]))
    th = ca.SX.sym("th", 1)
    conf = ca.Function("conf", [th], [chain.configuration(th)])
    q_end = np.asarray(conf(1.0)).ravel()
    tip = np.array([0.0, 0.0, -0.2])
    target = q_end[0:3] + tip[2] * q_end[9:12]
    problem = OptimalControlProblem(
        chain=chain, n_steps=12, q_init=np.asarray(conf(0.0)).ravel(), dt=0.05,
        actuated={"pivot": np.inf}, criteria=[Criterion("effort")],
        final_points=[PointTarget("rod", tip, target)],
    )  # fmt: skip
    return problem


@pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")
def test_compiled_and_uncompiled_solves_give_the_same_optimum(root, monkeypatch):
    from biooc.solve.ipopt import solve_nlp
    from biooc.transcription.dmocc import transcribe
    from biooc.transcription.guess import interpolation_guess

    runs = []
    for mode in ("off", "wait"):
        monkeypatch.setenv("BIOOC_COMPILE", mode)
        problem = _pendulum_swing()
        tr = transcribe(problem)
        x0 = interpolation_guess(problem, tr.layout, np.zeros(1), np.ones(1), problem.dt)
        result = solve_nlp(tr, x0)
        sources = {d.source for d in tr.nlp.derivative_sources.values()}
        runs.append((result, sources))
    (plain, s_plain), (compiled, s_compiled) = runs
    assert s_plain == {"built"} and s_compiled == {"compiled"}
    assert plain.success and compiled.success
    assert compiled.objective == pytest.approx(plain.objective, rel=1e-8)
    assert compiled.iterations <= plain.iterations + 2
    assert np.abs(compiled.x - plain.x).max() < 1e-6 * max(1.0, np.abs(plain.x).max())


@pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")
def test_background_compiler_fills_the_cache_and_exits(root, monkeypatch):
    monkeypatch.setenv("BIOOC_COMPILE", "background")
    fn = _node_function()
    assert cache.derivatives(fn, 2).source == "built"  # this process does not wait
    key = cache_store.entry_key(fn, 2)
    deadline = time.monotonic() + 120
    while not (root / f"{key}.compiled").is_dir() or (root / ".lock-compiler").exists():
        assert time.monotonic() < deadline, sorted(p.name for p in root.iterdir())
        time.sleep(0.1)
    assert cache.derivatives(fn, 2).source == "compiled"
    assert not [p for p in root.iterdir() if p.name.startswith(".")]


def test_the_cache_keeps_to_its_size_limit_dropping_the_least_recently_used(root, monkeypatch):
    base = _node_function()
    ins = base.sx_in()
    fns = [ca.Function("toy_xxs", ins, [k * base.call(ins)[0]]) for k in (2.0, 3.0, 4.0)]
    for fn in fns:
        cache.derivatives(fn, 2)
        time.sleep(0.02)
    sizes = [e.size_bytes for e in cache_store.entries(root)]
    cache.derivatives(fns[0], 2)  # used again: the most recent now
    monkeypatch.setenv("BIOOC_CACHE_MAX_GB", str((sum(sizes) - 1) / (1 << 30)))
    assert cache_store.evict(root) == 1
    kept = {e.key for e in cache_store.entries(root)}
    assert cache_store.entry_key(fns[1], 2) not in kept  # the least recently used went
    assert {cache_store.entry_key(fns[0], 2), cache_store.entry_key(fns[2], 2)} == kept


@pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")
def test_a_refused_entry_is_remembered_and_not_tried_again(root, monkeypatch):
    """An entry the compiler refuses (here: too large) is remembered in ``wait`` mode too,
    so that later commands do not generate its C again (throw's DEL, above the limit, cost
    every warm command 1.2 s)."""
    monkeypatch.setenv("BIOOC_COMPILE", "wait")
    monkeypatch.setattr(cache_compile, "MAX_SOURCE_BYTES", 10)
    monkeypatch.setattr(cache_compile, "MAX_SPLIT_BYTES", 0)
    fn = _node_function()
    assert cache.derivatives(fn, 2).source == "built"
    key = cache_store.entry_key(fn, 2)
    assert (root / f".failed-{key}").exists()

    def generate(*args, **kwargs):
        raise AssertionError("C generated again for a refused entry")

    monkeypatch.setattr(cache_compile, "_compile_library", generate)
    assert cache.derivatives(fn, 2).source == "cache"
    assert cache_compile.compile_all(root) == 0


@pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")
def test_a_background_compiler_stopped_mid_entry_leaves_no_verdict(root, tmp_path):
    """SIGTERM while the background compiler compiles: no partial entry and no failure
    remembered (it used to mark the entry failed, so that it was never compiled), and the
    next compiler compiles it."""
    fn = _node_function()
    cache.derivatives(fn, 2)
    key = cache_store.entry_key(fn, 2)
    proc = _start_slow_compiler(root, tmp_path, "compile-all")
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 0
    assert not [p.name for p in root.iterdir() if p.name.startswith(".")]
    assert not (root / f"{key}.compiled").exists()
    assert cache_compile.compile_all(root) == 1
    assert cache.derivatives(fn, 2).source == "compiled"


@pytest.mark.parametrize("damage", ["payload", "truncated", "unchecked"])
def test_a_kept_value_is_computed_once_and_a_damaged_one_computed_again(root, damage):
    """cached_value (the screening's verdict): the second call reads the entry; a payload that
    does not match its hash, a truncated one or a value its check refuses is recomputed."""
    fn = _node_function()
    calls = []

    def compute():
        calls.append(1)
        return [[True, False, True]]

    def check(v):
        return isinstance(v, list) and len(v) == 1 and v[0] in ([True, False, True],)

    assert cache_store.cached_value(fn, "range 1", compute, check) == [[True, False, True]]
    assert cache_store.cached_value(fn, "range 1", compute, check) == [[True, False, True]]
    assert len(calls) == 1
    cache_store.cached_value(fn, "range 2", compute, check)  # another range: its own entry
    assert len(calls) == 2
    (entry,) = [e for e in root.iterdir() if (e / "value.json").is_file()][:1]
    payload = entry / "value.json"
    if damage == "payload":
        payload.write_text(json.dumps([[False, False, False]]))
    elif damage == "truncated":
        payload.write_text(payload.read_text()[:5])
    else:  # a well-formed entry whose value the caller's check refuses
        meta = json.loads((entry / "meta.json").read_text())
        payload.write_text(json.dumps([[1, 2, 3]]))
        meta["sha256"] = cache_store._sha256(payload)
        (entry / "meta.json").write_text(json.dumps(meta))
    before = len(calls)
    for extra in ("range 1", "range 2"):
        assert cache_store.cached_value(fn, extra, compute, check) == [[True, False, True]]
    assert len(calls) == before + 1


@pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")
def test_an_ignored_sigint_is_left_ignored_while_an_entry_compiles(root, monkeypatch):
    """A background job starts with SIGINT ignored: compiling an entry must not take it up
    (a Ctrl-C meant for the foreground would stop it); SIGINT is ignored again after, and
    a handled SIGTERM is handled by the compilation and given back."""
    fn = _node_function()
    cache.derivatives(fn, 2)  # serialised (BIOOC_COMPILE off)
    seen = {}

    def record(*args, **kwargs):
        seen["int"], seen["term"] = (
            signal.getsignal(signal.SIGINT),
            signal.getsignal(signal.SIGTERM),
        )
        return None  # as a refused compile

    monkeypatch.setattr(cache_compile, "_compile_library", record)
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        assert not cache_compile.compile_entry(root, cache_store.entry_key(fn, 2))
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)
    assert seen["int"] == signal.SIG_IGN
    assert seen["term"] not in (signal.SIG_IGN, signal.SIG_DFL)  # the compilation's handler
