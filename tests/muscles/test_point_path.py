"""Paths through points with wrap surfaces (:mod:`biooc.muscles.point_path`) and the rigid
tendon of imported muscles (:func:`biooc.muscles.hill.fibre_kinematics`), checked against
independent computations: the thesis' cylinder wrap for an end on the surface, a numerical
shortest path over tangent points on the surface, finite differences."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import minimize

from biooc.muscles import hill
from biooc.muscles.point_path import (
    ANTIPODAL_BAND,
    ANTIPODAL_FLOOR,
    END_BAND,
    cylinder_excess,
    ellipsoid_excess,
    sphere_excess,
)
from biooc.muscles.wrap import cylinder_wrap

RNG = np.random.default_rng(18)


def _line(p1, p2):
    return float(np.linalg.norm(np.asarray(p2) - np.asarray(p1)))


def _numeric_cylinder(p1, p2, r, starts=16, sided=False):
    """Shortest path from p1 to p2 around the cylinder of radius r about the z axis,
    minimised numerically over two surface points (angle, height): straight, helix (the
    surface geodesic), straight, with each straight part leaving the surface outwards.
    ``sided``: the path that passes the +x side, for p1 at a positive and p2 at a negative
    angle about the axis (surface points at angles a1 in [0, pi] and a2 in [-pi, 0], the arc
    between them through angle 0, a1 - a2 long)."""
    rng = np.random.default_rng(1 if sided else 0)

    def points(x):
        a1, z1, a2, z2 = x
        return (np.array([r * math.cos(a1), r * math.sin(a1), z1]),
                np.array([r * math.cos(a2), r * math.sin(a2), z2]))  # fmt: skip

    def length(x):
        s1, s2 = points(x)
        d_phi = x[2] - x[0] if sided else math.remainder(x[2] - x[0], 2 * math.pi)
        return _line(p1, s1) + math.hypot(r * d_phi, x[3] - x[1]) + _line(s2, p2)

    def outward(x):
        s1, s2 = points(x)
        return [(p1 - s1)[:2] @ s1[:2] / r, (p2 - s2)[:2] @ s2[:2] / r]

    best = math.inf
    lo1, hi1, lo2, hi2 = (0, 3, -3, 0) if sided else (-3, 3, -3, 3)
    bounds = [(0.0, math.pi), (-0.1, 0.1), (-math.pi, 0.0), (-0.1, 0.1)] if sided else None
    for _ in range(starts):
        x0 = np.array([rng.uniform(lo1, hi1), rng.uniform(-0.04, 0.04),
                       rng.uniform(lo2, hi2), rng.uniform(-0.04, 0.04)])  # fmt: skip
        res = minimize(length, x0, method="SLSQP", bounds=bounds,
                       options={"ftol": 1e-14, "maxiter": 500},
                       constraints={"type": "ineq", "fun": outward})  # fmt: skip
        if res.success and min(outward(res.x)) > -1e-10:
            best = min(best, res.fun)
    return best


def test_cylinder_with_one_end_on_the_surface_equals_the_thesis_wrap():
    c, a, r = np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.02
    for _ in range(20):
        p1 = np.append(RNG.uniform(0.03, 0.08) * np.array([1.0, 0.0]), RNG.uniform(-0.05, 0.05))
        phi = RNG.uniform(0.5, 3.0)
        p2 = np.array([r * math.cos(phi), r * math.sin(phi), RNG.uniform(-0.05, 0.05)])
        ref = cylinder_wrap(p1, p2, c, a, r).length
        got = _line(p1, p2) + float(cylinder_excess(p1, p2, c, a, r))
        assert got == pytest.approx(ref, abs=1e-12)


def test_cylinder_between_free_points_is_the_shortest_path_around_it():
    r, wrapped = 0.016, 0
    for _ in range(8):
        ang = RNG.uniform(2.0, 3.1)
        p1 = np.array([0.05, 0.0, RNG.uniform(-0.04, 0.04)])
        p2 = RNG.uniform(0.03, 0.06) * np.array([math.cos(ang), math.sin(ang), 0.0])
        p2[2] = RNG.uniform(-0.04, 0.04)
        got = _line(p1, p2) + float(cylinder_excess(p1, p2, np.zeros(3), [0, 0, 1], r))
        if got == _line(p1, p2):
            continue  # the line misses the cylinder
        wrapped += 1
        numeric = _numeric_cylinder(p1, p2, r)
        assert got <= numeric + 1e-10  # no feasible path is shorter
        # exact but within the antipodal band, where the floor on sin shortens it by < r f
        tol = 1e-8 if math.cos(ang) > -(1 - ANTIPODAL_BAND) else 1e-8 + r * ANTIPODAL_FLOOR
        assert got == pytest.approx(numeric, abs=tol)
    assert wrapped >= 4


def test_sided_cylinder_is_the_shortest_path_round_its_side():
    """OpenSim's quadrant: a line that passes the cylinder on the far side from ``side`` is
    pulled round the near side (here the long way), one that clears it on that side is not
    wrapped, and the excess is continuous as the line sweeps across."""
    r, side, axis = 0.003, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]
    rng = np.random.default_rng(19)  # its own: the module's RNG feeds the tests below
    checked = 0
    for _ in range(6):
        a1, a2 = rng.uniform(1.8, 2.8), -rng.uniform(1.8, 2.8)  # both on the -x half
        p1 = rng.uniform(0.006, 0.02) * np.array([math.cos(a1), math.sin(a1), 0.0])
        p2 = rng.uniform(0.02, 0.1) * np.array([math.cos(a2), math.sin(a2), 0.0])
        p1[2], p2[2] = rng.uniform(-0.01, 0.01), rng.uniform(-0.05, 0.05)
        got = _line(p1, p2) + float(cylinder_excess(p1, p2, np.zeros(3), axis, r, side=side))
        numeric = _numeric_cylinder(p1, p2, r, sided=True)
        assert got == pytest.approx(numeric, abs=1e-9)
        # the short way round (through -x) is shorter: the side is what lengthens it
        assert float(cylinder_excess(p1, p2, np.zeros(3), axis, r)) < got - _line(p1, p2)
        checked += 1
    assert checked == 6
    # a line clear of the cylinder on its +x side: no wrap
    p1, p2 = np.array([0.01, 0.02, 0.0]), np.array([0.01, -0.03, 0.01])
    assert float(cylinder_excess(p1, p2, np.zeros(3), axis, r, side=side)) == 0.0
    # sweep the line across: from +x clear, through the cylinder, to -x clear
    values = []
    for x in np.linspace(0.01, -0.01, 401):
        q1, q2 = np.array([x, 0.02, 0.0]), np.array([x, -0.03, 0.01])
        values.append(float(cylinder_excess(q1, q2, np.zeros(3), axis, r, side=side)))
    values = np.array(values)
    assert values[0] == 0.0 and values[-1] > 0.0
    assert np.abs(np.diff(values)).max() < 1e-4  # 50 um steps of the line: no jump


def test_finite_cylinder_fades_as_its_tangent_points_pass_an_end():
    """With a length the excess is the infinite cylinder's while a tangent point lies within
    the ends (less half of END_BAND), zero once both lie beyond (plus half of it), and
    continuous and monotone between, as the path slides off the end (in z)."""
    r, length, axis = 0.016, 0.05, [0.0, 0.0, 1.0]
    p1 = np.array([0.05, 0.0, 0.0])
    p2 = np.array([-0.05, 0.01, 0.0])
    infinite = float(cylinder_excess(p1, p2, np.zeros(3), axis, r))
    assert infinite > 1e-3
    dz = ca.SX.sym("dz")  # both end points (and the path) shifted by dz
    shift = ca.vertcat(0.0, 0.0, dz)
    ex = cylinder_excess(p1 + shift, p2 + shift, np.zeros(3), axis, r, length=length)
    shifts = np.linspace(0.0, 0.04, 8001)
    values = np.asarray(ca.Function("ex", [dz], [ex]).map(len(shifts))(shifts)).ravel()
    assert values[0] == pytest.approx(infinite, abs=1e-15)
    assert values[-1] == 0.0
    assert np.all(np.diff(values) <= 1e-15)
    assert np.abs(np.diff(values)).max() < 0.1 * infinite  # 5 um steps: a fade, not a jump
    fading = np.flatnonzero((values > 0) & (values < infinite))
    assert len(fading) > 0 and (fading[-1] - fading[0] + 1) * 5e-6 <= END_BAND + 1e-5


def test_excess_vanishes_where_the_line_misses_and_grows_continuously():
    c, r = np.zeros(3), 0.02
    p1 = np.array([-0.1, 0.0, 0.0])
    values = []
    for y in np.linspace(-0.06, 0.06, 241):
        p2 = np.array([0.1, y, 0.01])
        values.append(float(sphere_excess(p1, p2, c, r)))
        u = (p2 - p1) / _line(p1, p2)
        miss = np.linalg.norm(np.cross(c - p1, u))  # distance of the line from the centre
        assert (values[-1] == 0.0) == (miss >= r)
    assert max(values) > 0.001
    assert np.max(np.abs(np.diff(values))) < 2e-4  # no jump on a 0.5 mm grid


def test_sphere_wrap_of_a_planar_case_is_tangents_plus_arc():
    r, d = 0.02, 0.05
    for y in (0.0, 0.004):  # through the centre (the antipode), and 4 mm off it
        p1, p2 = np.array([-d, y, 0.0]), np.array([d, y, 0.0])
        rho = math.hypot(d, y)
        t = math.sqrt(rho * rho - r * r)
        phi = math.pi - 2 * math.atan2(y, d)
        arc = r * (phi - 2 * math.acos(r / rho))
        exact = 2 * t + arc
        wrapped = _line(p1, p2) + float(sphere_excess(p1, p2, np.zeros(3), r))
        # the floor on sin(phi) shortens the antipode's arc by at most r f
        tol = r * ANTIPODAL_FLOOR if y == 0 else 1e-9
        assert wrapped == pytest.approx(exact, abs=tol)
        assert wrapped <= exact + 1e-15


def test_the_hessian_stays_bounded_where_the_line_passes_through_the_centre():
    """Without the floor the second derivatives grow like 1/(distance of the line from the
    centre) at the antipode (a conical point of the length): 1e15 and more in Ipopt."""
    x1, x2 = ca.SX.sym("x1", 3), ca.SX.sym("x2", 3)
    ex = sphere_excess(x1, x2, np.zeros(3), 0.02)
    hess = ca.Function("h", [x1, x2], [ca.hessian(ex, ca.vertcat(x1, x2))[0]])
    worst = 0.0
    for y in (1e-3, 1e-5, 1e-7, 1e-9, 0.0):
        h = np.asarray(hess([-0.05, y, 0.0], [0.05, y, 0.0]))
        assert np.all(np.isfinite(h))
        worst = max(worst, float(np.abs(h).max()))
    assert worst < 1e5  # 1/m; r / (|v|^2 f) = 8e3 for this geometry


def test_excess_gradient_is_finite_and_matches_differences():
    x1, x2 = ca.SX.sym("x1", 3), ca.SX.sym("x2", 3)
    ex = cylinder_excess(x1, x2, [0.001, 0.0, 0.0], [0.1, 0.2, 1.0], 0.016)
    f = ca.Function("f", [x1, x2], [ex, ca.gradient(ex, ca.vertcat(x1, x2))])
    h = 1e-6
    for _ in range(10):
        a = np.array([0.05, 0.01, 0.0]) + RNG.normal(0, 0.005, 3)
        b = np.array([-0.04, 0.02, 0.03]) + RNG.normal(0, 0.005, 3)
        _, g = f(a, b)
        x = np.concatenate([a, b])
        fd = [
            (float(f(*np.split(x + h * e, 2))[0]) - float(f(*np.split(x - h * e, 2))[0])) / (2 * h)
            for e in np.eye(6)
        ]
        assert np.all(np.isfinite(np.asarray(g)))
        assert np.asarray(g).ravel() == pytest.approx(fd, abs=1e-6)


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def test_ellipsoid_of_equal_semi_axes_is_the_sphere():
    c, r = np.array([0.01, -0.02, 0.005]), 0.02
    frame, wrapped = _rotation(RNG), 0
    for _ in range(20):
        p1 = c + RNG.normal(0, 0.04, 3)
        p2 = c - (p1 - c) * RNG.uniform(0.5, 1.5) + RNG.normal(0, 0.01, 3)
        sphere = float(sphere_excess(p1, p2, c, r))
        got = float(ellipsoid_excess(p1, p2, c, frame, [r, r, r]))
        u, v = p1 - c, p2 - c
        cos = u @ v / np.linalg.norm(u) / np.linalg.norm(v)
        # both floor sin near the antipode, each by at most r f (arc and tangent points differ)
        tol = 1e-12 if cos > -(1 - ANTIPODAL_BAND) else r * ANTIPODAL_FLOOR
        assert got == pytest.approx(sphere, abs=tol)
        wrapped += sphere > 0
    assert wrapped >= 3


def test_ellipsoid_wrap_is_the_shortest_path_in_the_central_plane():
    """Tangent points and the Gauss-Legendre arc against a numerical minimum over two points
    of the section through the centre and both ends (arc length by Simpson's rule)."""
    from scipy.integrate import simpson

    semi = np.array([0.035, 0.02, 0.02])
    frame, c, wrapped = _rotation(RNG), np.array([0.0, 0.01, -0.01]), 0
    for _ in range(8):
        v1 = RNG.normal(0, 1, 3) * 2 * semi
        v2 = -v1 * RNG.uniform(0.5, 1.5) + RNG.normal(0, 0.01, 3)
        p1, p2 = c + frame.T @ v1, c + frame.T @ v2
        got = _line(p1, p2) + float(ellipsoid_excess(p1, p2, c, frame, semi))
        if got == _line(p1, p2):
            continue
        wrapped += 1
        q1, q2 = v1 / semi, v2 / semi
        u = q1 / np.linalg.norm(q1)
        w = q2 - (q2 @ u) * u
        w /= np.linalg.norm(w)

        def point(t, u=u, w=w):
            return semi * (math.cos(t) * u + math.sin(t) * w)

        def length(x, v1=v1, v2=v2, point=point, u=u, w=w):
            t = np.linspace(x[0], x[1], 801)
            speed = np.linalg.norm(
                semi * (-np.sin(t)[:, None] * u + np.cos(t)[:, None] * w), axis=1
            )
            return (np.linalg.norm(v1 - point(x[0])) + simpson(speed, x=t)
                    + np.linalg.norm(v2 - point(x[1])))  # fmt: skip

        phi = math.atan2(np.linalg.norm(np.cross(q1, q2)), q1 @ q2)

        def outward(x, q1=q1, q2=q2, u=u, w=w):  # the straight parts leave the surface
            s1 = math.cos(x[0]) * u + math.sin(x[0]) * w
            s2 = math.cos(x[1]) * u + math.sin(x[1]) * w
            return [(q1 - s1) @ s1, (q2 - s2) @ s2, x[1] - x[0]]

        res = minimize(length, [0.3 * phi, 0.7 * phi], method="SLSQP",
                       constraints={"type": "ineq", "fun": outward},
                       options={"ftol": 1e-15, "maxiter": 500})  # fmt: skip
        assert got == pytest.approx(res.fun, abs=1e-9)
    assert wrapped >= 4


def test_ellipsoid_excess_is_continuous_with_a_gradient_matching_differences():
    semi, frame = [0.035, 0.02, 0.025], _rotation(RNG)
    x1, x2 = ca.SX.sym("x1", 3), ca.SX.sym("x2", 3)
    ex = ellipsoid_excess(x1, x2, np.zeros(3), frame, semi)
    f = ca.Function("f", [x1, x2], [ex, ca.gradient(ex, ca.vertcat(x1, x2))])
    ys = np.linspace(-0.08, 0.08, 321)
    ends = np.stack([np.full_like(ys, 0.1), ys, np.full_like(ys, 0.01)])
    values = np.asarray(f.map(len(ys))(np.tile([[-0.1], [0.0], [0.0]], len(ys)), ends)[0]).ravel()
    assert values.max() > 0.001 and values.min() == 0.0
    assert np.max(np.abs(np.diff(values))) < 2e-4  # no jump on a 0.5 mm grid
    h = 1e-6
    for y in (-0.03, -0.01, 0.0, 0.02):
        x = np.array([-0.1, 0.0, 0.0, 0.1, y, 0.01])
        _, g = f(*np.split(x, 2))
        fd = [
            (float(f(*np.split(x + h * e, 2))[0]) - float(f(*np.split(x - h * e, 2))[0])) / (2 * h)
            for e in np.eye(6)
        ]
        assert np.all(np.isfinite(np.asarray(g)))
        assert np.asarray(g).ravel() == pytest.approx(fd, abs=1e-6)


def test_ellipsoid_excess_fades_out_continuously_as_an_end_enters_the_surface():
    """OpenSim drops the wrap when an end point is inside; biooc's excess reaches 0 there
    without a jump (smootherstep over INSIDE_BAND of the scaled squared distance)."""
    semi, frame = np.array([0.025, 0.02, 0.02]), np.eye(3)
    x1 = ca.SX.sym("x1", 3)
    f = ca.Function("f", [x1], [ellipsoid_excess(x1, [0.05, 0.01, 0.0], np.zeros(3), frame, semi)])
    steps = []
    for n in (301, 3001):  # across the band and the surface (at x = -0.0245 m)
        xs = np.linspace(-0.0300, -0.0240, n)
        ends = np.stack([xs, np.full_like(xs, -0.004), np.zeros_like(xs)])
        values = np.asarray(f.map(n)(ends)).ravel()
        assert values[0] > 1e-3 and values[-1] == 0.0
        steps.append(np.max(np.abs(np.diff(values))))
    assert steps[1] < 0.15 * steps[0]  # the steps shrink with the grid: no jump


def test_rigid_tendon_fibre_kinematics():
    p = hill.MuscleParameters(name="m", l_opt=0.1, F_max=500.0, tendon_slack_length=0.2,
                              pennation_at_optimal=0.3)  # fmt: skip
    w = 0.1 * math.sin(0.3)
    l, v = 0.31, -0.2
    l_f, v_f, cos_a = (float(x) for x in hill.fibre_kinematics(l, v, p))
    assert l_f == pytest.approx(math.hypot(l - 0.2, w), rel=1e-14)
    assert cos_a == pytest.approx((l - 0.2) / l_f, rel=1e-14)
    h = 1e-7
    dl_f = (
        float(hill.fibre_kinematics(l + h, v, p)[0]) - float(hill.fibre_kinematics(l - h, v, p)[0])
    ) / (2 * h)
    assert v_f == pytest.approx(v * dl_f, rel=1e-7)
    # at l_opt along the fibre the pennation is the optimal one and fl = 1
    l_at_opt = 0.2 + 0.1 * math.cos(0.3)
    assert float(hill.fibre_kinematics(l_at_opt, 0.0, p)[2]) == pytest.approx(
        math.cos(0.3), rel=1e-13
    )
    force = float(hill.muscle_force(1.0, l_at_opt, 0.0, p))
    assert force == pytest.approx(500.0 * math.cos(0.3), rel=1e-12)


def test_without_tendon_the_thesis_muscle_is_unchanged():
    p = hill.ARM_MUSCLES["BIC"]
    for l in (0.25, 0.331, 0.4):
        l_f, v_f, cos_a = hill.fibre_kinematics(l, -0.1, p)
        assert float(l_f) == l and float(v_f) == -0.1 and cos_a == 1.0
