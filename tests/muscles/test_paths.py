"""Muscle paths, Maas (2014) sec. 6.2: the exact cylinder wrap against the Ipopt reference
(6.25), symbolic equals numeric, geometric invariants, the elbow cases of Table 6.2 and the
smooth mode."""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
import pytest

from biooc.muscles.paths import (
    BLEND_SCALE,
    PATH_CASES,
    Cylinder,
    Sphere,
    cylinder_wrap,
    cylinder_wrap_sx,
    elbow_path,
    elbow_path_sx,
    reference_path,
)
from biooc.muscles.paths_bench import WRAP_RADIUS, bench_cylinder_wrap, random_wrap_configurations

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


# ---------------------------------------------------------------- (a) against the reference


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
    assert seen == set(PATH_CASES)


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


# ---------------------------------------------------------------- speed


def test_cylinder_wrap_is_100_times_faster_than_the_reference():
    result = bench_cylinder_wrap(n=20)
    print(f"\ncylinder_wrap {result['numpy_us']:.1f} us, reference {result['reference_us']:.0f} us")
    assert result["speedup"] >= 100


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
    assert cases == set(PATH_CASES)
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
