"""The optimisation-based reference path (:mod:`biooc.muscles.reference_path`), Maas (2014)
(6.25), and the exact cylinder wrap against it."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from biooc.bench.paths import random_wrap_configurations
from biooc.muscles.reference_path import reference_path
from biooc.muscles.wrap import Sphere, cylinder_wrap
from tests.muscles.test_wrap import AX, C0, CYL, R, angle_deg


def test_cylinder_wrap_matches_reference_path():
    configs = random_wrap_configurations(500)
    errors, cases, converged = [], [], []
    start = time.perf_counter()
    for p1, p2 in configs:
        w = cylinder_wrap(p1, p2, C0, AX, R)
        ref = reference_path(p1, p2, [CYL], n_nodes=30)
        errors.append(
            (
                abs(ref.length - w.length) / w.length,
                angle_deg(ref.direction_p1, w.direction_p1),
                angle_deg(ref.direction_p2, w.direction_p2),
            )
        )
        cases.append(w.case)
        converged.append(ref.converged)
    elapsed = time.perf_counter() - start
    err = np.array(errors)
    ok = (err[:, 0] < 5e-3) & (err[:, 1] < 2.0) & (err[:, 2] < 2.0)
    print(
        f"\nwrap vs reference (500 configurations, {np.mean(np.array(cases) == 'line-helix'):.0%}"
        f" wrapping, {elapsed:.1f} s): pass fraction {ok.mean():.3f}; worst relative length "
        f"error {err[:, 0].max():.2e}, worst direction errors {err[:, 1].max():.3f} deg at p1, "
        f"{err[:, 2].max():.3f} deg at p2"
    )
    assert all(converged)
    assert ok.mean() >= 0.99
    assert set(cases) == {"line", "line-helix"}


def test_reference_path_converges_at_second_order():
    """Nodes on the surface cut the cylinder between them: the reference length approaches
    the exact one from below, and halving the element angle quarters the error."""
    configs = [c for c in random_wrap_configurations(60) if _wraps(*c)][:12]
    e30, e60 = [], []
    for p1, p2 in configs:
        exact = cylinder_wrap(p1, p2, C0, AX, R).length
        l30 = reference_path(p1, p2, [CYL], n_nodes=30).length
        l60 = reference_path(p1, p2, [CYL], n_nodes=61).length
        assert l30 <= exact * (1 + 1e-9)
        assert l60 <= exact * (1 + 1e-9)
        e30.append(exact - l30)
        e60.append(exact - l60)
    ratio = max(e30) / max(e60)
    assert 3.0 < ratio < 5.0  # (62 / 31)^2 = 4


def _wraps(p1, p2) -> bool:
    return cylinder_wrap(p1, p2, C0, AX, R).case == "line-helix"


def test_reference_path_single_sphere_and_straight_line():
    sphere = Sphere(np.zeros(3), 0.05)
    p1, p2 = np.array([-0.2, 0.0, 0.0]), np.array([0.2, 0.0, 0.0])
    res = reference_path(p1, p2, [sphere], n_nodes=40)
    exact = 2 * math.sqrt(0.2**2 - 0.05**2) + 0.05 * (math.pi - 2 * math.acos(0.05 / 0.2))
    assert res.converged and res.case == "optimised"
    assert abs(res.length - exact) / exact < 1e-3
    up = np.array([0.0, 0.1, 0.0])
    free = reference_path(p1 + up, p2 + up, [sphere], n_nodes=10)
    assert free.length == pytest.approx(0.4, rel=1e-9)
