"""Muscle paths through fixed points with wrap surfaces (OpenSim's GeometryPath subset).

The path is the polyline ``x_0, ..., x_{n-1}`` (origin, via points, insertion). A wrap
surface assigned to the segments ``[x_k, x_k+1]`` of a range lengthens a segment whose
straight line would enter it to the shortest path around it, between the two free end
points; the path length is the polyline length plus the excess of every (surface, segment)
pair. Closed forms (``rho_i`` the distances of the end points from the axis or the centre,
``t_i = sqrt(rho_i^2 - r^2)`` the tangent lengths, ``beta_i = arccos(r / rho_i)``, ``phi`` the
angle between the end points about the axis or the centre):

* cylinder (axis ``a``): ``theta = phi - beta_1 - beta_2`` (the short way round);
  if ``theta > 0``, ``l = sqrt((t_1 + r theta + t_2)^2 + dz^2)``, ``dz`` the axial distance:
  unrolled, tangent lines and helix are one straight line;
* sphere: in the plane through the centre and both points, ``l = t_1 + r theta + t_2``;
* ellipsoid (semi-axes ``a`` along the unit axes of its frame): scaled by ``1/a`` in its
  frame it is the unit sphere, and the scaling keeps lines, planes through the centre and
  tangency. The path lies in the plane through the centre and both points (OpenSim's wrap is
  planar too, through a surface point near the line instead of the centre): tangent points
  from the unit-sphere construction scaled back, the arc of the central section between
  them, ``int |a * (-sin t u + cos t w)| dt`` over the sphere angle ``t`` (``u, w`` an
  orthonormal basis of the scaled plane), by :data:`ARC_NODES`-point Gauss-Legendre. Its
  excess is C2: it rises from the onset over :data:`ONSET_RAD` and fades out as an end point
  reaches the surface (:data:`INSIDE_BAND`), where OpenSim drops the wrap at once.

Otherwise (or with an end point inside) the segment is straight. Both are C1 across the
straight/wrapped transition (the arc has zero length there and the tangents match), and the
excess is zero on the straight side, so every derivative exists where ``theta != 0``.

A cylinder's ``side`` (OpenSim's quadrant) makes the path go round that side: the angle
between the end points is measured through it (the long way where the line passes the
other side), and a cylinder's ``length`` fades its wrap out where OpenSim's tangent points
(:func:`_opensim_tangent_z`) pass its ends (:data:`END_BAND`; OpenSim drops it at once). A
sphere standing in for an ellipsoid fades out as an end point enters the ellipsoid
(:data:`INSIDE_BAND`), as OpenSim drops the ellipsoid's wrap.

Differences from OpenSim (measured in the arm26 reference table, see the README): the
fades replace OpenSim's jumps; an ellipsoid's quadrant is not imposed: the path takes the
short way round, which is also OpenSim's choice for quadrant ``all`` and when the straight
line intersects; the ellipsoid's plane contains the centre, which is ill-conditioned where
the line passes within a fraction of a millimetre of the centre (OpenSim's own plane jumps
there); near the antipode the wrap angle's sin is floored (:data:`ANTIPODAL_FLOOR`); a
segment carries the excess of every surface assigned to it, where OpenSim inserts the wrap
points of one surface before it wraps the next.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise

import casadi as ca
import numpy as np

from biooc.mechanics.bodies import body_vector
from biooc.mechanics.chain import Chain
from biooc.muscles.geometry import PATH_CASES, PathKind
from biooc.muscles.wrap import _ca, _safe

_TINY = 1e-30
SURFACE_RTOL = 1e-9
"""Relative tolerance on the squared radius within which an end point lies on a surface."""
ARC_NODES = 16
"""Gauss-Legendre nodes of an ellipsoid's arc length (exact to round-off for the arm26
ellipsoids, semi-axes ratio 1.75: the integrand is analytic in the angle)."""
_GL_X, _GL_W = np.polynomial.legendre.leggauss(ARC_NODES)
ONSET_RAD = 0.05
"""rad: an ellipsoid's excess rises from 0 over this wrap angle (in the scaled sphere) times
a smootherstep, so that the length is C2 where the wrap starts (the Hessian Ipopt uses stays
continuous); the excess there is below 0.01 mm for arm26's ellipsoids."""
INSIDE_BAND = 0.02
"""An ellipsoid's excess fades out (smootherstep) as an end point's scaled squared distance
from the centre falls from 1 + INSIDE_BAND to 1 (the surface), where OpenSim drops the wrap
at once: arm26's BIClong over r_shoulder_elev 29.2 to 31.27 deg (OpenSim's -1.7 mm step)."""


ANTIPODAL_FLOOR = 1e-3
"""Floor on sin(angle) (relative) in the wrap angle between the end points about a sphere's
centre or a cylinder's axis, near the antipode. Where the end points lie opposite each other
(angle pi) the shortest path is not unique and its length has a conical point: ``sin`` falls
to 0 with the distance of the line from the centre, and the exact Hessian grows without bound.
With the floor the angle is
``atan2(sqrt(s^2 + f^2 w |u|^2 |v|^2), u.v)``, ``w`` a smootherstep from 0 at ``cos = -(1 -
ANTIPODAL_BAND)`` to 1 at ``cos = -1``: exact outside the band (within 8.1 deg of pi), at most
``f`` rad (``r f``, 0.02 mm for arm26's 20 mm humeral head) short at the antipode, smooth,
and the Hessian bounded (about ``r / (|v|^2 f)``)."""
ANTIPODAL_BAND = 0.01
"""Width (in cos) of the band below the antipode where :data:`ANTIPODAL_FLOOR` acts."""
END_BAND = 2e-4
"""m: a cylinder of finite length (OpenSim's ``length``) wraps while one of the two tangent
points lies within its ends; OpenSim drops the wrap at once when both pass an end (arm26's
TRIlong: +1.9 mm at r_shoulder_elev 41.61 deg, where TRIlongglen starts to wrap). biooc's
excess fades out (smootherstep, C2) as the nearer tangent point's axial distance from the
centre grows from ``length/2 - END_BAND/2`` to ``length/2 + END_BAND/2``: for TRIlongglen,
whose tangent point moves 0.094 mm per degree of shoulder elevation there, 40.6 to 42.6 deg."""


def _angle(u, v):
    """Angle in [0, pi] between two vectors (atan2 form, accurate near 0 and pi), with
    ``sin`` floored near pi (see :data:`ANTIPODAL_FLOOR`)."""
    c = ca.cross(u, v)
    dot = ca.dot(u, v)
    uv2 = ca.dot(u, u) * ca.dot(v, v)
    cos = dot / ca.sqrt(_safe(uv2 > _TINY, uv2, 1.0))
    near = _smootherstep((-cos - (1 - ANTIPODAL_BAND)) / ANTIPODAL_BAND)
    s2 = ca.dot(c, c) + ANTIPODAL_FLOOR * ANTIPODAL_FLOOR * uv2 * near
    return ca.atan2(ca.sqrt(_safe(s2 > _TINY, s2, _TINY)), dot)


def _parts(p1, p2, c, r, axis=None, side=None):
    """The pieces of a wrap of segment p1-p2 over a sphere (``axis is None``) or a cylinder
    (CasADi): radial parts ``w``, tangent lengths ``t``, tangent angles ``beta``, the angle
    ``phi`` between the end points (through ``side`` if given) and, for a cylinder, the unit
    axis ``a``, the axial offset ``dz`` and the in-plane direction ``sd`` from which the end
    points' ``alphas`` are measured."""
    v1, v2 = p1 - c, p2 - c
    out = {"v1": v1, "v2": v2, "dz": 0.0}
    if axis is not None:
        a = axis / ca.sqrt(ca.dot(axis, axis))
        out["a"], out["dz"] = a, ca.dot(p2 - p1, a)
        w1, w2 = v1 - ca.dot(v1, a) * a, v2 - ca.dot(v2, a) * a
    else:
        w1, w2 = v1, v2
    rho1_2, rho2_2 = ca.dot(w1, w1), ca.dot(w2, w2)
    # an end point on the surface (to round-off) counts as outside, with tangent length 0
    r2_in = r * r * (1 - SURFACE_RTOL)
    out["outside"] = ca.logic_and(rho1_2 > r2_in, rho2_2 > r2_in)
    e1, e2 = rho1_2 - r * r, rho2_2 - r * r
    t1 = ca.if_else(e1 > _TINY, ca.sqrt(_safe(e1 > _TINY, e1)), 0.0)
    t2 = ca.if_else(e2 > _TINY, ca.sqrt(_safe(e2 > _TINY, e2)), 0.0)
    out["t"] = (t1, t2)
    out["beta"] = (ca.atan2(t1, r), ca.atan2(t2, r))
    if axis is not None:
        if side is None:  # angles from p1's radial direction: the short way round
            sd = w1 / ca.sqrt(_safe(rho1_2 > _TINY, rho1_2, 1.0))
        else:
            sd = side - ca.dot(side, a) * a
            sd = sd / ca.sqrt(ca.dot(sd, sd))
        # the end points' angles about the axis from sd, in (-pi, pi]: the arc between them
        # through sd spans their difference
        e = ca.cross(a, sd)
        out["sd"] = sd
        out["alphas"] = tuple(ca.atan2(ca.dot(w, e), ca.dot(w, sd)) for w in (w1, w2))
    if side is None:
        out["phi"] = _angle(w1, w2)
    else:
        out["phi"] = ca.fabs(out["alphas"][1] - out["alphas"][0])
    return out


def _excess(p1, p2, c, r, axis=None, side=None, half_length=None):
    """Excess length (m) of the wrap of segment p1-p2 over a sphere (``axis is None``) or a
    cylinder, and whether it wraps (CasADi). A cylinder with a ``side`` (a direction normal to
    its axis) is wrapped on that side (the angle between the end points measured through it);
    one with a ``half_length`` fades out as both tangent points pass its ends
    (:data:`END_BAND`, :func:`_opensim_tangent_z`)."""
    w = _parts(p1, p2, c, r, axis, side)
    (t1, t2), (beta1, beta2), dz = w["t"], w["beta"], w["dz"]
    theta = w["phi"] - beta1 - beta2
    wraps = ca.logic_and(w["outside"], theta > 0)
    h = t1 + t2 + r * ca.fmax(theta, 0.0)
    length = h if axis is None else ca.sqrt(h * h + dz * dz)
    d = p2 - p1
    dd = ca.dot(d, d)
    excess = length - ca.sqrt(_safe(dd > _TINY, dd, _TINY))
    if half_length is not None:
        window = 1.0
        for z in _opensim_tangent_z(w, r):
            window = window * (
                1 - _smootherstep((half_length + END_BAND / 2 - ca.fabs(z)) / END_BAND)
            )
        window = 1 - window
        excess = excess * window
        wraps = ca.logic_and(wraps, window > 0)
    return ca.if_else(wraps, excess, 0.0), wraps


def cylinder_wrap_terms(p1, p2, center, axis, radius, side=None):
    """(wrap angle, m, m) of segment p1-p2 about a cylinder: the angle ``phi - beta_1 -
    beta_2`` of its arc (the path wraps where it is positive) and the smaller and the larger
    axial distance of OpenSim's two tangent points from the centre
    (:func:`_opensim_tangent_z`); CasADi."""
    w = _parts(_ca(p1), _ca(p2), _ca(center), radius, _ca(axis), side)
    z1, z2 = (ca.fabs(z) for z in _opensim_tangent_z(w, radius))
    return w["phi"] - w["beta"][0] - w["beta"][1], ca.fmin(z1, z2), ca.fmax(z1, z2)


def _opensim_tangent_z(w: dict, r):
    """Axial positions (m, from the centre) of the tangent points by which OpenSim's
    ``WrapCylinder::wrapLine`` decides that a cylinder of finite length wraps: the tangent
    points from each end point in its plane normal to the axis (at angles ``alpha_i -+
    beta_i`` from ``sd``, on the way from end point 1 to 2), slid along the axis into the plane
    through both end points and an apex on the cylinder (at the axis point nearest the line
    point ``p1 + rho_1 / (rho_1 + rho_2) (p2 - p1)``, on the path's side). ``w``: the pieces
    of :func:`_parts` (CasADi)."""
    v1, v2, a, sd, alphas, betas = w["v1"], w["v2"], w["a"], w["sd"], w["alphas"], w["beta"]
    e = ca.cross(a, sd)
    z1, z2 = ca.dot(v1, a), ca.dot(v2, a)
    w1, w2 = v1 - z1 * a, v2 - z2 * a
    way = ca.sign(alphas[1] - alphas[0])
    taus = (alphas[0] + way * betas[0], alphas[1] - way * betas[1])
    radial = [ca.cos(t) * sd + ca.sin(t) * e for t in taus]
    mid = radial[0] + radial[1]
    rho1, rho2 = ca.sqrt(ca.dot(w1, w1)), ca.sqrt(ca.dot(w2, w2))
    m = v1 + rho1 / _safe(rho1 + rho2 > _TINY, rho1 + rho2, 1.0) * (v2 - v1)
    axis_point = ca.dot(m, a) * a
    n = ca.cross(v1 - axis_point, v2 - axis_point)
    vert = ca.cross(a, n)
    vv = ca.dot(vert, vert)
    vert = vert / ca.sqrt(_safe(vv > _TINY, vv, 1.0))
    apex = axis_point + r * ca.sign(ca.dot(vert, mid)) * vert
    normal = ca.cross(v1 - apex, v2 - apex)
    an = ca.dot(a, normal)
    an = _safe(ca.fabs(an) > _TINY, an, 1.0)
    return (
        z1 + ca.dot(w1 - r * radial[0], normal) / an,
        z2 + ca.dot(w2 - r * radial[1], normal) / an,
    )


def _ellipsoid_excess(p1, p2, c, frame, semi):
    """Excess length (m) of the wrap of segment p1-p2 over an ellipsoid (``frame``: 3 x 3,
    rows the unit axes in global components; ``semi``: the semi-axes, m), and whether it
    wraps (CasADi). See the module docstring."""
    a = ca.DM(np.asarray(semi, float).reshape(3, 1))
    v1, v2 = ca.mtimes(frame, p1 - c), ca.mtimes(frame, p2 - c)
    q1, q2 = v1 / a, v2 / a
    r1_2, r2_2 = ca.dot(q1, q1), ca.dot(q2, q2)
    outside = ca.logic_and(r1_2 > 1 + SURFACE_RTOL, r2_2 > 1 + SURFACE_RTOL)
    r1 = ca.sqrt(_safe(r1_2 > _TINY, r1_2, 1.0))
    u = q1 / r1
    perp = q2 - ca.dot(q2, u) * u
    pp = ca.dot(perp, perp)
    w = perp / ca.sqrt(_safe(pp > _TINY, pp, 1.0))
    e1, e2 = r1_2 - 1, r2_2 - 1
    beta1 = ca.atan2(ca.sqrt(_safe(e1 > _TINY, e1)), 1.0)
    beta2 = ca.atan2(ca.sqrt(_safe(e2 > _TINY, e2)), 1.0)
    phi = _angle(q1, q2)
    theta = phi - beta1 - beta2
    wraps = ca.logic_and(ca.logic_and(outside, theta > 0), pp > _TINY)
    t0, t1 = beta1, phi - beta2
    x1 = a * (ca.cos(t0) * u + ca.sin(t0) * w)
    x2 = a * (ca.cos(t1) * u + ca.sin(t1) * w)
    arc = 0
    for xk, wk in zip(_GL_X, _GL_W, strict=True):
        t = 0.5 * (t0 + t1) + 0.5 * theta * float(xk)
        tangent = a * (-ca.sin(t) * u + ca.cos(t) * w)
        arc = arc + float(wk) * ca.sqrt(ca.dot(tangent, tangent))
    arc = 0.5 * ca.fmax(theta, 0.0) * arc
    d1, d2 = v1 - x1, v2 - x2
    l1 = ca.sqrt(_safe(ca.dot(d1, d1) > _TINY, ca.dot(d1, d1), _TINY))
    l2 = ca.sqrt(_safe(ca.dot(d2, d2) > _TINY, ca.dot(d2, d2), _TINY))
    d = p2 - p1
    dd = ca.dot(d, d)
    line = ca.sqrt(_safe(dd > _TINY, dd, _TINY))
    # C2 where the wrap starts (theta = 0) and where an end point reaches the surface (OpenSim
    # drops the wrap there, a jump): the excess times smootherstep ramps
    ramp = _smootherstep(theta / ONSET_RAD) * _entering(r1_2) * _entering(r2_2)
    return ca.if_else(wraps, (l1 + arc + l2 - line) * ramp, 0.0), wraps


def _entering(r2):
    """The fade of an ellipsoid's wrap (:data:`INSIDE_BAND`) as an end point whose scaled
    squared distance from the centre is ``r2`` enters it: 1 outside the band, 0 inside."""
    return _smootherstep((r2 - 1) / INSIDE_BAND)


def _smootherstep(x):
    """0 for x <= 0, 1 for x >= 1, C2 between (6 s^5 - 15 s^4 + 10 s^3)."""
    s = ca.fmin(ca.fmax(x, 0.0), 1.0)
    return s * s * s * (10 - 15 * s + 6 * s * s)


def surface_excess(surface: WrapSurface, p1, p2, center, orientation, side=None):
    """Excess (m) of segment p1-p2 over ``surface`` placed at ``center`` with
    ``orientation`` (a cylinder's axis, an ellipsoid's frame, None for a sphere) and a
    cylinder's ``side`` (global components, as :meth:`WrapSurface.at` and
    :meth:`WrapSurface.side_at` give them), and whether it wraps (CasADi)."""
    if surface.semi_axes is not None:
        return _ellipsoid_excess(p1, p2, center, orientation, surface.semi_axes)
    if surface.axis is None:
        ex, wraps = _excess(p1, p2, center, surface.radius)
        if surface.inside_semi_axes is not None:
            a = ca.DM(np.asarray(surface.inside_semi_axes, float).reshape(3, 1))
            for p in (p1, p2):
                u = ca.mtimes(orientation, p - center) / a
                ex = ex * _entering(ca.dot(u, u))
        return ex, wraps
    half = None if surface.length is None else 0.5 * surface.length
    return _excess(p1, p2, center, surface.radius, orientation, side, half)


def ellipsoid_excess(p1, p2, center, frame, semi_axes):
    """Excess (m) of the path from p1 to p2 around an ellipsoid (``frame`` rows: its unit
    axes; ``semi_axes`` m) over the straight segment (0 if the segment does not enter it);
    CasADi in and out."""
    return _ellipsoid_excess(_ca(p1), _ca(p2), _ca(center), ca.DM(frame), semi_axes)[0]


def cylinder_excess(p1, p2, center, axis, radius, side=None, length=None):
    """Excess (m) of the shortest path from p1 to p2 around an infinite cylinder over the
    straight segment (0 if the segment does not enter it), or of the path on ``side`` of it,
    or around a cylinder of finite ``length`` (m); CasADi in and out."""
    side = None if side is None else _ca(side)
    half = None if length is None else 0.5 * length
    return _excess(_ca(p1), _ca(p2), _ca(center), radius, _ca(axis), side, half)[0]


def sphere_excess(p1, p2, center, radius):
    """Excess (m) of the shortest path from p1 to p2 around a sphere over the straight
    segment (0 if the segment does not enter it); CasADi in and out."""
    return _excess(_ca(p1), _ca(p2), _ca(center), radius)[0]


@dataclass(frozen=True)
class PathPoint:
    """A point (m) fixed on a body, in its directors from its mass centre, or a global point
    on ``'ground'``."""

    body: str
    point: np.ndarray

    def position(self, chain: Chain, q):
        if self.body == "ground":
            return ca.DM(self.point)
        return chain.body_point(q, self.body, self.point)


@dataclass(frozen=True)
class WrapSurface:
    """A cylinder (``axis`` set; of finite ``length``, m, if set; wrapped on ``side`` if
    set, a direction normal to the axis), sphere, or ellipsoid (``semi_axes`` and ``frame``
    set: the semi-axes, m, along the rows of ``frame``, unit vectors) fixed on a body (or
    ground): centre (m), axis, side and frame in the body's directors, radius (m; an
    ellipsoid's is its largest semi-axis, a bound for the screening). A sphere that stands in
    for an ellipsoid (``inside_semi_axes`` and ``frame``: that ellipsoid) fades its wrap out
    as an end point enters the ellipsoid, as :func:`_ellipsoid_excess` does
    (:data:`INSIDE_BAND`), where OpenSim drops the wrap."""

    name: str
    body: str
    center: np.ndarray
    radius: float
    axis: np.ndarray | None = None
    semi_axes: np.ndarray | None = None
    frame: np.ndarray | None = None
    side: np.ndarray | None = None
    length: float | None = None
    inside_semi_axes: np.ndarray | None = None

    def side_at(self, chain: Chain, q):
        """A cylinder's side in global components (None if it has none)."""
        if self.side is None:
            return None
        if self.body == "ground":
            return ca.DM(self.side)
        return body_vector(chain.body_q(q, self.body), self.side)

    def local(self):
        """(centre, orientation) in the body's directors (see :func:`surface_excess`)."""
        if self.frame is not None:
            return ca.DM(self.center), ca.DM(self.frame)
        return ca.DM(self.center), None if self.axis is None else ca.DM(self.axis)

    def at(self, chain: Chain, q):
        """(centre, orientation) in global components: the axis of a cylinder, the frame
        (rows) of an ellipsoid or of a sphere's ellipsoid, else None for a sphere."""
        if self.body == "ground":
            return self.local()
        qb = chain.body_q(q, self.body)
        c = chain.body_point(q, self.body, self.center)
        if self.frame is not None:
            rows = [ca.transpose(body_vector(qb, e)) for e in self.frame]
            return c, ca.vertcat(*rows)
        if self.axis is None:
            return c, None
        return c, body_vector(qb, self.axis)


@dataclass(frozen=True)
class PointPathGeometry:
    """A muscle path through fixed points with wrap surfaces on segments.

    ``wraps`` lists (surface, segment index k) pairs: the surface acts on ``[x_k, x_k+1]``.
    Implements the geometry protocol of :class:`biooc.muscles.geometry.MuscleGeometry`
    (``length``, ``directions``, ``case``)."""

    name: str
    points: tuple[PathPoint, ...]
    wraps: tuple[tuple[WrapSurface, int], ...] = field(default_factory=tuple)
    path: PathKind = PathKind.POINTS

    @property
    def origin(self) -> PathPoint:
        return self.points[0]

    @property
    def insertion(self) -> PathPoint:
        return self.points[-1]

    def _terms(self, chain: Chain, q):
        xs = [p.position(chain, q) for p in self.points]
        length = 0
        for a, b in pairwise(xs):
            d = b - a
            length = length + ca.sqrt(ca.dot(d, d))
        flags = []
        for surface, k in self.wraps:
            c, orient = surface.at(chain, q)
            side = surface.side_at(chain, q)
            ex, wraps = surface_excess(surface, xs[k], xs[k + 1], c, orient, side)
            length = length + ex
            flags.append(wraps)
        return xs, length, flags

    def length(self, chain: Chain, q):
        """Path length l(q) (m)."""
        return self._terms(chain, q)[1]

    def directions(self, chain: Chain, q):
        """Unit directions in which the tension pulls origin and insertion: along the first
        and the last straight piece (minus the gradient of l with respect to the point)."""
        xs = [p.position(chain, q) for p in self.points]
        x0, xn = ca.SX.sym("x0", 3), ca.SX.sym("xn", 3)
        # the length as a function of the end points only, others and surfaces fixed at q
        sub = list(xs)
        sub[0], sub[-1] = x0, xn
        total = 0
        for a, b in pairwise(sub):
            d = b - a
            total = total + ca.sqrt(ca.dot(d, d))
        for surface, k in self.wraps:
            c, orient = surface.at(chain, q)
            side = surface.side_at(chain, q)
            total = total + surface_excess(surface, sub[k], sub[k + 1], c, orient, side)[0]
        g0 = ca.substitute(-ca.gradient(total, x0), ca.vertcat(x0, xn), ca.vertcat(xs[0], xs[-1]))
        gn = ca.substitute(-ca.gradient(total, xn), ca.vertcat(x0, xn), ca.vertcat(xs[0], xs[-1]))
        return g0, gn

    def case(self, chain: Chain, q):
        """Index into :data:`biooc.muscles.geometry.PATH_CASES`: ``line`` (no surface
        touched) or ``wrapped``."""
        _, _, flags = self._terms(chain, q)
        if not flags:
            return ca.SX(0)
        any_wrap = flags[0]
        for f in flags[1:]:
            any_wrap = ca.logic_or(any_wrap, f)
        return ca.if_else(any_wrap, PATH_CASES.index("wrapped"), 0)
