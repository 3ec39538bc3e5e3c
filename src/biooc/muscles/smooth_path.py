"""Smooth elbow muscle path without case switches (beyond Maas (2014) sec. 6.2).

The semi-analytical path of Table 6.2 (``path: wrap``) chooses between cases, so its length
jumps where the chosen case changes and its derivatives are inaccurate there; the thesis names
this as the cause of slow convergence. This path has no cases. It is the straight line plus,
for each wrapping surface ``j`` on its own (the origin's and the insertion's bone cylinders
and the joint sphere), the *excess* of the shortest path around that surface over the line::

    l = |p2 - p1| + sum_j E_j(p1, p2),     E_j = l_j - |p2 - p1| >= 0

Each ``E_j`` is closed form, zero while the line clears the surface and C1 where the path
starts to touch it (a shortest path leaves a surface tangentially), so ``l`` is C1 everywhere,
C-infinity away from the contact onsets, and CasADi differentiates it exactly twice (it is a
plain SX expression: no extra unknowns, and the exact Hessian stays as cheap as for straight
lines). The path is exact wherever at most one surface is touched, which is the elbow's usual
case; where two are touched at once it overestimates the length by the overlap of the two
excesses (measured against the optimisation-based path (6.25) in
``tests/muscles/test_smooth_path.py``).

Sphere (centre c, radius r; end points at distances a, b from c, angle theta between them)::

    l = sqrt(a^2 - r^2) + sqrt(b^2 - r^2) + r (theta - acos(r/a) - acos(r/b))   (if > 0)

Cylinder (infinite, unit axis; radial distances rho_1, rho_2 >= r, axial offset dz, angle
phi between the radial parts), unrolled onto the plane::

    l = sqrt((sqrt(rho_1^2 - r^2) + sqrt(rho_2^2 - r^2) + r gamma)^2 + dz^2),
    gamma = phi - acos(r/rho_1) - acos(r/rho_2)                                 (if > 0)

on the side with ``phi`` = the angle between the radial parts or ``2 pi -`` that angle; the
two sides are joined by a soft minimum of scale :data:`SIDE_BLEND` (C-infinity, at most
``SIDE_BLEND ln 2`` short where they are equally long, i.e. where the shortest path flips
sides behind the bone). An end point inside a surface (which a scenario's check forbids for the
muscle's own bones) switches that surface off.

The force directions at origin and insertion are minus the gradients of ``l`` with respect to
the end points: unit vectors along the line and where one surface is touched, except where a
bone's excess fades out or a cylinder's two sides are blended, where they are weighted means
of unit vectors (in the shipped arm_lift optimum within 1.3 % of unit length).
"""

from __future__ import annotations

import casadi as ca

SIDE_BLEND = 1e-3
"""Length scale (m) of the soft minimum over the two sides of a cylinder."""

_TINY = 1e-30


def _norm(v):
    return ca.sqrt(ca.dot(v, v) + _TINY)


def _angle(u, v):
    """Angle in [0, pi] between u and v (atan2 of the cross and dot products)."""
    return ca.atan2(_norm(ca.cross(u, v)), ca.dot(u, v))


def _safe_sqrt(x):
    return ca.sqrt(ca.fmax(x, _TINY))


def sphere_excess(p1, p2, center, radius, line):
    """E of the sphere: the shortest path around it (the great circle in the plane of p1, p2
    and the centre) minus ``line`` = |p2 - p1|; 0 while the line clears it."""
    u, v = p1 - center, p2 - center
    a, b = _norm(u), _norm(v)
    outside = ca.logic_and(a > radius, b > radius)
    ra = ca.if_else(outside, radius / a, 0.5)
    rb = ca.if_else(outside, radius / b, 0.5)
    gamma = _angle(u, v) - ca.acos(ra) - ca.acos(rb)
    wrapped = _safe_sqrt(a * a - radius**2) + _safe_sqrt(b * b - radius**2) + radius * gamma
    return ca.if_else(ca.logic_and(outside, gamma > 0), wrapped - line, 0.0)


def _smoothstep(x):
    """C2 step: 0 for x <= 0, 1 for x >= 1."""
    xc = ca.fmin(ca.fmax(x, 0.0), 1.0)
    return xc**3 * (10 - 15 * xc + 6 * xc**2)


def cylinder_excess(p1, p2, center, axis, radius, line, half_length, blend=SIDE_BLEND):
    """E of a bone cylinder (``axis`` normalised here): the shorter of the two helical paths
    around its infinite cylinder, soft-minimised over the sides, minus ``line``; 0 while the
    line clears it. The bone ends ``half_length`` from ``center``: a side's excess fades out
    (C2, over one radius) as the middle of its helix reaches an end, where the joint sphere
    takes over."""
    a = axis / _norm(axis)
    v1, v2 = p1 - center, p2 - center
    z1, z2 = ca.dot(v1, a), ca.dot(v2, a)
    w1, w2 = v1 - z1 * a, v2 - z2 * a
    rho1, rho2 = _norm(w1), _norm(w2)
    outside = ca.logic_and(rho1 > radius, rho2 > radius)
    r1 = ca.if_else(outside, radius / rho1, 0.5)
    r2 = ca.if_else(outside, radius / rho2, 0.5)
    tangents = _safe_sqrt(rho1**2 - radius**2) + _safe_sqrt(rho2**2 - radius**2)
    beta = ca.acos(r1) + ca.acos(r2)
    dz = z2 - z1
    phi = _angle(w1, w2)

    t1 = _safe_sqrt(rho1**2 - radius**2)

    def excess(angle):
        gamma = angle - beta
        s = tangents + radius * gamma
        # axial position of the helix' middle (the unrolled path is straight)
        z_mid = z1 + dz * (t1 + radius * ca.fmax(gamma, 0.0) / 2) / s
        window = _smoothstep((half_length - ca.fabs(z_mid)) / radius)
        return ca.if_else(gamma > 0, window * (ca.sqrt(s * s + dz * dz) - line), 0.0)

    near, far = excess(phi), excess(2 * ca.pi - phi)
    low = ca.fmin(near, far)
    soft = low - blend * ca.log1p(ca.exp(-ca.fabs(near - far) / blend))
    # the soft minimum dips below 0 only where both sides are nearly free (phi near pi with
    # the line clear): keep E >= 0 there
    return ca.if_else(outside, ca.fmax(soft, 0.0), 0.0)


TOUCH_TOL = 1e-9
"""Excess (m) above which a surface counts as touched (``path_kind``)."""

_FUNCTIONS: dict[tuple[bool, bool, bool], ca.Function] = {}

SCREEN_RADIUS_FACTOR = 1.5
""":func:`screen_surfaces` tests the surfaces with radii this much larger."""


def smooth_path_function(active: tuple[bool, bool, bool] = (True, True, True)) -> ca.Function:
    """The smooth path as one SX function (built once per ``active``).

    Inputs p1, p2, the cylinders' axis centres, axes, radii and half lengths (c1, a1, r1, h1,
    c2, a2, r2, h2) and the sphere's centre and radius (cs, rs); outputs the length (m), the
    directions d1, d2 at p1, p2 along the path (``-dl/dp1``, ``-dl/dp2``) and the excesses
    (3,: cyl1, cyl2, sphere; m).

    ``active`` switches the surfaces' terms on (cyl1, cyl2, sphere); a muscle that can never
    touch a surface over its joint's range (:func:`screen_surfaces`) leaves it out, which
    keeps the NLP's expressions (and its Hessian) small."""
    key = tuple(bool(a) for a in active)
    if key not in _FUNCTIONS:
        p1, p2, c1, a1, c2, a2, cs = (
            ca.SX.sym(n, 3) for n in ("p1", "p2", "c1", "a1", "c2", "a2", "cs")
        )
        r1, r2, rs, h1, h2 = (ca.SX.sym(n) for n in ("r1", "r2", "rs", "h1", "h2"))
        line = _norm(p2 - p1)
        zero = ca.SX(0)
        e1 = cylinder_excess(p1, p2, c1, a1, r1, line, h1) if key[0] else zero
        e2 = cylinder_excess(p1, p2, c2, a2, r2, line, h2) if key[1] else zero
        e3 = sphere_excess(p1, p2, cs, rs, line) if key[2] else zero
        length = line + e1 + e2 + e3
        d1, d2 = -ca.gradient(length, p1), -ca.gradient(length, p2)
        _FUNCTIONS[key] = ca.Function(
            "smooth_elbow_path",
            [p1, p2, c1, a1, r1, h1, c2, a2, r2, h2, cs, rs],
            [length, d1, d2, ca.vertcat(e1, e2, e3)],
            ["p1", "p2", "c1", "a1", "r1", "h1", "c2", "a2", "r2", "h2", "cs", "rs"],
            ["length", "d1", "d2", "excess"],
        )
    return _FUNCTIONS[key]


def smooth_elbow_path(p1, p2, cyl1, cyl2, sphere, active=(True, True, True)):
    """Length (m), directions at p1 and p2, and the path case of the smooth path.

    ``cyl1``/``cyl2`` are the origin's and insertion's bone cylinders
    (:class:`~biooc.muscles.wrap.Cylinder`, infinite here), ``sphere`` the joint sphere
    (:class:`~biooc.muscles.wrap.Sphere`); entries are numbers or CasADi expressions.
    The case is an index into :data:`biooc.muscles.geometry.PATH_CASES`: 0 line, 1 the
    insertion's bone only (line-helix), 2 the origin's bone only (helix-line), 4 the sphere
    only, 5 more than one surface.
    """
    length, d1, d2, ex = smooth_path_function(active)(
        p1, p2, cyl1.center, cyl1.axis, cyl1.radius, cyl1.half_length,
        cyl2.center, cyl2.axis, cyl2.radius, cyl2.half_length, sphere.center, sphere.radius,
    )  # fmt: skip
    t1, t2, t3 = (ex[k] > TOUCH_TOL for k in range(3))
    count = t1 + t2 + t3
    kind = ca.if_else(
        count == 0, 0, ca.if_else(count > 1, 5, ca.if_else(t2, 1, ca.if_else(t1, 2, 4)))
    )
    return length, d1, d2, kind


def screen_surfaces(
    path_inputs, flexion, pronation, compile=None, memo=None
) -> list[tuple[bool, bool, bool]]:
    """Which surfaces each muscle can touch over a joint range.

    ``path_inputs(theta)`` maps the joint's two angles (rad) to a list, per muscle, of the
    inputs of :func:`smooth_path_function`; ``flexion``, ``pronation`` are the (lower, upper)
    bounds (rad). The surfaces are tested with radii enlarged by
    :data:`SCREEN_RADIUS_FACTOR` (but not beyond the nearer end point) on a 1-degree grid, so
    a surface that no grid point touches stays clear of the muscle in between as well (its
    clearance exceeds the path's motion between grid points). ``compile`` (a function to
    function, e.g. :func:`biooc.transcription.cache_compile.compiled_function`) compiles the
    grid function, whose 27,000 points of shelf's range took 0.74 s in CasADi's virtual
    machine. ``memo(fn, extra, compute, check)`` (e.g.
    :func:`biooc.transcription.cache_store.cached_value`) keeps the verdict of one grid
    function over one range. Returns the ``active`` flags per muscle."""
    import numpy as np

    theta = ca.SX.sym("theta", 2)
    fn = smooth_path_function()
    excess = []
    for args in path_inputs(theta):
        args = list(args)
        p1, p2 = args[0], args[1]
        for k, centre, axis in ((4, args[2], args[3]), (8, args[6], args[7]), (11, args[10], None)):
            # enlarged, but not beyond an end point (which would switch the surface off)
            ends = []
            for p in (p1, p2):
                rel = p - centre
                if axis is not None:
                    a = axis / _norm(axis)
                    rel = rel - ca.dot(rel, a) * a
                ends.append(_norm(rel))
            limit = 0.999 * ca.fmin(ends[0], ends[1])
            args[k] = ca.fmax(args[k], ca.fmin(SCREEN_RADIUS_FACTOR * args[k], limit))
        excess.append(fn(*args)[3])
    grid = ca.Function("excess_grid", [theta], [ca.horzcat(*excess)])
    n_m = len(excess)

    def compute() -> list[list[bool]]:
        fn = grid if compile is None else compile(grid)
        f = np.radians(np.arange(np.degrees(flexion[0]), np.degrees(flexion[1]) + 1.0, 1.0))
        p = np.radians(np.arange(np.degrees(pronation[0]), np.degrees(pronation[1]) + 1.0, 1.0))
        ff, pp = np.meshgrid(f, p, indexing="ij")
        pts = np.vstack([ff.ravel(), pp.ravel()])
        values = np.asarray(fn.map(pts.shape[1])(pts))  # (3, n_muscles * n_points)
        values = values.reshape(3, n_m, pts.shape[1], order="F")
        touched = (values > 0).any(axis=2)  # (3, n_muscles)
        return [[bool(t) for t in touched[:, k]] for k in range(n_m)]

    def check(value) -> bool:
        return (
            isinstance(value, list)
            and len(value) == n_m
            and all(isinstance(v, list) and len(v) == 3 for v in value)
            and all(isinstance(t, bool) for v in value for t in v)
        )

    ranges = [float(b).hex() for b in (*flexion, *pronation)]
    flags = compute() if memo is None else memo(grid, " ".join(ranges), compute, check)
    return [tuple(v) for v in flags]
