"""The exact cylinder wrap (:mod:`biooc.muscles.wrap`), Maas (2014) sec. 6.2.2: symbolic equals
numeric, finite derivatives at every switch, geometric invariants and the smooth mode."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from biooc.bench.paths import WRAP_RADIUS, random_wrap_configurations
from biooc.muscles.wrap import BLEND_SCALE, Cylinder, cylinder_wrap, cylinder_wrap_sx

R = WRAP_RADIUS
C0, AX = np.zeros(3), np.array([0.0, 0.0, 1.0])
CYL = Cylinder(C0, AX, R, 1.0)  # long enough to act as the infinite cylinder


def angle_deg(u, v) -> float:
    c = np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v))
    return math.degrees(math.acos(min(max(c, -1.0), 1.0)))


def wrap_function(smooth: bool = False, symbolic_cylinder: bool = False) -> ca.Function:
    """Length, directions and their Jacobian and Hessian with respect to (p1, p2)."""
    p1, p2 = ca.SX.sym("p1", 3), ca.SX.sym("p2", 3)
    if symbolic_cylinder:
        c, a, r = ca.SX.sym("c", 3), ca.SX.sym("a", 3), ca.SX.sym("r")
        args, names = [p1, p2, c, a, r], ["p1", "p2", "c", "a", "r"]
    else:
        c, a, r = C0, AX, R
        args, names = [p1, p2], ["p1", "p2"]
    length, d1, d2 = cylinder_wrap_sx(p1, p2, c, a, r, smooth=smooth)
    x = ca.vertcat(*args)
    out = [length, d1, d2, ca.jacobian(ca.vertcat(length, d1, d2), x), ca.hessian(length, x)[0]]
    return ca.Function("wrap", args, out, names, ["l", "d1", "d2", "jac", "hess"])


def evaluate(f: ca.Function, *args):
    return [np.asarray(v.full()).squeeze() for v in f(*args)]


def special_points():
    """Configurations at every switch of the case logic (p2 = (r, 0, 0.02))."""
    p2 = np.array([R, 0.0, 0.02])
    s = 0.1
    return p2, {
        "transition": np.array([R, s, -0.1]),  # line tangent to the cylinder at p2
        "side switch": np.array([-0.12, 0.0, 0.15]),  # both wrap sides equally long
        "side switch, same height": np.array([-0.12, 0.0, 0.02]),
        "on the axis": np.array([0.0, 0.0, 0.3]),
        "on the surface": np.array([0.0, R, 0.1]),
        "inside": np.array([0.01, -0.005, 0.0]),
        "at p2": p2.copy(),
        "generic": np.array([-0.05, 0.09, -0.2]),
    }


# ---------------------------------------------------------------- (b) symbolic equals numeric


@pytest.mark.parametrize("smooth", [False, True])
def test_sx_equals_numpy_at_random_points(smooth):
    f = wrap_function(smooth)
    for p1, p2 in random_wrap_configurations(300, seed=7):
        w = cylinder_wrap(p1, p2, C0, AX, R, smooth=smooth)
        length, d1, d2, jac, hess = evaluate(f, p1, p2)
        assert abs(length - w.length) < 1e-12
        assert np.abs(d1 - w.direction_p1).max() < 1e-12
        assert np.abs(d2 - w.direction_p2).max() < 1e-12
        assert np.isfinite(jac).all() and np.isfinite(hess).all()


@pytest.mark.parametrize("smooth", [False, True])
def test_sx_finite_derivatives_at_every_switch(smooth):
    f = wrap_function(smooth, symbolic_cylinder=True)
    p2, points = special_points()
    for name, p1 in points.items():
        out = evaluate(f, p1, p2, C0, AX, R)
        assert all(np.isfinite(v).all() for v in out), name
        w = cylinder_wrap(p1, p2, C0, AX, R, smooth=smooth)
        assert abs(out[0] - w.length) < 1e-12, name


def test_sx_with_numeric_and_symbolic_cylinder_agree():
    f_num, f_sym = wrap_function(), wrap_function(symbolic_cylinder=True)
    rng = np.random.default_rng(3)
    for p1, p2 in random_wrap_configurations(20, seed=11):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        b = rng.normal(size=3)
        ref = evaluate(f_num, p1, p2)
        moved = evaluate(f_sym, Q @ p1 + b, Q @ p2 + b, b, Q @ AX * 2.5, R)
        assert abs(moved[0] - ref[0]) < 1e-12
        assert np.abs(moved[1] - Q @ ref[1]).max() < 1e-12


def test_length_gradient_is_minus_the_direction():
    """Envelope theorem: moving an end point of a shortest path changes its length by minus
    the unit tangent there (at p2 the part tangent to the surface, on which p2 stays)."""
    f = wrap_function()
    for p1, p2 in random_wrap_configurations(100, seed=5):
        _, d1, d2, jac, _ = evaluate(f, p1, p2)
        assert np.abs(jac[0, :3] + d1).max() < 1e-10
        radial = np.array([p2[0], p2[1], 0.0]) / R
        tangential = np.eye(3) - np.outer(radial, radial)
        assert np.abs(tangential @ (jac[0, 3:] + d2)).max() < 1e-10


def test_length_is_c1_across_the_line_wrap_transition():
    """One-sided second-order differences agree: the helix has zero length at the switch."""
    p2 = np.array([R, 0.0, 0.02])
    base, step = np.array([R, 0.1, -0.1]), np.array([-1.0, 0.3, 0.2])

    def length(t):
        return cylinder_wrap(base + t * step, p2, C0, AX, R).length

    assert cylinder_wrap(base + 1e-3 * step, p2, C0, AX, R).case == "line-helix"
    assert cylinder_wrap(base - 1e-3 * step, p2, C0, AX, R).case == "line"
    h = 1e-5
    right = (-3 * length(0) + 4 * length(h) - length(2 * h)) / (2 * h)
    left = (3 * length(0) - 4 * length(-h) + length(-2 * h)) / (2 * h)
    assert abs(right - left) < 1e-6 * abs(right)
    d1 = cylinder_wrap(base, p2, C0, AX, R).direction_p1
    assert abs(right + d1 @ step) < 1e-6


# ---------------------------------------------------------------- (c) invariants


def test_wrap_invariants():
    for p1, p2 in random_wrap_configurations(300, seed=2):
        w = cylinder_wrap(p1, p2, C0, AX, R)
        straight = np.linalg.norm(p2 - p1)
        assert np.linalg.norm(w.direction_p1) == pytest.approx(1, abs=1e-14)
        assert np.linalg.norm(w.direction_p2) == pytest.approx(1, abs=1e-14)
        radial2 = np.array([p2[0], p2[1], 0.0])
        if w.case == "line":
            assert w.length == pytest.approx(straight, rel=1e-14)
            assert (p1 - p2) @ radial2 >= 0  # the line leaves the surface outwards
            continue
        assert w.case == "line-helix"
        assert w.length > straight
        # the straight part touches the circle: along p1 + t d1 the distance from the axis
        # has its minimum, equal to the radius, at the tangent point
        d1, t = w.direction_p1, w.tangent_point
        dxy, pxy = d1[:2], p1[:2]
        t_min = -(pxy @ dxy) / (dxy @ dxy)
        assert np.linalg.norm(pxy + t_min * dxy) == pytest.approx(R, rel=1e-12)
        assert np.linalg.norm(t[:2]) == pytest.approx(R, rel=1e-12)
        assert np.linalg.norm(np.cross(t - p1, d1)) < 1e-12
        # direction_p2 is tangent to the surface at p2, and the helix keeps its pitch (G1)
        assert abs(w.direction_p2 @ radial2) < 1e-12
        assert w.direction_p1[2] == pytest.approx(-w.direction_p2[2], abs=1e-12)
        # the developed path is one straight line: helix angle from the end points
        helix = w.length * math.hypot(*w.direction_p2[:2]) - np.linalg.norm((t - p1)[:2])
        assert helix == pytest.approx(R * w.wrap_angle, rel=1e-9)


def test_wrap_invariant_under_rigid_motion():
    rng = np.random.default_rng(4)
    for p1, p2 in random_wrap_configurations(100, seed=9):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        b = rng.normal(size=3)
        w = cylinder_wrap(p1, p2, C0, AX, R)
        m = cylinder_wrap(Q @ p1 + b, Q @ p2 + b, b, Q @ AX, R)
        assert m.case == w.case
        assert m.length == pytest.approx(w.length, rel=1e-12)
        assert np.abs(m.direction_p1 - Q @ w.direction_p1).max() < 1e-12
        assert np.abs(m.direction_p2 - Q @ w.direction_p2).max() < 1e-12


def test_degenerate_input_gives_the_straight_line():
    p2, points = special_points()
    for name in ("on the axis", "inside", "on the surface", "at p2"):
        w = cylinder_wrap(points[name], p2, C0, AX, R)
        assert w.case == "approx", name
        assert w.length == pytest.approx(np.linalg.norm(p2 - points[name]), abs=1e-15)


def test_insertion_off_the_surface_is_an_error():
    with pytest.raises(ValueError, match="surface"):
        cylinder_wrap([0.2, 0.0, 0.0], [R * 1.001, 0.0, 0.0], C0, AX, R)
    with pytest.raises(ValueError, match="positive"):
        cylinder_wrap([0.2, 0.0, 0.0], [R, 0.0, 0.0], C0, AX, 0.0)


# ---------------------------------------------------------------- (e) smooth mode


def test_smooth_mode_is_c1_across_the_side_switch():
    p2 = np.array([R, 0.0, 0.02])
    base, step = np.array([-0.12, 0.0, 0.15]), np.array([0.0, 1.0, 0.0])
    h = 1e-6

    def one_sided(smooth):
        def length(t):
            return cylinder_wrap(base + t * step, p2, C0, AX, R, smooth=smooth).length

        right = (-3 * length(0) + 4 * length(h) - length(2 * h)) / (2 * h)
        left = (3 * length(0) - 4 * length(-h) + length(-2 * h)) / (2 * h)
        return left, right

    left, right = one_sided(smooth=True)
    scale = np.linalg.norm(cylinder_wrap(base + 0.01 * step, p2, C0, AX, R).direction_p1)
    assert abs(right - left) < 1e-6 * scale
    jac = evaluate(wrap_function(smooth=True), base, p2)[3]
    assert abs(jac[0, :3] @ step - right) < 1e-6
    left, right = one_sided(smooth=False)  # the exact length has a kink here
    assert abs(right - left) > 0.1


def test_smooth_mode_deviation_is_bounded_by_the_blend_scale():
    worst = 0.0
    for p1, p2 in random_wrap_configurations(300, seed=8):
        exact = cylinder_wrap(p1, p2, C0, AX, R).length
        smooth = cylinder_wrap(p1, p2, C0, AX, R, smooth=True).length
        assert 0.0 <= exact - smooth <= BLEND_SCALE * math.log(2) + 1e-15
        worst = max(worst, exact - smooth)
    p2, points = special_points()
    # at the side switch both sides are equally long: the soft minimum is ln 2 scales below
    exact = cylinder_wrap(points["side switch"], p2, C0, AX, R)
    blended = cylinder_wrap(points["side switch"], p2, C0, AX, R, smooth=True)
    assert exact.length - blended.length == pytest.approx(BLEND_SCALE * math.log(2), rel=1e-9)
    print(f"\nsmooth mode: largest deviation {worst:.2e} m on random configurations")
