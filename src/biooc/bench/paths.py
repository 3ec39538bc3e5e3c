"""Benchmarks of the muscle paths: the cylinder wrap against the optimisation-based reference
path (6.25) on random elbow-like configurations, Maas (2014) sec. 6.2, and the path modes
(line, wrap, smooth) side by side on the same optimal control problems (:func:`path_modes`).
Called by ``make bench``; the tests import :func:`random_wrap_configurations` so the benchmark
and the accuracy test share one sample.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from biooc.bench import solve_scenario
from biooc.muscles.reference_path import reference_path
from biooc.muscles.wrap import Cylinder, cylinder_wrap, cylinder_wrap_sx

WRAP_RADIUS = 0.035
"""Cylinder radius (m) of the benchmark configurations (a forearm bone)."""


def random_wrap_configurations(n: int, seed: int = 20140601) -> list[tuple[np.ndarray, ...]]:
    """``n`` configurations (p1, p2) around the cylinder of radius :data:`WRAP_RADIUS` on the
    z axis through the origin.

    p2 is on the surface at a uniform random angle and axial position in [-0.1, 0.1] m; p1 at a
    uniform random angle, a distance in [0.04, 0.3] m from the axis and an axial position in
    [-0.3, 0.3] m.
    """
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        phi2, z2 = rng.uniform(-np.pi, np.pi), rng.uniform(-0.1, 0.1)
        rho, phi1, z1 = rng.uniform(0.04, 0.3), rng.uniform(-np.pi, np.pi), rng.uniform(-0.3, 0.3)
        p2 = np.array([WRAP_RADIUS * np.cos(phi2), WRAP_RADIUS * np.sin(phi2), z2])
        p1 = np.array([rho * np.cos(phi1), rho * np.sin(phi1), z1])
        out.append((p1, p2))
    return out


def _per_call_us(fn, args) -> float:
    start = time.perf_counter()
    for a in args:
        fn(*a)
    return (time.perf_counter() - start) / len(args) * 1e6


def bench_cylinder_wrap(n: int = 500, n_nodes: int = 30) -> dict:
    """Per-call times (microseconds) of the cylinder wrap (numpy, and the CasADi expression
    through a ``casadi.Function``, one call at a time and mapped over all configurations) and
    of the Ipopt reference path on the same ``n`` configurations, and the speed-ups.

    The issue requires ``speedup`` (reference / numpy) to be at least 100.
    """
    configs = random_wrap_configurations(n)
    center, axis = np.zeros(3), np.array([0.0, 0.0, 1.0])
    cylinder = Cylinder(center, axis, WRAP_RADIUS, 1.0)

    def numpy_wrap(p1, p2):
        return cylinder_wrap(p1, p2, center, axis, WRAP_RADIUS)

    p1, p2 = ca.SX.sym("p1", 3), ca.SX.sym("p2", 3)
    length, d1, d2 = cylinder_wrap_sx(p1, p2, center, axis, WRAP_RADIUS)
    fn = ca.Function(
        "cylinder_wrap", [p1, p2], [length, d1, d2], ["p1", "p2"], ["length", "d1", "d2"]
    )
    mapped = fn.map(n)
    P1 = np.column_stack([c[0] for c in configs])
    P2 = np.column_stack([c[1] for c in configs])

    reference_path(*configs[0], [cylinder], n_nodes=n_nodes)  # build the solver outside timing
    numpy_us = _per_call_us(numpy_wrap, configs)
    sx_us = _per_call_us(fn, configs)
    start = time.perf_counter()
    mapped(P1, P2)
    sx_map_us = (time.perf_counter() - start) / n * 1e6
    start = time.perf_counter()
    refs = [reference_path(a, b, [cylinder], n_nodes=n_nodes) for a, b in configs]
    reference_us = (time.perf_counter() - start) / n * 1e6
    wraps = [numpy_wrap(a, b) for a, b in configs]
    rel = [abs(r.length - w.length) / w.length for r, w in zip(refs, wraps, strict=True)]
    return {
        "n": n,
        "n_nodes": n_nodes,
        "numpy_us": numpy_us,
        "sx_function_us": sx_us,
        "sx_map_us": sx_map_us,
        "reference_us": reference_us,
        "speedup": reference_us / numpy_us,
        "speedup_sx_function": reference_us / sx_us,
        "wrap_fraction": float(np.mean([w.case == "line-helix" for w in wraps])),
        "max_rel_length_error": float(max(rel)),
        "reference_converged": float(np.mean([r.converged for r in refs])),
    }


def path_modes(
    scenarios: tuple[str, ...] = ("shelf", "throw"),
    modes: tuple[str, ...] = ("line", "wrap", "smooth"),
    max_cpu_time_s: float = 150.0,
) -> list[dict]:
    """The muscle path modes side by side on the same problems: success, iterations, wall time,
    objective. ``line`` and ``smooth`` (:mod:`biooc.muscles.smooth_path`, what the
    scenarios ship with) run with the exact Hessian. ``wrap`` (Table 6.2) runs twice: with the
    exact Hessian (built per node function, :mod:`biooc.transcription.separable`; on the whole
    expanded graph it took about a minute and 7 GB for 8 steps of shelf) and with Ipopt's
    limited-memory Hessian, each capped at ``max_cpu_time_s``."""
    rows = []
    for name in scenarios:
        for mode in modes:
            hessians = ("exact", "limited-memory") if mode == "wrap" else ("exact",)
            for hessian in hessians:
                solver = None
                if mode == "wrap":
                    solver = {"hessian": hessian, "options": {"max_cpu_time": max_cpu_time_s}}
                _, _, motion, total = solve_scenario(name, muscle_path=mode, solver=solver)
                res = motion.result
                rows.append(
                    {
                        "scenario": name,
                        "path": mode,
                        "hessian": res.options.get("hessian", res.options["hessian_approximation"]),
                        "status": res.status,
                        "success": res.success,
                        "iterations": res.iterations,
                        "total_wall_time_s": total,
                        "objective": res.objective,
                    }
                )
    return rows


if __name__ == "__main__":
    for key, value in bench_cylinder_wrap().items():
        print(f"{key:24s} {value:.6g}")
