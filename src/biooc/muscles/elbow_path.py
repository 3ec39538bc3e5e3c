"""Two-cylinder-and-sphere elbow muscle path, Maas (2014) Tables 6.1-6.2.

The elbow path follows Table 6.2 on two finite cylinders and a joint sphere: line, line-helix
on the forearm cylinder, helix-line on the upper-arm cylinder, else the candidate that
intersects the bodies least. Bodies are tested as in Table 6.1, with the distance to the
*clamped* axis segment, i.e. the finite cylinders are capsules.

``smooth=True`` is a soft minimum over the candidates of the same cases (kept as a library
function and tested); the scenarios' ``path: smooth`` is the case-free path of
:mod:`biooc.muscles.smooth_path` instead, which converges where this blend did not.

Built on the single-cylinder wraps of :mod:`biooc.muscles.wrap`. Both exist as numpy (returns
:class:`~biooc.muscles.wrap.WrapResult`) and CasADi (``elbow_path_sx``; SX or MX in and out,
``casadi.if_else`` on the same case logic). The case names are the first four of
:data:`biooc.muscles.geometry.PATH_CASES`.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from biooc.muscles.wrap import (
    _TINY,
    BLEND_SCALE,
    Cylinder,
    Sphere,
    WrapResult,
    _ca,
    _check_on_surface,
    _norm,
    _safe,
    _vec3,
    _wrap_sides_sx,
    _wrap_sx,
    cylinder_wrap,
)

CONTACT_TOL = 1e-9
"""Penetration depth (m) up to which a straight part counts as touching, not intersecting."""

PENALTY_SLOPE = 50.0
"""Smooth elbow path: penalty length (m) per metre of penetration depth beyond the blend scale."""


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
    path_case : casadi expression
        Index into :data:`biooc.muscles.geometry.PATH_CASES` (0 line, 1 line-helix,
        2 helix-line, 3 approx); in smooth mode the case of the candidate with the largest
        weight, 3 if it intersects.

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
