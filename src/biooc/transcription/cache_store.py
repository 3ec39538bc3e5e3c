"""The store of the node-derivative cache (:mod:`biooc.transcription.cache`): keys, the
entries on disk, their reading and atomic writing, the size limit, listing and clearing.

``<cache>/<key>/`` holds ``functions.casadi`` (the serialised SX functions: value, Jacobian,
Hessian and gradient nonzeros) and ``meta.json`` (their sparsity patterns, the SHA-256 of the
payload); ``<cache>/<key>.compiled/`` holds ``functions.so`` and its ``meta.json``
(:mod:`biooc.transcription.cache_compile`). A missing, truncated, corrupted or foreign entry
(its key, format or payload hash do not match) is discarded, never trusted.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

FORMAT = 2  # 2: the Hessians' upper triangle only
"""Version of the entry layout; a change makes every older entry foreign."""

MAX_STORED_INSTRUCTIONS = 400_000
"""Derivatives of more SX instructions than this are not stored. Their C would exceed what
compiles in one file (about 21 bytes of C per instruction against
:data:`~biooc.transcription.cache_compile.MAX_SOURCE_BYTES`, 8 MB), and reading them back
is slower than building them: arm_lift with wrapped paths has three DEL and momentum blocks
of about 0.95 million instructions (80 MB serialised each), 17 s to unpack against 4 s to
build. The straight-path DEL blocks (188,058 to 200,663 instructions) are stored and
compiled."""

DEFAULT_MAX_BYTES = 2 << 30
"""The cache's size limit (``BIOOC_CACHE_MAX_GB`` changes it): beyond it the least recently
used entries are deleted."""


def cache_dir() -> Path:
    """The cache directory: ``BIOOC_CACHE_DIR``, else the user's cache directory."""
    env = os.environ.get("BIOOC_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "biooc"


def enabled() -> bool:
    """False when ``BIOOC_CACHE=off`` (or 0, no, false)."""
    return os.environ.get("BIOOC_CACHE", "on").strip().lower() not in ("off", "0", "no", "false")


def entry_key(fn: ca.Function, n_parts: int, split=None) -> str:
    """SHA-256 of what determines the derivatives of ``fn`` and how they are stored (with a
    split, its outer and inner functions, which decide how the derivatives are built)."""
    from biooc import __version__

    h = hashlib.sha256()
    h.update(f"biooc-node-derivatives/{FORMAT}/{__version__}/{ca.__version__}/{n_parts}/".encode())
    h.update(fn.serialize().encode())
    for part in split or ():
        h.update(b"/split/" + part.serialize().encode())
    return h.hexdigest()


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _sparsity_to_json(sp: ca.Sparsity) -> list:
    rows, cols = sp.get_triplet()
    return [sp.size1(), sp.size2(), list(rows), list(cols)]


def _sparsity_from_json(data: list) -> ca.Sparsity:
    n_rows, n_cols, rows, cols = data
    rows, cols = [int(r) for r in rows], [int(c) for c in cols]
    return ca.Sparsity.triplet(int(n_rows), int(n_cols), rows, cols)


@dataclass
class NodeDerivatives:
    """The functions Ipopt's assembly needs from one node function: ``value`` (the node
    function), ``jac`` (Jacobian nonzeros), ``hess`` (nonzeros of the upper triangle of the
    Hessian of mu . value; it is symmetric),
    ``grad`` (gradient nonzeros of a scalar term, else None), each taking the x-parts first,
    then the shared inputs (and mu for ``hess``); with the local sparsity patterns of the
    Jacobian, the Hessian and the gradient. ``source`` is 'built', 'cache' or 'compiled'."""

    value: ca.Function
    jac: ca.Function
    hess: ca.Function
    grad: ca.Function | None
    jac_sparsity: ca.Sparsity
    hess_sparsity: ca.Sparsity
    grad_sparsity: ca.Sparsity | None
    source: str = "built"

    def functions(self) -> dict[str, ca.Function]:
        out = {"value": self.value, "jac": self.jac, "hess": self.hess}
        if self.grad is not None:
            out["grad"] = self.grad
        return out

    def patterns(self) -> dict:
        data = {
            "jac": _sparsity_to_json(self.jac_sparsity),
            "hess": _sparsity_to_json(self.hess_sparsity),
        }
        if self.grad_sparsity is not None:
            data["grad"] = _sparsity_to_json(self.grad_sparsity)
        return data


def _nonzeros(expr: ca.SX) -> ca.SX:
    """The structural nonzeros of expr as a column (in column-major order)."""
    return ca.vertcat(*expr.nonzeros()) if expr.nnz() else ca.SX(0, 1)


# No common-subexpression elimination on the derivatives: the node functions they are taken
# from are already eliminated, so it removes only ~3 % of the instructions of a wrapped path's
# Hessian (906,661 -> 874,818 for arm_lift's DEL block) for 20 times the construction time
# (44 s instead of 2.2 s); the values are the same to the bit.
def build_derivatives(fn: ca.Function, n_parts: int, split=None) -> NodeDerivatives:
    """The exact derivative functions of the SX node function ``fn`` (symbolic work); with
    ``split`` = (outer, inner), ``fn = outer(z, s, inner(z, s))``, by the chain rule
    (:func:`_split_derivatives`). The functions are freed of common subexpressions first
    (the node functions are built without that search, which is only worth its time where
    derivatives are built: throw's took 0.3 s of every warm command); the value function
    returned is the eliminated ``fn``."""
    fn = _eliminated(fn)
    split = None if split is None else tuple(_eliminated(f) for f in split)
    ins = fn.sx_in()
    z_parts, shared = ins[:n_parts], ins[n_parts:]
    z = ca.vertcat(*z_parts)
    out = fn.call(ins)[0]
    mu = ca.SX.sym("mu", out.shape[0])
    if split is None:
        jac = ca.jacobian(out, z)
        hess = ca.hessian(ca.dot(mu, out), z)[0]
        grad = ca.gradient(out, z) if out.shape[0] == 1 else None
    else:
        jac, hess, grad = _split_derivatives(split, n_parts, z_parts, shared, mu)
    # the upper triangle: the lower one repeats it, and carried along it doubled the
    # assembly's work (reach at N = 208: 599,429 local Hessian entries, 309,369 in the triangle)
    hess = ca.triu(hess)
    name = fn.name()
    jac_fn = ca.Function(f"{name}_jac", [*z_parts, *shared], [_nonzeros(jac)])
    hess_fn = ca.Function(f"{name}_hess", [*z_parts, *shared, mu], [_nonzeros(hess)])
    grad_fn, grad_sp = None, None
    if grad is not None:
        grad_sp = grad.sparsity()
        grad_fn = ca.Function(f"{name}_grad", [*z_parts, *shared], [_nonzeros(grad)])
    return NodeDerivatives(fn, jac_fn, hess_fn, grad_fn, jac.sparsity(), hess.sparsity(), grad_sp)


def _eliminated(fn: ca.Function) -> ca.Function:
    """The SX function ``fn`` (same name, inputs and outputs) without common subexpressions."""
    if not fn.is_a("SXFunction"):
        return fn
    ins = fn.sx_in()
    return ca.Function(fn.name(), ins, fn.call(ins), fn.name_in(), fn.name_out(), {"cse": True})


def _split_derivatives(split, n_parts: int, z_parts: list, shared: list, mu: ca.SX):
    """Jacobian, Hessian of mu . f and (scalar f) gradient of ``f(z) = g(z, y(z))`` (shared
    inputs s left out) from the derivatives of the outer function g and of the small inner
    one y (the joint angles of :mod:`biooc.muscles.joint_space`)::

        df/dz   = g_z + g_y J,                       J = dy/dz
        d2(mu.f) = G_zz + G_zy J + J^T G_yz + J^T G_yy J + sum_i (mu . g_y)_i d2 y_i

    with G the Hessian of mu . g in (z, y). The second and third derivatives of the paths
    (inside g, functions of y alone) are taken in y, not in z; the result is the exact
    derivative of f (the tests compare it with CasADi's own at random points)."""
    outer, inner = split
    o_ins, i_ins = outer.sx_in(), inner.sx_in()
    oz, os_, y = o_ins[:n_parts], o_ins[n_parts:-1], o_ins[-1]
    iz, is_ = i_ins[:n_parts], i_ins[n_parts:]
    g = outer.call(o_ins)[0]
    zo = ca.vertcat(*oz)
    phi = ca.dot(mu, g)
    g_y = ca.gradient(phi, y)
    outer_parts = ca.Function(
        "outer_parts",
        [*oz, *os_, y, mu],
        [
            ca.jacobian(g, zo),
            ca.jacobian(g, y),
            ca.hessian(phi, zo)[0],
            ca.jacobian(g_y, zo),
            ca.jacobian(g_y, y),
            g_y,
            ca.gradient(g, zo) if g.shape[0] == 1 else ca.SX(0, 1),
            ca.gradient(g, y) if g.shape[0] == 1 else ca.SX(0, 1),
        ],
    )
    y_z = inner.call(i_ins)[0]
    zi = ca.vertcat(*iz)
    w = ca.SX.sym("w", y_z.shape[0])
    inner_out = [y_z, ca.jacobian(y_z, zi), ca.hessian(ca.dot(w, y_z), zi)[0]]
    inner_parts = ca.Function("inner_parts", [*iz, *is_, w], inner_out)
    # evaluate both on the node function's own symbols (z_parts, shared), y = y(z)
    y_val, J, _ = inner_parts(*z_parts, *shared, ca.SX.zeros(w.shape))
    g_z, g_yv, G_zz, G_yz, G_yy, gy, grad_z, grad_y = outer_parts(*z_parts, *shared, y_val, mu)
    _, _, H_in = inner_parts(*z_parts, *shared, gy)
    jac = g_z + g_yv @ J
    cross = G_yz.T @ J
    hess = G_zz + cross + cross.T + J.T @ G_yy @ J + H_in
    grad = grad_z + J.T @ grad_y if g.shape[0] == 1 else None
    return jac, hess, grad


def read_meta(entry: Path, key: str, kind: str, payload: bool = True) -> dict | None:
    """The entry's meta.json when its key, format and kind match and (``payload``) the
    payload's SHA-256 does too; else None."""
    try:
        meta = json.loads((entry / "meta.json").read_text())
    except (OSError, ValueError):
        return None
    ok = (
        isinstance(meta, dict)
        and meta.get("key") == key
        and meta.get("format") == FORMAT
        and meta.get("kind") == kind
        and isinstance(meta.get("sha256"), str)
        and isinstance(meta.get("file"), str)
    )
    if not ok:
        return None
    if not payload:
        return meta
    try:
        if _sha256(entry / meta["file"]) != meta["sha256"]:
            return None
    except OSError:
        return None
    return meta


def discard(entry: Path) -> None:
    """Move a bad entry out of the way (atomically) and delete it."""
    if not entry.exists():
        return
    trash = entry.with_name(f".trash-{entry.name}-{os.getpid()}-{time.monotonic_ns()}")
    try:
        entry.rename(trash)
    except OSError:
        return
    shutil.rmtree(trash, ignore_errors=True)


def load_serialized(root: Path, key: str) -> NodeDerivatives | None:
    entry = root / key
    if not entry.is_dir():
        return None
    meta = read_meta(entry, key, "serialized")
    if meta is None:
        discard(entry)
        return None
    try:
        data = ca.StringDeserializer((entry / meta["file"]).read_text())
        fns = {role: data.unpack() for role in meta["roles"]}
        patterns = {k: _sparsity_from_json(v) for k, v in meta["patterns"].items()}
    except Exception:  # anything unreadable is rebuilt, never trusted
        discard(entry)
        return None
    with contextlib.suppress(OSError):
        os.utime(entry / "meta.json")  # recently used: kept by evict()
    return NodeDerivatives(
        fns["value"], fns["jac"], fns["hess"], fns.get("grad"),
        patterns["jac"], patterns["hess"], patterns.get("grad"), source="cache",
    )  # fmt: skip


def load_compiled(root: Path, key: str, fn: ca.Function) -> NodeDerivatives | None:
    """The compiled entry of node function ``fn``, without unpacking the serialised functions
    (for a muscle model's DEL that is most of a warm solve's set-up): their names follow from
    fn's (:func:`build_derivatives`) and their patterns are in the serialised entry's meta,
    whose payload is not needed. None where the compiled entry is missing or the serialised
    entry's meta does not check out (then :func:`load_serialized` decides); a compiled entry
    that does not check out or load is discarded, rebuilt, never trusted."""
    entry = root / f"{key}.compiled"
    if not entry.is_dir():
        return None
    meta = read_meta(root / key, key, "serialized", payload=False)
    if meta is None:
        return None
    compiled = read_meta(entry, key, "compiled")
    if compiled is None:
        discard(entry)
        return None
    name = fn.name()
    names = {"value": name, "jac": f"{name}_jac", "hess": f"{name}_hess", "grad": f"{name}_grad"}
    lib = str(entry / compiled["file"])
    try:
        ext = {role: ca.external(names[role], lib) for role in meta["roles"]}
        patterns = {k: _sparsity_from_json(v) for k, v in meta["patterns"].items()}
    except Exception:  # a library that does not load is rebuilt
        discard(entry)
        return None
    with contextlib.suppress(OSError):
        os.utime(root / key / "meta.json")  # recently used: kept by evict()
    return NodeDerivatives(
        ext["value"], ext["jac"], ext["hess"], ext.get("grad"),
        patterns["jac"], patterns["hess"], patterns.get("grad"), source="compiled",
    )  # fmt: skip


def install_entry(tmp: Path, final: Path) -> bool:
    """Rename a finished temporary entry into place; False when another process won."""
    try:
        tmp.rename(final)
        return True
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        return False


def write_meta(entry: Path, key: str, kind: str, payload: str, **extra) -> None:
    meta = {
        "key": key,
        "format": FORMAT,
        "kind": kind,
        "file": payload,
        "sha256": _sha256(entry / payload),
        "casadi": ca.__version__,
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        **extra,
    }
    (entry / "meta.json").write_text(json.dumps(meta))


def write_entry(root: Path, key: str, kind: str, payload: str, text: str, **extra) -> bool:
    """Write a one-file entry ``root/key`` (the payload ``text`` and its meta) in a temporary
    directory and rename it into place; whether this process installed it. A cache that
    cannot be written is skipped, never an error."""
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{key[:16]}-", dir=root))
    except OSError:
        return False
    try:
        (tmp / payload).write_text(text)
        write_meta(tmp, key, kind, payload, **extra)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        return False
    return install_entry(tmp, root / key)


def store_serialized(root: Path, key: str, d: NodeDerivatives) -> None:
    with contextlib.suppress(OSError):
        root.mkdir(parents=True, exist_ok=True)  # the cache exists once it was used
    if sum(f.n_instructions() for f in d.functions().values()) > MAX_STORED_INSTRUCTIONS:
        return  # built again each time: faster than unpacking it
    roles = list(d.functions())
    try:
        s = ca.StringSerializer()
        for role in roles:
            s.pack(d.functions()[role])
        text = s.encode()
    except RuntimeError:
        return
    meta = {"roles": roles, "name": d.value.name(), "patterns": d.patterns()}
    if write_entry(root, key, "serialized", "functions.casadi", text, **meta):
        evict(root, keep=key)


def max_bytes() -> int:
    """The cache's size limit in bytes (``BIOOC_CACHE_MAX_GB``, default 2)."""
    try:
        return int(float(os.environ.get("BIOOC_CACHE_MAX_GB", "")) * (1 << 30))
    except ValueError:
        return DEFAULT_MAX_BYTES


def evict(root: Path, keep: str | None = None) -> int:
    """Delete the least recently used entries until the cache fits its size limit; returns
    how many were deleted. ``keep`` (a key) is never deleted."""
    items = entries(root)
    total = sum(e.size_bytes for e in items)
    limit = max_bytes()
    if total <= limit:
        return 0

    def used(e: CacheEntry) -> float:
        try:
            return (root / e.key / "meta.json").stat().st_mtime
        except OSError:
            return 0.0

    n = 0
    for e in sorted(items, key=used):
        if total <= limit:
            break
        if e.key == keep:
            continue
        discard(root / f"{e.key}.compiled")
        discard(root / e.key)
        total -= e.size_bytes
        n += 1
    return n


@dataclass
class CacheEntry:
    """One cached node function: its key, name, size on disk (bytes) and whether it is
    compiled."""

    key: str
    name: str
    size_bytes: int
    compiled: bool
    created: str


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def entries(root: Path | None = None) -> list[CacheEntry]:
    """The cache's entries (serialised ones; compiled ones are reported with them)."""
    root = root or cache_dir()
    if not root.is_dir():
        return []
    out = []
    for entry in sorted(root.iterdir()):
        if entry.name.startswith(".") or entry.suffix == ".compiled" or not entry.is_dir():
            continue
        try:
            meta = json.loads((entry / "meta.json").read_text())
        except (OSError, ValueError):
            meta = {}
        compiled = root / f"{entry.name}.compiled"
        size = _size(entry) + (_size(compiled) if compiled.is_dir() else 0)
        name, created = str(meta.get("name", "?")), str(meta.get("created", "?"))
        out.append(CacheEntry(entry.name, name, size, compiled.is_dir(), created))
    return out


def clear(root: Path | None = None) -> int:
    """Delete every entry (and leftovers of stopped writers); returns how many entries."""
    root = root or cache_dir()
    if not root.is_dir():
        return 0
    n = 0
    for entry in root.iterdir():
        if entry.name.startswith(".lock-"):
            continue  # a live compiler holds it; a stale one is taken over later
        if entry.is_dir() and entry.name.startswith("."):
            shutil.rmtree(entry, ignore_errors=True)  # a stopped writer's temporary entry
        elif entry.is_dir():
            n += entry.suffix != ".compiled"
            discard(entry)
        else:
            with contextlib.suppress(OSError):
                entry.unlink()
    return n


def cached_value(fn: ca.Function, extra: str, compute, check):
    """A JSON value that depends on nothing but ``fn`` and the string ``extra`` (e.g. a
    function's verdict over a grid), computed once per cache: read from the entry of their
    SHA-256 where its payload checks out and ``check(value)`` holds, else ``compute()``d and
    stored atomically (a cache that cannot be written just computes it)."""
    from biooc import __version__

    if not enabled():
        return compute()
    h = hashlib.sha256()
    h.update(f"biooc-value/{FORMAT}/{__version__}/{ca.__version__}/".encode())
    h.update(fn.serialize().encode())
    h.update(b"/extra/" + extra.encode())
    root, key = cache_dir(), h.hexdigest()
    entry = root / key
    meta = read_meta(entry, key, "value")
    if meta is not None:
        try:
            value = json.loads((entry / meta["file"]).read_text())
        except (OSError, ValueError):
            value = None
        if value is not None and check(value):
            with contextlib.suppress(OSError):
                os.utime(entry / "meta.json")  # recently used: kept by evict()
            return value
    if entry.exists():
        discard(entry)  # corrupted, truncated or foreign: rebuilt, never trusted
    value = compute()
    name = f"value of {fn.name()}"
    if write_entry(root, key, "value", "value.json", json.dumps(value), name=name):
        evict(root, keep=key)
    return value
