"""Splitting generated C into chunk functions (biooc.transcription.cache_split): the split
source compiles to the same function, and what the splitter does not know stays as it is."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biooc.transcription import cache, cache_compile, cache_split, cache_store
from tests.transcription.test_cache import _same

needs_cc = pytest.mark.skipif(cache_compile.compiler() is None, reason="needs a C compiler")


def _long_function(n: int = 400) -> ca.Function:
    """An SX function of a few thousand statements whose variables live across many lines
    (CasADi reuses its locals), with two outputs written all along the body; contractive in
    its recursion, so that round-off does not grow along it."""
    x, y = ca.SX.sym("x", 7), ca.SX.sym("y", 3)
    keep, a, b = [], x[0], y[0]
    for k in range(n):
        a = (
            ca.sin(0.3 * a * x[k % 7] + b) + ca.sqrt(1 + y[k % 3] ** 2) * keep[k // 2]
            if keep
            else ca.cos(a + b)
        )
        b = b * 0.5 + ca.tanh(a - x[(3 * k) % 7])
        keep.append(a)
    outs = [ca.vertcat(*keep[::7]), ca.vertcat(a * b, *keep[1::11])]
    return ca.Function("long_xs", [x, y], outs)


def _generate(tmp_path, functions) -> str:
    cg = ca.CodeGenerator("functions.c", {"with_header": False})
    for f in functions:
        cg.add(f)
    cg.generate(str(tmp_path) + "/")
    return (tmp_path / "functions.c").read_text()


def _compile(tmp_path, text: str, name: str) -> str:
    src, lib = tmp_path / f"{name}.c", tmp_path / f"{name}.so"
    src.write_text(text)
    cc = cache_compile.compiler()
    subprocess.run([cc, "-Og", "-shared", "-fPIC", "-o", str(lib), str(src), "-lm"], check=True)
    return str(lib)


@needs_cc
def test_the_split_source_compiles_to_the_same_function(tmp_path):
    fn = _long_function()
    jac = fn.jacobian()  # a second function in the same file, also long
    text = _generate(tmp_path, [fn, jac])
    split, n = cache_split.split_source(text, statements=50)
    assert n == 2
    assert len(re.findall(r"noinline\)\) void casadi_f\d+_c\d+\(", split)) > 20
    lib = _compile(tmp_path, split, "split")
    rng = np.random.default_rng(0)
    for f in (fn, jac):
        ext = ca.external(f.name(), lib)
        sz_w = ext.sz_w()
        assert sz_w > 0  # the chunks' slots, which CasADi's external allocates
        for _ in range(5):
            args = [rng.uniform(-2, 2, f.size_in(i)) for i in range(f.n_in())]
            for want, got in zip(f.call(args), ext.call(args), strict=True):
                # the same statements, but a compiler may fuse a multiply-add (aarch64)
                assert np.allclose(np.asarray(want), np.asarray(got), rtol=1e-13, atol=1e-15)


def test_short_functions_and_unknown_code_are_left_as_they_are(tmp_path):
    fn = _long_function(20)
    text = _generate(tmp_path, [fn])
    assert cache_split.split_source(text, statements=10_000) == (text, 0)
    # a statement of a kind the splitter does not know (here: a call) keeps the function whole
    odd = text.replace("  return 0;\n}", "  casadi_unknown(w);\n  return 0;\n}", 1)
    assert cache_split.split_source(odd, statements=10) == (odd, 0)
    # a second caller of the function: its work vector would not be sized, nothing is split
    call = "casadi_f0(arg, res, 0, 0, 0)"
    twice = f"{text}\nint other(const casadi_real** arg, casadi_real** res) {{ return {call}; }}\n"
    assert cache_split.split_source(twice, statements=10) == (twice, 0)


@needs_cc
def test_a_large_entry_is_compiled_split_and_checked(root, monkeypatch):
    """Through the cache's compiler: above OPTIMISE_BELOW_BYTES the long functions are split,
    compiled with SPLIT_OPTIMISATION, checked and recorded in the entry's metadata."""
    monkeypatch.setattr(cache_compile, "OPTIMISE_BELOW_BYTES", 0)
    monkeypatch.setattr(cache_split, "CHUNK_STATEMENTS", 40)
    fn = _long_function(60)
    built = cache.derivatives(fn, 1)
    key = cache_store.entry_key(fn, 1)
    assert cache_compile.compile_entry(root, key)
    meta = cache_store.read_meta(root / f"{key}.compiled", key, "compiled")
    assert meta["split_functions"] >= 2 and meta["flags"][0] == cache_compile.SPLIT_OPTIMISATION
    compiled = cache.derivatives(fn, 1)
    assert compiled.source == "compiled"
    _same(built, compiled)


@needs_cc
def test_the_chunks_compile_as_files_of_their_own_in_parallel(tmp_path, monkeypatch):
    """Split over several translation units, compiled two at a time and linked: the same
    function; a prelude with anything but macros and helpers keeps one file."""
    monkeypatch.setattr(cache_compile, "OPTIMISE_BELOW_BYTES", 0)
    monkeypatch.setattr(cache_split, "CHUNK_STATEMENTS", 40)
    monkeypatch.setattr(cache_split, "PART_BYTES", 4000)
    fn = _long_function(120)
    functions = [fn, fn.jacobian()]
    cc = cache_compile.compiler()
    built = cache_compile._compile_library(tmp_path, functions, cc, 10**8, 2, 10**8)
    assert built is not None and built["files"] > 3 and built["split_functions"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["functions.so"]  # sources gone
    rng = np.random.default_rng(2)
    for f in functions:
        ext = ca.external(f.name(), str(tmp_path / "functions.so"))
        args = [rng.uniform(-2, 2, f.size_in(i)) for i in range(f.n_in())]
        for want, got in zip(f.call(args), ext.call(args), strict=True):
            # the same statements, but a compiler may fuse a multiply-add (aarch64)
            assert np.allclose(np.asarray(want), np.asarray(got), rtol=1e-13, atol=1e-15)
    text, _ = cache_split.split_source(_generate(tmp_path, [fn]), 40)
    assert cache_split.split_files(text) is not None
    odd = text.replace("/* Symbol visibility", "double global_state = 0;\n/* Symbol visibility", 1)
    assert cache_split.split_files(odd) is None


_COMPILE_SPLIT = """
import signal
import sys
from pathlib import Path
# Ctrl-C as in a terminal, also where the suite runs as a background job (which starts every
# child with SIGINT ignored, and an ignored SIGINT does not stop a compilation)
signal.signal(signal.SIGINT, signal.default_int_handler)
sys.path.insert(0, {tests!r})
from test_cache_split import _long_function
from biooc.transcription import cache, cache_compile, cache_split, cache_store
cache_compile.OPTIMISE_BELOW_BYTES = 0
cache_split.CHUNK_STATEMENTS = 40
cache_split.PART_BYTES = 4000
fn = _long_function(120)
cache.derivatives(fn, 1)
print("ready", flush=True)
try:
    ok = cache_compile.compile_entry(cache_store.cache_dir(), cache_store.entry_key(fn, 1), 2)
except KeyboardInterrupt:  # raised again, once the compiler cleaned up, for this handler
    sys.exit(3)
sys.exit(0 if ok else 1)
"""


@needs_cc
def test_ctrl_c_while_the_files_compile_stops_every_compiler_and_leaves_nothing(root, tmp_path):
    pids = tmp_path / "pids"
    pids.mkdir()
    slow = tmp_path / "slowcc"  # each compiler starts a child (as gcc starts cc1), noted
    cc = cache_compile.compiler()
    slow.write_text(f'#!/bin/sh\nsleep 60 &\necho > {pids}/$!\nwait $!\nexec {cc} "$@"\n')
    slow.chmod(0o755)
    env = dict(os.environ, CC=str(slow))
    code = _COMPILE_SPLIT.format(tests=str(Path(__file__).parent))
    proc = subprocess.Popen(
        [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "ready"
    deadline = time.monotonic() + 60
    while len(list(pids.iterdir())) < 2:  # two compilers at once
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 3
    proc.stdout.close()
    for p in pids.iterdir():  # the compilers' children too: stopped with their group
        deadline = time.monotonic() + 10
        while _alive(int(p.name)):
            assert time.monotonic() < deadline, "a compiler's child outlived the Ctrl-C"
            time.sleep(0.05)
    assert not [p for p in root.iterdir() if p.name.endswith(".compiled")]
    assert not [p for p in root.iterdir() if p.name.startswith(".")]


def _alive(pid: int) -> bool:
    """Whether the process runs (a zombie, which its new parent reaps, does not)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False
