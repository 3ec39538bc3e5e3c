"""Model spec -> muscle paths through points with wrap surfaces, and the joint limits and
initial posture of OpenSim coordinates (imported models, :mod:`biooc.scenario.osim`)."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from biooc.muscles.point_path import (
    END_BAND,
    PathPoint,
    PointPathGeometry,
    WrapSurface,
    cylinder_wrap_terms,
    surface_excess,
)
from biooc.scenario.schema import ModelSpec


def wrap_surfaces(model: ModelSpec) -> dict[str, WrapSurface]:
    """The model's wrap surfaces by name."""
    out = {}
    for s in model.wrap_surfaces:
        centre = np.asarray(s.center, float)
        if s.axes is not None and s.ellipsoid is not None and s.kind in ("ellipsoid", "sphere"):
            frame = np.asarray(s.axes, float)
            frame = frame / np.linalg.norm(frame, axis=1, keepdims=True)
            semi = np.asarray(s.ellipsoid, float)
            if s.kind == "ellipsoid":
                out[s.name] = WrapSurface(
                    s.name, s.body, centre, float(semi.max()), semi_axes=semi, frame=frame
                )
            else:  # the ellipsoid it stands in for: its interior switches the wrap off
                out[s.name] = WrapSurface(
                    s.name, s.body, centre, s.radius, frame=frame, inside_semi_axes=semi
                )
            continue
        axis = None if s.axis is None else np.asarray(s.axis, float)
        side = None if s.side is None or axis is None else np.asarray(s.side, float)
        length = s.length if axis is not None else None
        out[s.name] = WrapSurface(s.name, s.body, centre, s.radius, axis, side=side, length=length)
    return out


def _fixed_excess(points: list[PathPoint], surface: WrapSurface, k: int) -> float | None:
    """The excess of segment k if its two points and the surface are on one body (so it does
    not depend on the posture), else None. Evaluated in that body's reference frame."""
    a, b = points[k], points[k + 1]
    if not (a.body == b.body == surface.body):
        return None
    c, orient = surface.local()
    side = None if surface.side is None else ca.DM(surface.side)
    ex, _ = surface_excess(surface, ca.DM(a.point), ca.DM(b.point), c, orient, side)
    return float(ex)


SCREEN_MARGIN = 0.005
"""m: a (surface, segment) pair is left out when the segment stays this far outside the
surface at every posture within the coordinate ranges (checked on a grid, with the grid's
Lipschitz bound added, see :func:`_never_touch`)."""
SCREEN_POINTS = 121
"""Postures per coordinate of the screening grid (models of at most two coordinates)."""


def _screen_postures(model: ModelSpec, chain, points: int = SCREEN_POINTS) -> np.ndarray | None:
    """Joint angles (n, n_dof) rad covering the coordinate ranges (``points`` per
    coordinate), or None when a joint has no ranges (a spherical joint, a thesis model): then
    nothing is screened."""
    lo, hi = [], []
    for j in model.joints:
        if (
            not j.coordinates
            or j.type == "spherical"
            or any(c.range is None for c in j.coordinates)
        ):
            return None
        for c in j.coordinates:
            a, b = sorted((c.angle(c.range[0]), c.angle(c.range[1])))
            lo.append(a)
            hi.append(b)
    if len(lo) != chain.n_dof or chain.n_dof > 2:
        return None  # a grid of more coordinates is too large to be a bound: keep every pair
    axes = [np.linspace(a, b, points) for a, b in zip(lo, hi, strict=True)]
    return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)


def _never_touch(model: ModelSpec, chain_of, points, pairs) -> set[int]:
    """Indices of the pairs whose segment stays :data:`SCREEN_MARGIN` outside the surface at
    every posture within the coordinate ranges.

    Every point of the path and every surface centre moves by at most ``reach |d theta_j|``
    when joint angle j changes by ``d theta_j`` (``reach``: their largest distance from the
    root joint plus the joints' largest, over the grid), so between grid postures (spacing
    ``h_j``) the distance of a segment from a surface changes by at most ``reach sum_j h_j``,
    which is added to the margin.
    """
    if not pairs:
        return set()
    chain = chain_of()
    postures = _screen_postures(model, chain)
    if postures is None:
        return set()
    theta = ca.SX.sym("theta", chain.n_dof)
    q = chain.configuration(theta)
    xs = [p.position(chain, q) for p in points]
    root = chain.joints[0].joint_point(None)
    gap, dist = [], [ca.norm_2(x - root) for x in xs]
    for surface, k in pairs:
        c, orient = surface.at(chain, q)
        axis = orient if surface.axis is not None else None  # an ellipsoid: its bound
        gap.append(_segment_distance(xs[k], xs[k + 1], c, axis) - surface.radius)
        dist.append(ca.norm_2(c - root))
    # a joint turns points about its own joint point: |x - J| <= |x - root| + |J - root|
    joints = [
        ca.norm_2(j.joint_point(None if j.parent is None else chain.body_q(q, j.parent)) - root)
        for j in chain.joints
    ]
    reach_expr = ca.mmax(ca.vertcat(*dist)) + ca.mmax(ca.vertcat(*joints))
    f = ca.Function("screen", [theta], [ca.vertcat(*gap), reach_expr])
    gaps, reach = (np.asarray(v) for v in f.map(len(postures))(postures.T))
    spacing = np.ptp(postures, axis=0) / (SCREEN_POINTS - 1)
    margin = SCREEN_MARGIN + float(reach.max()) * float(spacing.sum())
    return {i for i in range(len(pairs)) if np.all(gaps[i] > margin)}


def _segment_distance(p1, p2, c, axis):
    """Distance (m) of the segment p1-p2 from a centre point, or from an axis through it
    (measured in the plane normal to the axis)."""
    v1, v2 = p1 - c, p2 - c
    if axis is not None:
        a = axis / ca.norm_2(axis)
        v1 = v1 - ca.dot(v1, a) * a
        v2 = v2 - ca.dot(v2, a) * a
    e = v2 - v1
    t = ca.fmin(ca.fmax(-ca.dot(v1, e) / ca.fmax(ca.dot(e, e), 1e-30), 0), 1)
    return ca.norm_2(v1 + t * e)


def point_path_geometry(model: ModelSpec, muscle, chain_of) -> PointPathGeometry:
    """The path of a muscle with via points or wraps. A surface acts on every segment of its
    point range whose length can change: a segment on the surface's own body that does not
    touch it is left out (its excess is zero at every posture), and so is a segment that stays
    :data:`SCREEN_MARGIN` clear of it at every posture of a grid over the coordinate ranges
    (the joint limits), which OpenSim would test and never wrap. ``chain_of()`` returns the
    model's :class:`~biooc.mechanics.chain.Chain` (built only when a segment needs the screen)."""
    surfaces = wrap_surfaces(model)
    ends = [muscle.origin, *muscle.via, muscle.insertion]
    points = [PathPoint(a.body, np.asarray(a.point, float)) for a in ends]
    pairs = []
    for w in muscle.wraps:
        surface = surfaces[w.surface]
        lo, hi = (1, len(points)) if w.points is None else w.points
        for k in range(lo - 1, hi - 1):
            fixed = _fixed_excess(points, surface, k)
            if fixed is not None and fixed == 0.0:
                continue
            pairs.append((surface, k))
    # a surface with a side wraps where the line passes it on the other side, however far:
    # only the sampled screen below may leave such a pair out
    plain = [i for i, (surface, _) in enumerate(pairs) if surface.side is None]
    clear = {plain[i] for i in _never_touch(model, chain_of, points, [pairs[i] for i in plain])}
    pairs = [p for i, p in enumerate(pairs) if i not in clear]
    pairs = _screen_finite_cylinders(model, chain_of, points, pairs)
    return PointPathGeometry(muscle.name, tuple(points), tuple(pairs))


SAMPLED_SAFETY = 2.0
"""The sampled screen of :func:`_screen_finite_cylinders` needs a criterion's margin at every
grid posture to exceed this many times its largest change between neighbouring postures."""
SAMPLED_POINTS = 61
"""Postures per coordinate of the sampled screen's grid (its safety factor measures the grid's
own steps, so a coarser grid only asks for a larger margin)."""


def _screen_finite_cylinders(model: ModelSpec, chain_of, points, pairs) -> list:
    """Pairs of a cylinder with a side or a finite length, simplified where the screening grid
    (:func:`_screen_postures`) shows it cannot matter: a pair that never wraps (its wrap angle
    stays negative or its tangent points beyond the ends) is left out, and a finite cylinder
    whose tangent points stay within its ends (minus
    :data:`~biooc.muscles.point_path.END_BAND`) is made infinite (its fade is 1 throughout,
    and the cheaper expression the same). A sampled test: the margin must exceed
    :data:`SAMPLED_SAFETY` times the criterion's largest change between neighbouring grid
    postures. Models the grid cannot cover keep every pair."""
    todo = [
        i for i, (surface, _) in enumerate(pairs)
        if surface.axis is not None and (surface.side is not None or surface.length is not None)
    ]  # fmt: skip
    if not todo:
        return pairs
    chain = chain_of()
    postures = _screen_postures(model, chain, SAMPLED_POINTS)
    if postures is None:
        return pairs
    theta = ca.SX.sym("theta", chain.n_dof)
    q = chain.configuration(theta)
    xs = [p.position(chain, q) for p in points]
    rows = []
    for i in todo:
        surface, k = pairs[i]
        c, axis = surface.at(chain, q)
        angle, z_near, z_far = cylinder_wrap_terms(
            xs[k], xs[k + 1], c, axis, surface.radius, surface.side_at(chain, q)
        )
        if surface.length is None:
            rows.append(ca.vertcat(-angle, -1.0))
            continue
        half = 0.5 * surface.length
        # no wrap: the wrap angle is negative, or both tangent points lie beyond the ends
        # (in radii, to compare with the angle)
        beyond = (z_near - half - END_BAND / 2) / surface.radius
        inside = (half - END_BAND / 2 - z_far) / surface.radius
        rows.append(ca.vertcat(ca.fmax(-angle, beyond), inside))
    f = ca.Function("screen_cylinders", [theta], [ca.vertcat(*rows)])
    values = np.asarray(f.map(len(postures))(postures.T)).reshape(len(todo), 2, -1)
    shape = [SAMPLED_POINTS] * chain.n_dof
    out = list(pairs)
    for row, i in zip(values, todo, strict=True):
        clear = [_sampled_clear(v.reshape(shape)) for v in row]
        surface, k = pairs[i]
        if clear[0]:
            out[i] = None
        elif surface.length is not None and clear[1]:
            out[i] = (dataclasses.replace(surface, length=None), k)
    return [p for p in out if p is not None]


def _sampled_clear(values: np.ndarray) -> bool:
    """Whether a criterion sampled on the screening grid (dimensionless: radians or radii)
    stays positive by more than :data:`SAMPLED_SAFETY` times its largest change between
    neighbouring postures, both taken of ``arctan`` of it: a criterion far above zero counts
    as far, however steeply it varies there (OpenSim's tangent points run off to the
    kilometres where the plane through the end points turns parallel to the axis)."""
    if not np.all(np.isfinite(values)):
        return False
    v = np.arctan(values)
    step = max(float(np.abs(np.diff(v, axis=a)).max()) for a in range(v.ndim))
    return bool(v.min() > SAMPLED_SAFETY * step)


def coordinate_limits(
    model: ModelSpec, named: set[str]
) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(joint, lower, upper) joint-angle limits (rad) from the coordinate ranges of the joints
    not in ``named`` (those the problem limits itself); NaN where a coordinate has no range.
    A spherical joint (OpenSim BallJoint) gets none: its OpenSim coordinates are not biooc's
    X-Y-Z angles."""
    out = []
    for j in model.joints:
        if not j.coordinates or j.name in named or j.type == "spherical":
            continue
        lo, hi = [], []
        for c in j.coordinates:
            if c.range is None:
                lo.append(np.nan)
                hi.append(np.nan)
                continue
            a, b = sorted((c.angle(c.range[0]), c.angle(c.range[1])))
            lo.append(a)
            hi.append(b)
        if np.all(np.isnan(lo)):
            continue
        out.append((j.name, np.array(lo), np.array(hi)))
    return out


def coordinate_defaults_deg(model: ModelSpec) -> dict[str, list[float]]:
    """Joint name -> angles (deg) of the coordinates' default values (a spherical joint's from
    its OpenSim BallJoint coordinates, :func:`biooc.scenario.osim_base.ball_angles`)."""
    from biooc.scenario.osim_base import ball_angles

    out = {}
    for j in model.joints:
        if not j.coordinates:
            continue
        if j.type == "spherical":
            out[j.name] = np.degrees(ball_angles([c.default for c in j.coordinates])).tolist()
        else:
            out[j.name] = [float(np.degrees(c.angle(c.default))) for c in j.coordinates]
    return out
