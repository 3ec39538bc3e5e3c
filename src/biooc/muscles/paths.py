"""Muscle paths: straight line, exact cylinder wrap, two-cylinder elbow path and the
optimisation-based reference path, Maas (2014) sec. 6.2, eqs. (6.25)-(6.40), Tables 6.1-6.2.

Cylinder wrap. For an infinite cylinder (axis point ``c``, unit axis ``a``, radius ``r``), an
insertion ``p2`` on its surface and an origin ``p1`` outside, the shortest path that does not
enter the cylinder is either the straight line, or a straight segment tangent to the cylinder
followed by a helix (a surface geodesic) that ends at ``p2``, joined G1-continuously
(6.28)-(6.36). Unrolling the cylinder onto the tangent plane at the tangent point makes the
whole path one straight line, so with polar coordinates about the axis (``rho`` the distance
of ``p1`` from the axis, ``dphi`` the helix angle, ``dz`` the axial offset of ``p2`` from
``p1``)::

    beta = arccos(r / rho)                        tangent point at polar angle phi1 +- beta
    dphi = |phi2 - phi1| - beta                   (line if dphi <= 0)
    l    = sqrt((sqrt(rho^2 - r^2) + r dphi)^2 + dz^2)

which replaces the case analysis of appendix D (D.1)-(D.3) by one closed form. The wrap side
(about +a or -a) is the one on which ``p2`` lies less than pi from ``p1``, i.e. the sign of
``a . (w1 x w2)`` with ``w1, w2`` the radial parts of ``p1, p2``. The length is C1 across the
line/wrap transition (the helix has zero length there and the gradient of a shortest-path
length with respect to an end point is minus the unit tangent there). It has a kink where the
two wrap sides are equally long (``p1`` in the half plane through the axis opposite ``p2``);
``smooth=True`` replaces the minimum of the two side lengths by a soft minimum of length scale
:data:`BLEND_SCALE`, which is C1 everywhere outside the cylinder and deviates from the exact
length by at most ``BLEND_SCALE * ln 2``.

The elbow path follows Table 6.2 on two finite cylinders and a joint sphere: line, line-helix
on the forearm cylinder, helix-line on the upper-arm cylinder, else the candidate that
intersects the bodies least. Bodies are tested as in Table 6.1, with the distance to the
*clamped* axis segment, i.e. the finite cylinders are capsules.

Every function exists twice: numpy (returns :class:`WrapResult`) and CasADi (``*_sx``; SX or MX
in and out, ``casadi.if_else`` on the same case logic, finite first and second derivatives at
every configuration, including the case switches).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

BLEND_SCALE = 1e-3
"""Length scale (m) of the soft minimum over the two wrap sides in smooth mode."""

CONTACT_TOL = 1e-9
"""Penetration depth (m) up to which a straight part counts as touching, not intersecting."""

SURFACE_RTOL = 1e-9
"""Relative tolerance on the distance of an insertion point from its cylinder's axis."""

PENALTY_SLOPE = 50.0
"""Smooth elbow path: penalty length (m) per metre of penetration depth beyond the blend scale."""

PATH_CASES = ("line", "line-helix", "helix-line", "approx")
"""Case names; ``elbow_path_sx`` returns the index into this tuple as ``path_kind``."""

_TINY = 1e-300


@dataclass(frozen=True, eq=False)
class WrapResult:
    """A muscle path between two insertion points.

    Attributes
    ----------
    length : float
        Path length (m).
    direction_p1, direction_p2 : ndarray, shape (3,)
        Unit tangents at p1 and p2, each pointing along the path away from its end point (the
        directions in which a muscle tension pulls the bodies at p1 and p2), (6.27), (6.36),
        (6.40). In smooth mode the tension-weighted mean of the two sides (see
        :func:`cylinder_wrap`).
    case : str
        One of :data:`PATH_CASES`, or ``"optimised"`` for :func:`reference_path`.
    tangent_point : ndarray, shape (3,), or None
        The G1 transition point between the straight part and the helix (p2* of (6.30) or p1*
        of (6.37)); None for a straight line.
    wrap_angle : float
        Angle (rad) the helix turns about the cylinder axis; 0 for a straight line.
    nodes : ndarray, shape (n_nodes + 2, 3), or None
        Polyline of the reference path, end points included; None otherwise.
    converged : bool
        False if Ipopt did not converge (reference path only).
    """

    length: float
    direction_p1: np.ndarray
    direction_p2: np.ndarray
    case: str
    tangent_point: np.ndarray | None = None
    wrap_angle: float = 0.0
    nodes: np.ndarray | None = None
    converged: bool = True

    def reversed(self, case: str | None = None) -> WrapResult:
        """The same path traversed from p2 to p1."""
        return WrapResult(
            self.length,
            self.direction_p2,
            self.direction_p1,
            self.case if case is None else case,
            self.tangent_point,
            self.wrap_angle,
            None if self.nodes is None else self.nodes[::-1],
            self.converged,
        )


@dataclass(frozen=True, eq=False)
class Cylinder:
    """A finite cylinder: centre (m) on its axis, axis direction (normalised where used),
    radius (m) and half length (m) along the axis. Fields may be numbers or CasADi symbols."""

    center: Any
    axis: Any
    radius: Any
    half_length: Any


@dataclass(frozen=True, eq=False)
class Sphere:
    """A sphere (the joint body of Table 6.1): centre (m) and radius (m)."""

    center: Any
    radius: Any


# --------------------------------------------------------------------------- numpy


def _vec3(x, name: str) -> np.ndarray:
    v = np.asarray(x, dtype=float).reshape(-1)
    if v.shape != (3,):
        msg = f"{name} must be a 3-vector, got shape {np.shape(x)}"
        raise ValueError(msg)
    return v


def _dot(u, v) -> float:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _cross(u, v) -> tuple[float, float, float]:
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


def _lin(k1, u, k2=0.0, v=(0.0, 0.0, 0.0), k3=0.0, w=(0.0, 0.0, 0.0)):
    """k1 u + k2 v + k3 w for 3-tuples."""
    return (
        k1 * u[0] + k2 * v[0] + k3 * w[0],
        k1 * u[1] + k2 * v[1] + k3 * w[1],
        k1 * u[2] + k2 * v[2] + k3 * w[2],
    )


def _wrap(p1, p2, c, a, r, smooth=False, eps=BLEND_SCALE) -> WrapResult:
    """Exact cylinder wrap on validated 3-tuples; the twin of :func:`_wrap_sx`, in plain floats
    (small numpy arrays would cost ten times more)."""
    a = _lin(1 / math.sqrt(_dot(a, a)), a)
    v1, v2 = _lin(1, p1, -1, c), _lin(1, p2, -1, c)
    w1 = _lin(1, v1, -_dot(v1, a), a)
    w2 = _lin(1, v2, -_dot(v2, a), a)
    nw2 = math.sqrt(_dot(w2, w2))
    u2 = _lin(1 / nw2, w2)
    p2s = _lin(1, p2, r - nw2, u2)  # p2 projected radially onto the surface
    d = _lin(1, p2s, -1, p1)
    dist = math.sqrt(_dot(d, d))
    line_dir = np.array(d) / dist if dist > 0 else np.zeros(3)
    line = WrapResult(dist, line_dir, -line_dir, "line")
    rho2 = _dot(w1, w1)
    if rho2 <= r * r:
        return WrapResult(dist, line_dir, -line_dir, "approx")
    rho = math.sqrt(rho2)
    x, y = _dot(w1, u2), _dot(a, _cross(w1, u2))
    tlen = math.sqrt(rho2 - r * r)
    beta = math.atan2(tlen, r)
    ang = math.atan2(abs(y), x)
    dphi = ang - beta
    dz = _dot(d, a)
    e1 = _lin(1 / rho, w1)
    b1 = _cross(a, e1)
    t2 = _cross(a, u2)

    def side(sigma: float, phi: float) -> WrapResult:
        s = tlen + r * phi
        length = math.hypot(s, dz)
        t_tan = _lin(sigma * (r / rho), b1, -(tlen / rho), e1)
        d1 = _lin(s / length, t_tan, dz / length, a)
        d2 = _lin(-s * sigma / length, t2, -dz / length, a)
        tangent = _lin(1, p1, tlen, t_tan, dz * tlen / s, a)
        return WrapResult(length, np.array(d1), np.array(d2), "line-helix", np.array(tangent), phi)

    sigma = 1.0 if y >= 0 else -1.0
    near = side(sigma, dphi) if dphi > 0 else line
    if not smooth:
        return near
    far = side(-sigma, 2 * math.pi - ang - beta)
    e = math.exp(-(far.length - near.length) / eps)
    wn, wf = 1 / (1 + e), e / (1 + e)
    return WrapResult(
        near.length - eps * math.log1p(e),
        wn * near.direction_p1 + wf * far.direction_p1,
        wn * near.direction_p2 + wf * far.direction_p2,
        near.case,
        near.tangent_point,
        near.wrap_angle,
    )


def _tuple3(x, name: str) -> tuple[float, float, float]:
    v = np.asarray(x, dtype=float).ravel()
    if v.shape != (3,):
        msg = f"{name} must be a 3-vector, got shape {np.shape(x)}"
        raise ValueError(msg)
    return tuple(v.tolist())


def _check_on_surface(p, c, a, r: float, name: str) -> None:
    v = _lin(1, p, -1, c)
    rad = math.sqrt(max(_dot(v, v) - _dot(v, a) ** 2 / _dot(a, a), 0.0))
    if abs(rad - r) > SURFACE_RTOL * r:
        msg = (
            f"{name} must lie on the cylinder surface: its distance from the axis is "
            f"{rad:.12g} m, the radius is {r:.12g} m (relative tolerance {SURFACE_RTOL:g}); "
            "project it onto the surface or check the insertion point"
        )
        raise ValueError(msg)


def cylinder_wrap(
    p1, p2, center, axis, radius, *, smooth: bool = False, blend_scale: float = BLEND_SCALE
) -> WrapResult:
    """Shortest path from p1 to p2 around an infinite cylinder, Maas (2014) (6.27)-(6.36).

    Parameters
    ----------
    p1 : array_like, shape (3,)
        Origin (m), outside the cylinder.
    p2 : array_like, shape (3,)
        Insertion (m) on the cylinder surface.
    center : array_like, shape (3,)
        A point on the cylinder axis (m).
    axis : array_like, shape (3,)
        Axis direction (normalised here).
    radius : float
        Cylinder radius (m).
    smooth : bool
        Replace the minimum over the two wrap sides by a soft minimum of scale
        ``blend_scale`` (m): the length becomes C1 across the side switch and drops by at most
        ``blend_scale * ln 2`` below the exact length; the directions become the weighted
        means of the two sides, i.e. exactly minus the gradients of the blended length (their
        norm falls below 1 within a few ``blend_scale`` of the switch).

    Returns
    -------
    WrapResult
        Case ``"line"``, ``"line-helix"`` or, if p1 is inside the cylinder or on its axis,
        ``"approx"`` with the straight line (the optimiser may visit such points).

    Raises
    ------
    ValueError
        If p2 is not on the surface (relative tolerance :data:`SURFACE_RTOL`), the radius is not
        positive, the axis is zero, or an argument is not a 3-vector.

    References
    ----------
    Maas (2014), sec. 6.2.2, eqs. (6.26)-(6.36), appendix D.
    """
    p1, p2 = _tuple3(p1, "p1"), _tuple3(p2, "p2")
    c, a = _tuple3(center, "center"), _tuple3(axis, "axis")
    r = float(radius)
    if not r > 0:
        msg = f"cylinder radius must be positive, got {r} m"
        raise ValueError(msg)
    if not _dot(a, a) > 0:
        msg = "cylinder axis must be a non-zero vector"
        raise ValueError(msg)
    _check_on_surface(p2, c, a, r, "p2")
    return _wrap(p1, p2, c, a, r, smooth, blend_scale)


def _clamp01(t: float) -> float:
    return min(max(t, 0.0), 1.0)


def _segment_distance(p, q, s0, s1) -> float:
    """Distance between the segments [p, q] and [s0, s1] (s0 != s1), Table 6.1 in closed form."""
    d1, d2, w = q - p, s1 - s0, p - s0
    a, e, f, c, b = d1 @ d1, d2 @ d2, d2 @ w, d1 @ w, d1 @ d2
    denom = a * e - b * b
    if a <= _TINY:
        s, t = 0.0, _clamp01(f / e)
    else:
        s = _clamp01((b * f - c * e) / denom) if denom > 1e-14 * a * e else 0.0
        t = (b * s + f) / e
        if t < 0:
            s, t = _clamp01(-c / a), 0.0
        elif t > 1:
            s, t = _clamp01((b - c) / a), 1.0
    g = w + s * d1 - t * d2
    return math.sqrt(g @ g)


def _point_segment_distance(x, p, q) -> float:
    d = q - p
    dd = d @ d
    t = _clamp01((x - p) @ d / dd) if dd > _TINY else 0.0
    g = p + t * d - x
    return math.sqrt(g @ g)


def _axis_segment(cyl: Cylinder) -> tuple[np.ndarray, np.ndarray]:
    c, a = _vec3(cyl.center, "cylinder center"), _vec3(cyl.axis, "cylinder axis")
    h = float(cyl.half_length) * a / math.sqrt(a @ a)
    return c - h, c + h


def elbow_path(p1, p2, cyl1: Cylinder, cyl2: Cylinder, sphere: Sphere) -> WrapResult:
    """Muscle path over the elbow by the semi-analytical algorithm, Maas (2014) Table 6.2.

    Parameters
    ----------
    p1 : array_like, shape (3,)
        Origin (m) on the surface of ``cyl1`` (upper arm).
    p2 : array_like, shape (3,)
        Insertion (m) on the surface of ``cyl2`` (forearm).
    cyl1, cyl2 : Cylinder
        Bone cylinders; the wraps use them as infinite cylinders, the intersection test
        (Table 6.1) as capsules of their finite axis segments.
    sphere : Sphere
        Joint sphere.

    Returns
    -------
    WrapResult
        Case ``"line"`` (step 1, (6.27)), ``"line-helix"`` on ``cyl2`` (step 2, (6.35)-(6.36)),
        ``"helix-line"`` on ``cyl1`` (step 3, (6.39)-(6.40)) or ``"approx"`` (step 4: the
        candidate whose maximal penetration depth times straight-part length is least).

    Notes
    -----
    A straight part intersects a body if its penetration depth exceeds :data:`CONTACT_TOL`;
    for the cylinder an end point lies on, the radius is capped at that point's distance
    from the axis, so a path leaving the surface outwards never counts as intersecting.
    """
    p1, p2 = _vec3(p1, "p1"), _vec3(p2, "p2")
    ax1, ax2 = _axis_segment(cyl1), _axis_segment(cyl2)
    cj, rj = _vec3(sphere.center, "sphere center"), float(sphere.radius)
    for p, cyl, name in ((p1, cyl1, "p1 (on cyl1)"), (p2, cyl2, "p2 (on cyl2)")):
        _check_on_surface(
            p, _vec3(cyl.center, "center"), _vec3(cyl.axis, "axis"), float(cyl.radius), name
        )
    r1 = min(float(cyl1.radius), _point_segment_distance(p1, *ax1))
    r2 = min(float(cyl2.radius), _point_segment_distance(p2, *ax2))

    def depth(x, y, own1: bool, own2: bool) -> float:
        pen = rj - _point_segment_distance(cj, x, y)
        if own1:
            pen = max(pen, r1 - _segment_distance(x, y, *ax1))
        if own2:
            pen = max(pen, r2 - _segment_distance(x, y, *ax2))
        return pen

    d = p2 - p1
    n = math.sqrt(d @ d)
    u = d / n if n > 0 else np.zeros(3)
    line = WrapResult(n, u, -u, "line")
    pen0 = depth(p1, p2, True, True)
    if pen0 <= CONTACT_TOL:
        return line
    w2 = cylinder_wrap(p1, p2, cyl2.center, cyl2.axis, cyl2.radius)
    t2 = p2 if w2.tangent_point is None else w2.tangent_point
    pen2 = depth(p1, t2, True, False)
    if w2.case == "line-helix" and pen2 <= CONTACT_TOL:
        return w2
    w3 = cylinder_wrap(p2, p1, cyl1.center, cyl1.axis, cyl1.radius).reversed("helix-line")
    t3 = p1 if w3.tangent_point is None else w3.tangent_point
    pen3 = depth(t3, p2, False, True)
    if w3.wrap_angle > 0 and pen3 <= CONTACT_TOL:
        return w3
    scores = (
        pen0 * n,
        pen2 * math.sqrt((t2 - p1) @ (t2 - p1)),
        pen3 * math.sqrt((p2 - t3) @ (p2 - t3)),
    )
    best = (line, w2, w3)[int(np.argmin(scores))]
    return WrapResult(
        best.length,
        best.direction_p1,
        best.direction_p2,
        "approx",
        best.tangent_point,
        best.wrap_angle,
    )


# --------------------------------------------------------------------------- casadi


def _ca(x):
    """CasADi SX/MX pass through; numbers become DM (a column for vectors)."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return x
    return ca.DM(np.asarray(x, dtype=float))


def _safe(cond, x, fallback=1.0):
    """``x`` where ``cond`` holds, else ``fallback``: keeps sqrt/atan2/division of the branch
    that is not taken finite, so that no NaN reaches a value or a derivative."""
    return ca.if_else(cond, x, fallback)


def _norm(v):
    vv = ca.dot(v, v)
    return ca.if_else(vv > _TINY, ca.sqrt(_safe(vv > _TINY, vv)), 0.0)


def _wrap_sides_sx(p1, p2, c, a, r):
    """Both wrap sides of :func:`_wrap_sx`, each (length, d1, d2, tangent_point), the near
    one falling back to the line where it does not wrap, and (line, rho2, wraps, degenerate)."""
    a = a / ca.sqrt(ca.dot(a, a))
    v1, v2 = p1 - c, p2 - c
    w1 = v1 - ca.dot(v1, a) * a
    w2 = v2 - ca.dot(v2, a) * a
    nw2 = _norm(w2)
    u2 = w2 / _safe(nw2 > 0, nw2)
    p2s = p2 + (r - nw2) * u2
    d = p2s - p1
    dist = _norm(d)
    line_dir = d / _safe(dist > 0, dist)
    rho2 = ca.dot(w1, w1)
    deg = rho2 <= r * r
    outside = ca.logic_not(deg)
    rho = ca.sqrt(_safe(outside, rho2))
    x = _safe(outside, ca.dot(w1, u2))
    y = _safe(outside, ca.dot(a, ca.cross(w1, u2)), 0.0)
    tlen = ca.sqrt(_safe(outside, rho2 - r * r))
    beta = ca.atan2(tlen, r)
    ang = ca.atan2(ca.fabs(y), x)
    dphi = ang - beta
    dz = ca.dot(d, a)
    e1 = w1 / rho
    b1 = ca.cross(a, e1)
    t2 = ca.cross(a, u2)

    def side(sigma, phi):
        s = tlen + r * phi
        length = ca.sqrt(s * s + dz * dz)
        t_tan = sigma * (r / rho) * b1 - (tlen / rho) * e1
        d1 = (s * t_tan + dz * a) / length
        d2 = -(s * sigma * t2 + dz * a) / length
        tangent = p1 + tlen * t_tan + (dz * tlen / s) * a
        return length, d1, d2, tangent

    wraps = ca.logic_and(outside, dphi > 0)
    sigma = ca.if_else(y >= 0, 1.0, -1.0)
    line = (dist, line_dir, -line_dir, p2s)
    near = [
        ca.if_else(wraps, v, lv)
        for v, lv in zip(side(sigma, ca.fmax(dphi, 0.0)), line, strict=True)
    ]
    far = side(-sigma, 2 * ca.pi - ang - beta)
    return near, far, line, (rho2, r * dphi), wraps, deg


def _wrap_sx(p1, p2, c, a, r, smooth=False, eps=BLEND_SCALE):
    """Symbolic twin of :func:`_wrap`: (length, d1, d2, tangent_point, wraps, degenerate)."""
    near, far, line, _, wraps, deg = _wrap_sides_sx(p1, p2, c, a, r)
    length, d1, d2, tangent = near
    if smooth:
        fl, fd1, fd2, _ = far
        e = ca.exp(-(fl - length) / eps)
        wn, wf = 1 / (1 + e), e / (1 + e)
        smooth_length = length - eps * ca.log1p(e)
        length = ca.if_else(deg, line[0], smooth_length)
        d1 = ca.if_else(deg, line[1], wn * d1 + wf * fd1)
        d2 = ca.if_else(deg, line[2], wn * d2 + wf * fd2)
    return length, d1, d2, tangent, wraps, deg


def cylinder_wrap_sx(p1, p2, center, axis, radius, smooth=False, blend_scale=BLEND_SCALE):
    """Symbolic :func:`cylinder_wrap`: the same values, with exact derivatives.

    Parameters
    ----------
    p1, p2 : casadi.SX or casadi.MX, shape (3, 1)
        Origin and insertion (m); p2 is projected radially onto the surface (it is not
        checked: an optimiser's iterate may put it slightly off).
    center, axis : casadi expression or array_like, shape (3,)
        Point on the axis (m) and axis direction (normalised here).
    radius : casadi expression or float
        Cylinder radius (m).
    smooth : bool
        Soft minimum over the two wrap sides, see :func:`cylinder_wrap`.
    blend_scale : float
        Length scale (m) of the soft minimum.

    Returns
    -------
    length : casadi expression
        Path length (m), (6.27) or (6.35).
    direction_p1, direction_p2 : casadi expression, shape (3, 1)
        Tangents at p1 and p2 pointing along the path away from the end point, (6.36).

    Notes
    -----
    The line/wrap switch and the wrap side are ``casadi.if_else`` on the helix angle and on the
    sign of ``a . (w1 x w2)``; every square root, division and atan2 of a branch that is not
    taken gets a safe argument, so values, Jacobians and Hessians are finite everywhere
    (p1 on the axis, on the surface, at the transition, at the side switch).

    References
    ----------
    Maas (2014), sec. 6.2.2, eqs. (6.26)-(6.36).
    """
    length, d1, d2, *_ = _wrap_sx(
        _ca(p1), _ca(p2), _ca(center), _ca(axis), _ca(radius), smooth, blend_scale
    )
    return length, d1, d2


def _clamp01_sx(t):
    return ca.fmin(ca.fmax(t, 0.0), 1.0)


def _segment_distance_sx(p, q, s0, s1):
    """Symbolic :func:`_segment_distance` (if_else on the same clamping cases)."""
    d1, d2, w = q - p, s1 - s0, p - s0
    a, e, f, c, b = ca.dot(d1, d1), ca.dot(d2, d2), ca.dot(d2, w), ca.dot(d1, w), ca.dot(d1, d2)
    denom = a * e - b * b
    point = a <= _TINY
    a_s = _safe(ca.logic_not(point), a)
    skew = denom > 1e-14 * a * e
    s_free = ca.if_else(skew, _clamp01_sx((b * f - c * e) / _safe(skew, denom)), 0.0)
    t_free = (b * s_free + f) / e
    s = ca.if_else(
        t_free < 0,
        _clamp01_sx(-c / a_s),
        ca.if_else(t_free > 1, _clamp01_sx((b - c) / a_s), s_free),
    )
    t = ca.fmin(ca.fmax(t_free, 0.0), 1.0)
    s = ca.if_else(point, 0.0, s)
    t = ca.if_else(point, _clamp01_sx(f / e), t)
    return _norm(w + s * d1 - t * d2)


def _point_segment_distance_sx(x, p, q):
    d = q - p
    dd = ca.dot(d, d)
    t = ca.if_else(dd > _TINY, _clamp01_sx(ca.dot(x - p, d) / _safe(dd > _TINY, dd)), 0.0)
    return _norm(p + t * d - x)


def _axis_segment_sx(cyl: Cylinder):
    c, a = _ca(cyl.center), _ca(cyl.axis)
    h = _ca(cyl.half_length) * a / ca.sqrt(ca.dot(a, a))
    return c - h, c + h


def _ramp_sx(x):
    """C2 ramp: 0 for x <= 0, x^3 - x^4 / 2 on [0, 1], x - 1/2 beyond."""
    xc = _clamp01_sx(x)
    return ca.if_else(x >= 1, x - 0.5, xc**3 - xc**4 / 2)


def _smoothstep_sx(x):
    """C2 step: 0 for x <= 0, 1 for x >= 1."""
    xc = _clamp01_sx(x)
    return xc**3 * (10 - 15 * xc + 6 * xc**2)


def _elbow_smooth_sx(p1, p2, cyl1: Cylinder, cyl2: Cylinder, sphere: Sphere, eps):
    """Smooth mode of :func:`elbow_path_sx` (see its Notes)."""
    ax1, ax2 = _axis_segment_sx(cyl1), _axis_segment_sx(cyl2)
    cj, rj = _ca(sphere.center), _ca(sphere.radius)
    r1, r2 = _ca(cyl1.radius), _ca(cyl2.radius)

    def penalty(x, y, own1: bool, own2: bool):
        pens = [rj - _point_segment_distance_sx(cj, x, y)]
        if own1:
            pens.append(r1 - _segment_distance_sx(x, y, *ax1))
        if own2:
            pens.append(r2 - _segment_distance_sx(x, y, *ax2))
        return sum(PENALTY_SLOPE * eps * _ramp_sx(pen / eps) for pen in pens)

    d = p2 - p1
    n = _norm(d)
    u = d / _safe(n > 0, n)
    # (length, d1, d2, penalty, gate, case index)
    cands = [(n, u, -u, penalty(p1, p2, True, True), 1.0, 0)]
    for cyl, r, case in ((cyl2, r2, 1), (cyl1, r1, 2)):
        x, y = (p1, p2) if case == 1 else (p2, p1)
        near, far, _, (rho2, arc), _, _ = _wrap_sides_sx(x, y, _ca(cyl.center), _ca(cyl.axis), r)
        # off where the origin is inside the cylinder, and for the near side where it is
        # the line (already a candidate)
        outside = _smoothstep_sx((rho2 - r * r) / (2 * r * eps))
        for (length, dx, dy, tangent), gate in (
            (near, outside * _smoothstep_sx(arc / eps)),
            (far, outside),
        ):
            pen = (
                penalty(p1, tangent, True, False)
                if case == 1
                else penalty(tangent, p2, False, True)
            )
            d1, d2 = (dx, dy) if case == 1 else (dy, dx)
            cands.append((length, d1, d2, pen, gate, case))
    # costs of the candidates switched off replaced by the line's, so no exp overflows
    costs = [ca.if_else(c[4] > 0, c[0] + c[3], cands[0][0] + cands[0][3]) for c in cands]
    m = costs[0]
    for cost in costs[1:]:
        m = ca.fmin(m, cost)
    omega = [c[4] * ca.exp(-(cost - m) / eps) for c, cost in zip(cands, costs, strict=True)]
    total = sum(omega)
    w = [o / total for o in omega]
    # softmin of the penalised costs minus the weighted penalty: the weighted mean length
    # minus eps times the entropy of the weights
    length = m - eps * ca.log(total) - sum(wk * c[3] for wk, c in zip(w, cands, strict=True))
    d1 = sum(wk * c[1] for wk, c in zip(w, cands, strict=True))
    d2 = sum(wk * c[2] for wk, c in zip(w, cands, strict=True))
    touch = PENALTY_SLOPE * eps * _ramp_sx(CONTACT_TOL / eps)
    kind, best, intersects = cands[0][5], w[0], cands[0][3] > touch
    for wk, c in zip(w[1:], cands[1:], strict=True):
        better = wk > best
        kind = ca.if_else(better, c[5], kind)
        intersects = ca.if_else(better, c[3] > touch, intersects)
        best = ca.fmax(best, wk)
    return length, d1, d2, ca.if_else(intersects, 3, kind)


def elbow_path_sx(
    p1,
    p2,
    cyl1: Cylinder,
    cyl2: Cylinder,
    sphere: Sphere,
    smooth: bool = False,
    blend_scale: float = BLEND_SCALE,
):
    """Symbolic :func:`elbow_path`, Maas (2014) Table 6.2, with ``casadi.if_else`` on its cases.

    Parameters
    ----------
    p1, p2 : casadi.SX or casadi.MX, shape (3, 1)
        Origin on ``cyl1`` and insertion on ``cyl2`` (m).
    cyl1, cyl2 : Cylinder
        Fields numbers or CasADi expressions.
    sphere : Sphere
        Joint sphere.
    smooth : bool
        Replace the case logic by a soft minimum over penalised candidates (see Notes): the
        length becomes C1 in p1, p2 and the body data everywhere, across every case switch.
    blend_scale : float
        Length scale ``eps`` (m) of the soft minimum and of the penalty ramp (smooth mode).

    Returns
    -------
    length : casadi expression
        Path length (m).
    direction_p1, direction_p2 : casadi expression, shape (3, 1)
        Unit tangents at the end points, pointing along the path; in smooth mode their
        blend with the soft-minimum weights (norm below 1 where candidates mix).
    path_kind : casadi expression
        Index into :data:`PATH_CASES` (0 line, 1 line-helix, 2 helix-line, 3 approx); in
        smooth mode the case of the candidate with the largest weight, 3 if it intersects.

    Notes
    -----
    Exact mode: penetration depths (closed-form segment-to-segment distances with clamped
    parameters, Table 6.1) enter only the switch conditions, so the derivatives are those of
    the chosen case; the length jumps where the case changes between non-adjacent candidates.

    Smooth mode: five candidates ``k``, the line and both sides (near, far) of the line-helix
    on ``cyl2`` and of the helix-line on ``cyl1``, each with the length ``L_k`` of its exact
    geometry, a penalty ``P_k`` and a gate ``g_k``. ``P_k`` sums, over the bodies its straight
    part is tested against in exact mode (own cylinders with their full radius),
    ``K eps ramp(pen / eps)`` with ``pen`` the penetration depth, ``K`` =
    :data:`PENALTY_SLOPE` and ``ramp`` C2, zero for ``pen <= 0``, ``pen / eps - 1/2`` beyond
    ``eps``. ``g_k`` is a C2 step from 0 to 1, as the wrap's origin leaves its infinite
    cylinder (over ``eps``) and, for the near sides, as the helix grows to ``eps`` (before,
    the near side is the line). With the weights
    ``w_k = g_k exp(-(L_k + P_k) / eps) / sum_j g_j exp(-(L_j + P_j) / eps)``::

        length = softmin_eps(L_k + P_k) - sum_k w_k P_k = sum_k w_k L_k - eps H(w)

    (``H`` the entropy of the weights, at most ``ln 5``), so the length lies between
    ``min L_k - eps ln 5`` and ``max L_k`` even where every candidate intersects. Where the
    exact case is clearly valid (every shorter candidate penetrates by more than about
    ``eps / 2 + (dL + 20 eps) / K``, ``dL`` its length advantage, and the wrap's origin is
    more than ``eps`` outside its cylinder), ``|length - exact| <= eps ln 5`` (1.61 mm for
    ``eps`` = 1 mm; ``eps ln 2`` is reached at a wrap's side switch). The length is C1
    everywhere; C2 except at the line/wrap transitions (as in the exact wrap) and where an
    intersecting straight part's closest point to a body moves between an end and the
    interior. Its second derivative reaches about ``K^2 / (4 eps)`` in the narrow zones
    (about ``20 eps / K`` wide in penetration depth) where the exact length jumps. The
    directions are ``sum_k w_k d_k``: minus the gradient of the length where the weighted
    candidates do not intersect.
    """
    if smooth:
        return _elbow_smooth_sx(_ca(p1), _ca(p2), cyl1, cyl2, sphere, blend_scale)
    p1, p2 = _ca(p1), _ca(p2)
    ax1, ax2 = _axis_segment_sx(cyl1), _axis_segment_sx(cyl2)
    cj, rj = _ca(sphere.center), _ca(sphere.radius)
    r1 = ca.fmin(_ca(cyl1.radius), _point_segment_distance_sx(p1, *ax1))
    r2 = ca.fmin(_ca(cyl2.radius), _point_segment_distance_sx(p2, *ax2))

    def depth(x, y, own1: bool, own2: bool):
        pen = rj - _point_segment_distance_sx(cj, x, y)
        if own1:
            pen = ca.fmax(pen, r1 - _segment_distance_sx(x, y, *ax1))
        if own2:
            pen = ca.fmax(pen, r2 - _segment_distance_sx(x, y, *ax2))
        return pen

    d = p2 - p1
    n = _norm(d)
    u = d / _safe(n > 0, n)
    pen0 = depth(p1, p2, True, True)
    l2, a2, b2, t2, wraps2, _ = _wrap_sx(p1, p2, _ca(cyl2.center), _ca(cyl2.axis), _ca(cyl2.radius))
    pen2 = depth(p1, t2, True, False)
    l3, b3, a3, t3, wraps3, _ = _wrap_sx(p2, p1, _ca(cyl1.center), _ca(cyl1.axis), _ca(cyl1.radius))
    pen3 = depth(t3, p2, False, True)
    ok0 = pen0 <= CONTACT_TOL
    ok2 = ca.logic_and(wraps2, pen2 <= CONTACT_TOL)
    ok3 = ca.logic_and(wraps3, pen3 <= CONTACT_TOL)
    s0, s2, s3 = pen0 * n, pen2 * _norm(t2 - p1), pen3 * _norm(p2 - t3)
    best = ca.if_else(ca.logic_and(s0 <= s2, s0 <= s3), 0, ca.if_else(s2 <= s3, 1, 2))
    kind = ca.if_else(ok0, 0, ca.if_else(ok2, 1, ca.if_else(ok3, 2, 3)))
    chosen = ca.if_else(kind == 3, best, kind)
    out = []
    for line_value, v2, v3 in ((n, l2, l3), (u, a2, a3), (-u, b2, b3)):
        out.append(ca.if_else(chosen == 0, line_value, ca.if_else(chosen == 1, v2, v3)))
    return out[0], out[1], out[2], kind


def __getattr__(name: str):
    # reference_path moved to biooc.muscles.reference; imported lazily (that module imports
    # this one) so ``from biooc.muscles.paths import reference_path`` keeps working.
    if name == "reference_path":
        from biooc.muscles.reference import reference_path

        return reference_path
    msg = f"module {__name__!r} has no attribute {name!r}"
    raise AttributeError(msg)
