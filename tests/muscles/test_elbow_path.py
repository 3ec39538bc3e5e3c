"""The elbow path of Table 6.2 (:mod:`biooc.muscles.elbow_path`), Maas (2014) sec. 6.2: its
cases against the reference path (6.25), symbolic equals numeric, and the smooth mode."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from biooc.muscles.elbow_path import elbow_path, elbow_path_sx
from biooc.muscles.geometry import PATH_CASES
from biooc.muscles.reference_path import reference_path
from biooc.muscles.wrap import BLEND_SCALE, Cylinder, Sphere
from tests.muscles.test_wrap import AX, angle_deg, evaluate

TABLE_6_2_CASES = PATH_CASES[:4]
"""The cases of the elbow path: line, line-helix, helix-line, approx."""

# ---------------------------------------------------------------- (d) elbow, Table 6.2


def elbow(flexion_deg: float):
    """Upper arm along +z above the joint, forearm at the given flexion (0: straight down)."""
    f = math.radians(flexion_deg)
    d = np.array([math.sin(f), 0.0, -math.cos(f)])
    upper = Cylinder(np.array([0.0, 0.0, 0.16]), AX, 0.02, 0.12)
    fore = Cylinder(0.16 * d, d, 0.018, 0.12)
    return upper, fore, Sphere(np.zeros(3), 0.025)


def on_surface(cyl: Cylinder, angle: float, s: float) -> np.ndarray:
    """Point on the cylinder at the axial offset s (m) from its centre and the given angle
    from the body's front (+x for the upper arm, +z for the forearm)."""
    a = np.asarray(cyl.axis)
    ref = np.array([1.0, 0.0, 0.0]) if abs(a[2]) > 0.9 else np.array([0.0, 0.0, 1.0])
    e1 = ref - (ref @ a) * a
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    return cyl.center + s * a + cyl.radius * (math.cos(angle) * e1 + math.sin(angle) * e2)


ELBOW_CASES = {
    # flexed 90 deg, both points in the inner corner: the line is free
    "line": (90.0, (0.0, -0.06), (0.0, -0.06)),
    # insertion under the forearm: the line crosses it, wrap over its top
    "line-helix": (90.0, (0.0, -0.06), (math.pi, 0.04)),
    # origin behind the upper arm: wrap around it, then straight to the forearm
    "helix-line": (90.0, (math.pi, 0.04), (0.0, -0.06)),
    # extended, both behind the joint: every candidate cuts the joint sphere
    "approx": (0.0, (math.pi, -0.11), (math.pi, -0.11)),
}


def elbow_function(upper, fore, sphere) -> ca.Function:
    p1, p2 = ca.SX.sym("p1", 3), ca.SX.sym("p2", 3)
    length, d1, d2, kind = elbow_path_sx(p1, p2, upper, fore, sphere)
    jac = ca.jacobian(ca.vertcat(length, d1, d2), ca.vertcat(p1, p2))
    return ca.Function(
        "elbow",
        [p1, p2],
        [length, d1, d2, kind, jac],
        ["p1", "p2"],
        ["l", "d1", "d2", "kind", "jac"],
    )


@pytest.mark.parametrize("case", list(ELBOW_CASES))
def test_elbow_path_cases(case):
    flexion, (a1, s1), (a2, s2) = ELBOW_CASES[case]
    upper, fore, sphere = elbow(flexion)
    p1, p2 = on_surface(upper, a1, s1), on_surface(fore, a2, s2)
    w = elbow_path(p1, p2, upper, fore, sphere)
    assert w.case == case
    length, d1, d2, kind, jac = evaluate(elbow_function(upper, fore, sphere), p1, p2)
    assert PATH_CASES[int(kind)] == case
    assert abs(length - w.length) < 1e-12
    assert np.abs(d1 - w.direction_p1).max() < 1e-12
    assert np.abs(d2 - w.direction_p2).max() < 1e-12
    assert np.isfinite(jac).all()
    ref = reference_path(p1, p2, [upper, fore, sphere], n_nodes=40)
    assert ref.converged
    if case == "approx":  # the approximation cuts through the sphere: shorter than feasible
        assert w.length < ref.length
    else:
        assert abs(ref.length - w.length) / w.length < 5e-3
        assert angle_deg(ref.direction_p1, w.direction_p1) < 2.0
        assert angle_deg(ref.direction_p2, w.direction_p2) < 2.0


def test_elbow_sx_equals_numpy_at_random_configurations():
    rng = np.random.default_rng(12)
    seen = set()
    for flexion in (0.0, 45.0, 90.0, 130.0):
        upper, fore, sphere = elbow(flexion)
        f = elbow_function(upper, fore, sphere)
        for _ in range(40):
            p1 = on_surface(upper, rng.uniform(-np.pi, np.pi), rng.uniform(-0.11, 0.1))
            p2 = on_surface(fore, rng.uniform(-np.pi, np.pi), rng.uniform(-0.11, 0.1))
            w = elbow_path(p1, p2, upper, fore, sphere)
            length, d1, d2, kind, jac = evaluate(f, p1, p2)
            assert PATH_CASES[int(kind)] == w.case
            assert abs(length - w.length) < 1e-12
            assert np.abs(d1 - w.direction_p1).max() < 1e-12
            assert np.abs(d2 - w.direction_p2).max() < 1e-12
            assert np.isfinite(jac).all()
            seen.add(w.case)
    assert seen == set(TABLE_6_2_CASES)


# ---------------------------------------------------------------- (f) smooth elbow path


def elbow_smooth_function(upper, fore, sphere, params=()) -> ca.Function:
    """Smooth and exact length, smooth directions and kind, Jacobian and Hessian of the smooth
    length with respect to (p1, p2, params)."""
    p1, p2 = ca.SX.sym("p1", 3), ca.SX.sym("p2", 3)
    ls, d1, d2, kind = elbow_path_sx(p1, p2, upper, fore, sphere, smooth=True)
    le, _, _, kind_exact = elbow_path_sx(p1, p2, upper, fore, sphere)
    x = ca.vertcat(p1, p2, *params)
    out = [ls, le, d1, d2, kind, kind_exact, ca.jacobian(ls, x), ca.hessian(ls, x)[0]]
    names = ["l", "l_exact", "d1", "d2", "kind", "kind_exact", "jac", "hess"]
    return ca.Function(
        "elbow_smooth",
        [p1, p2, *params],
        out,
        ["p1", "p2"] + [f"q{i}" for i in range(len(params))],
        names,
    )


def flexed_elbow():
    """The elbow of :func:`elbow` with the flexion angle (rad) a symbol."""
    f = ca.SX.sym("flexion")
    d = ca.vertcat(ca.sin(f), 0.0, -ca.cos(f))
    upper, _, sphere = elbow(0.0)
    return f, upper, Cylinder(0.16 * d, d, 0.018, 0.12), sphere


def rotate_flexion(p, flexion):
    c, s = math.cos(flexion), math.sin(flexion)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]]) @ p


# (flexion deg, p2 angle, p2 offset, p1 offset): p1 swept once round the upper arm
SWEEPS = [
    (130.0, math.pi / 2, 0.0, 0.0),  # line, line-helix, helix-line and approx
    (90.0, 0.0, -0.06, 0.04),  # line and helix-line
    (90.0, 2.686, 0.093, -0.107),  # line-helix and approx, the exact length jumps by 1 cm
]


def sweep(f, upper, p2, s1, n):
    th = np.linspace(-np.pi, np.pi, n)
    p1 = np.column_stack([on_surface(upper, t, s1) for t in th])
    out = f.map(n)(p1, np.tile(p2[:, None], (1, n)))
    return th[1] - th[0], [np.asarray(v) for v in out]


def test_smooth_elbow_is_c1_across_every_case_switch():
    """Along sweeps of p1 the smooth length's second differences over h^2 stay bounded as h
    halves (a kink would double them, a jump quadruple them); the exact length jumps."""
    cases, jumps = set(), [0.0]
    for flexion, a2, s2, s1 in SWEEPS:
        upper, fore, sphere = elbow(flexion)
        f = elbow_smooth_function(upper, fore, sphere)
        p2 = on_surface(fore, a2, s2)
        curvature, steps = [], []
        for n in (3000, 6000):
            h, (ls, le, *_, kind_exact, _, _) = sweep(f, upper, p2, s1, n)
            ls, le = ls.ravel(), le.ravel()
            assert np.isfinite(ls).all()
            curvature.append(np.abs(np.diff(ls, 2)).max() / h**2)
            cases |= {PATH_CASES[int(k)] for k in kind_exact.ravel()}
            steps.append((np.abs(np.diff(ls)).max(), np.abs(np.diff(le)).max()))
        assert curvature[1] < 1.2 * curvature[0], (flexion, curvature)
        assert steps[1][0] < 0.6 * steps[0][0]  # the largest step halves with h
        if steps[1][1] > 0.8 * steps[0][1]:  # the exact one does not: a jump
            jumps.append(steps[1][1])
    assert cases == set(TABLE_6_2_CASES)
    assert max(jumps) > 5e-3  # the exact length jumps by more than 5 mm somewhere


def test_smooth_elbow_is_c1_in_the_flexion_angle():
    """p2 fixed on the forearm, the forearm pose a function of the flexion: the length's
    derivative (through p2 and the pose) matches its differences; second differences over
    h^2 converge (they resolve a transition about 0.05 deg wide near 20 deg flexion, where
    the approximation switches candidates)."""
    f, upper, fore, sphere = flexed_elbow()
    p1, p2 = ca.SX.sym("p1", 3), ca.SX.sym("p2", 3)
    length = elbow_path_sx(p1, p2, upper, fore, sphere, smooth=True)[0]
    jac = ca.jacobian(length, ca.vertcat(p2, f))
    g = ca.Function("elbow_flexion", [p1, p2, f], [length, jac])
    p1 = on_surface(upper, math.pi / 2, 0.0)
    p2_0 = on_surface(elbow(0.0)[1], math.pi / 2, 0.0)
    curvature, errors = [], []
    for n in (8000, 16000):
        q = np.linspace(math.radians(5), math.radians(150), n)
        p2 = np.column_stack([rotate_flexion(p2_0, t) for t in q])
        out = g.map(n)(np.tile(p1[:, None], (1, n)), p2, q[None, :])
        ls, jac = np.asarray(out[0]).ravel(), np.asarray(out[1]).reshape(n, 4)
        assert np.isfinite(jac).all()
        h = q[1] - q[0]
        curvature.append(np.abs(np.diff(ls, 2)).max() / h**2)
        dp2 = np.column_stack(
            [(rotate_flexion(p2_0, t + 1e-7) - rotate_flexion(p2_0, t - 1e-7)) / 2e-7 for t in q]
        )
        dl = (jac[:, :3] * dp2.T).sum(axis=1) + jac[:, 3]
        fd = (ls[2:] - ls[:-2]) / (2 * h)
        errors.append(np.abs(dl[1:-1] - fd).max() / np.abs(dl).max())
    assert curvature[1] < 1.5 * curvature[0], curvature  # a kink would double it
    assert errors[1] < 0.5 * errors[0] and errors[1] < 0.1, errors  # the error falls with h


def test_smooth_elbow_is_close_to_the_exact_path():
    """Bound of elbow_path_sx: |smooth - exact| <= blend_scale ln 5 where the exact case is
    line, line-helix or helix-line (measured largest: blend_scale ln 2, at a side switch)."""
    rng = np.random.default_rng(21)
    worst = {}
    for flexion in (20.0, 45.0, 90.0, 130.0):
        upper, fore, sphere = elbow(flexion)
        f = elbow_smooth_function(upper, fore, sphere)
        n = 300
        p1 = np.column_stack(
            [
                on_surface(upper, rng.uniform(-np.pi, np.pi), rng.uniform(-0.11, 0.1))
                for _ in range(n)
            ]
        )
        p2 = np.column_stack(
            [
                on_surface(fore, rng.uniform(-np.pi, np.pi), rng.uniform(-0.11, 0.1))
                for _ in range(n)
            ]
        )
        out = [np.asarray(v) for v in f.map(n)(p1, p2)]
        ls, le, kind_exact = out[0].ravel(), out[1].ravel(), out[5].ravel()
        for k in range(3):
            dev = np.abs(ls - le)[kind_exact == k]
            worst[PATH_CASES[k]] = max(worst.get(PATH_CASES[k], 0.0), dev.max(initial=0.0))
    print(f"\nsmooth elbow: largest |smooth - exact| per exact case (m): {worst}")
    assert all(v <= BLEND_SCALE * math.log(5) for v in worst.values())
    assert worst["line"] < 1e-9  # no other candidate counts where the line is free


def test_smooth_elbow_derivatives_finite_everywhere():
    f, upper, fore, sphere = flexed_elbow()
    g = elbow_smooth_function(upper, fore, sphere, params=(f,))
    rng = np.random.default_rng(5)
    points = []
    for _ in range(100):
        q = rng.uniform(0.0, math.radians(150))
        p2 = rotate_flexion(on_surface(elbow(0.0)[1], rng.uniform(-np.pi, np.pi), 0.0), q)
        points.append(
            (on_surface(upper, rng.uniform(-np.pi, np.pi), rng.uniform(-0.11, 0.1)), p2, q)
        )
    p_low, p_back = on_surface(upper, 0.0, -0.12), on_surface(upper, math.pi, 0.0)
    points += [
        (p_low, p_low, 0.3),  # p1 = p2
        (np.zeros(3), np.zeros(3), 0.0),  # both at the joint centre, arm straight
        (p_back, rotate_flexion(on_surface(elbow(0.0)[1], math.pi, 0.0), 0.0), 0.0),
        (np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, -0.1]), 0.0),  # on both axes
        (np.array([0.02, 0.0, -0.04]), np.array([0.0, 0.018, -0.2]), 0.0),  # p1 in cyl2's surface
        (upper.center, np.array([0.0, 0.0, -0.16]), math.pi),  # folded back onto the upper arm
    ]
    for p1, p2, q in points:
        out = g(p1, p2, q)
        assert all(np.isfinite(np.asarray(v)).all() for v in out), (p1, p2, q)
        assert -BLEND_SCALE * math.log(5) <= float(out[0]) < 1.0
