"""Model spec -> muscle paths through points with wrap surfaces, and the joint limits and
initial posture of OpenSim coordinates (imported models, :mod:`biooc.scenario.osim`)."""

from __future__ import annotations

import casadi as ca
import numpy as np

from biooc.muscles.point_path import PathPoint, PointPathGeometry, WrapSurface, _excess
from biooc.scenario.schema import ModelSpec


def wrap_surfaces(model: ModelSpec) -> dict[str, WrapSurface]:
    """The model's wrap surfaces by name."""
    out = {}
    for s in model.wrap_surfaces:
        axis = None if s.axis is None else np.asarray(s.axis, float)
        out[s.name] = WrapSurface(s.name, s.body, np.asarray(s.center, float), s.radius, axis)
    return out


def _fixed_excess(points: list[PathPoint], surface: WrapSurface, k: int) -> float | None:
    """The excess of segment k if its two points and the surface are on one body (so it does
    not depend on the posture), else None. Evaluated in that body's reference frame."""
    a, b = points[k], points[k + 1]
    if not (a.body == b.body == surface.body):
        return None
    axis = None if surface.axis is None else ca.DM(surface.axis)
    ex, _ = _excess(ca.DM(a.point), ca.DM(b.point), ca.DM(surface.center), surface.radius, axis)
    return float(ex)


def point_path_geometry(model: ModelSpec, muscle) -> PointPathGeometry:
    """The path of a muscle with via points or wraps. A surface acts on every segment of its
    point range whose length can change; segments on the surface's own body that never touch
    it are left out (their excess is zero at every posture)."""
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
    return PointPathGeometry(muscle.name, tuple(points), tuple(pairs))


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
    its OpenSim BallJoint coordinates, :func:`biooc.scenario.osim.ball_angles`)."""
    from biooc.scenario.osim import ball_angles

    out = {}
    for j in model.joints:
        if not j.coordinates:
            continue
        if j.type == "spherical":
            out[j.name] = np.degrees(ball_angles([c.default for c in j.coordinates])).tolist()
        else:
            out[j.name] = [float(np.degrees(c.angle(c.default))) for c in j.coordinates]
    return out
