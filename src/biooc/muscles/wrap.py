"""The exact wrap of a muscle path around one cylinder, and the obstacle shapes of the muscle
paths, Maas (2014) sec. 6.2.2, eqs. (6.26)-(6.36), appendix D.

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

The shapes (:class:`Cylinder`, :class:`Sphere`) and the result (:class:`WrapResult`) are shared
by the elbow path of Table 6.2 (:mod:`biooc.muscles.elbow_path`) and the optimisation-based
reference path (:mod:`biooc.muscles.reference_path`).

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

SURFACE_RTOL = 1e-9
"""Relative tolerance on the distance of an insertion point from its cylinder's axis."""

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
        One of :data:`biooc.muscles.geometry.PATH_CASES`, or ``"optimised"`` for
        :func:`biooc.muscles.reference_path.reference_path`.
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
