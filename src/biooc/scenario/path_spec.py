"""Schema of wrap surfaces, muscle path wraps and joint coordinates (``model.wrap_surfaces``,
``model.muscles[].wraps``, ``model.joints[].coordinates``): what an imported OpenSim model
needs beyond the thesis' two-point muscles (:mod:`biooc.scenario.osim`)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from biooc.scenario._base import GROUND, Name, Positive, Spec, Vec3, field_error, unknown_name


class WrapSurfaceSpec(Spec):
    """A surface fixed on a body (or ground) that muscle paths wrap around: an infinite
    cylinder (``axis``), a sphere, or an ellipsoid (semi-axes ``ellipsoid`` along ``axes``).
    Centre, axis and axes in the body's directors from its centre of mass (global on
    ground)."""

    name: Name
    kind: Literal["cylinder", "sphere", "ellipsoid"]
    body: Name = Field(description="Body name, or 'ground'.")
    center: Vec3 = Field(description="m")
    radius: Positive | None = Field(
        None, description="m; cylinder and sphere (an ellipsoid's is documentation)."
    )
    axis: Vec3 | None = Field(None, description="Cylinder only: axis direction, any length.")
    length: Positive | None = Field(
        None,
        description="Cylinder: its length (m), OpenSim's: the wrap fades out as both tangent "
        "points pass its ends; without it the cylinder is infinite.",
    )
    side: Vec3 | None = Field(
        None,
        description="Cylinder: OpenSim's quadrant as a direction normal to the axis: the path "
        "wraps on that side (without it, the short way round). On a sphere or ellipsoid, "
        "documentation: the short way round.",
    )
    ellipsoid: Vec3 | None = Field(
        None,
        description="Ellipsoid: semi-axes (m) along ``axes``; on a sphere, the OpenSim "
        "ellipsoid it stands in for (kind: ellipsoid wraps it): the sphere's wrap fades out as "
        "an end point enters it, where OpenSim drops the ellipsoid's wrap.",
    )
    axes: tuple[Vec3, Vec3, Vec3] | None = Field(
        None, description="Ellipsoid: the directions of its three semi-axes (orthogonal)."
    )

    @model_validator(mode="after")
    def _check_axis(self) -> WrapSurfaceSpec:
        if self.kind != "ellipsoid" and self.radius is None:
            raise field_error(("radius",), f"{self.kind} {self.name!r} needs a radius")
        if self.kind == "ellipsoid":
            if self.ellipsoid is None or self.axes is None:
                msg = f"ellipsoid {self.name!r} needs its semi-axes 'ellipsoid' and 'axes'"
                raise field_error(("ellipsoid",), msg)
            if min(self.ellipsoid) <= 0:
                raise field_error(("ellipsoid",), f"ellipsoid {self.name!r}: semi-axes > 0")
            g = [[sum(x * y for x, y in zip(u, v, strict=True)) for v in self.axes]
                 for u in self.axes]  # fmt: skip
            n = [math.sqrt(g[i][i]) for i in range(3)]
            if min(n) < 1e-12 or any(
                abs(g[i][j]) > 1e-9 * n[i] * n[j] for i in range(3) for j in range(i)
            ):
                msg = f"ellipsoid {self.name!r}: the axes must be non-zero and orthogonal"
                raise field_error(("axes",), msg)
            if self.axis is not None:
                raise field_error(("axis",), f"an ellipsoid has no axis; {self.name!r}")
        elif self.kind == "cylinder":
            if self.axis is None:
                raise field_error(("axis",), f"cylinder {self.name!r} needs an axis")
            if math.sqrt(sum(c * c for c in self.axis)) < 1e-12:
                raise field_error(("axis",), f"cylinder {self.name!r}: the axis must be non-zero")
        elif self.axis is not None:
            raise field_error(("axis",), f"a sphere has no axis; {self.name!r} is a sphere")
        return self


class PathWrapSpec(Spec):
    """A wrap surface acting on the segments of a muscle path between path points
    ``points[0]`` and ``points[1]`` (1-based, origin = 1; default all)."""

    surface: Name
    points: tuple[int, int] | None = None


class CoordinateSpec(Spec):
    """An OpenSim coordinate ``q`` of a joint angle ``theta = scale q + offset`` (rad)."""

    name: Name
    scale: float = Field(1.0, description="d theta / d q (the coordinate function's slope).")
    offset: float = Field(0.0, description="theta at q = 0, rad.")
    range: tuple[float, float] | None = Field(
        None, description="Coordinate range (rad), used as joint limits."
    )
    default: float = Field(0.0, description="Default value (rad), the initial posture.")

    @model_validator(mode="after")
    def _check(self) -> CoordinateSpec:
        if self.scale == 0:
            raise field_error(("scale",), "must be non-zero")
        if self.range is not None and self.range[0] > self.range[1]:
            raise field_error(("range",), f"lower bound {self.range[0]} exceeds {self.range[1]}")
        return self

    def angle(self, q: float) -> float:
        """Joint angle (rad) of a coordinate value."""
        return self.scale * q + self.offset

    def value(self, theta: float) -> float:
        """Coordinate value of a joint angle (rad)."""
        return (theta - self.offset) / self.scale


def check_point_paths(model) -> None:
    """Raise a located field error if a muscle's via points or wraps refer to unknown bodies
    or surfaces, or combine with a thesis path mode; or a surface's body is unknown."""
    bodies = [b.name for b in model.bodies]
    known = [GROUND, *bodies]
    surfaces = {}
    for i, s in enumerate(model.wrap_surfaces):
        if s.name in surfaces:
            raise field_error(("wrap_surfaces", i, "name"), f"duplicate surface {s.name!r}")
        if s.body not in known:
            msg = unknown_name("body", "bodies", s.body, known)
            raise field_error(("wrap_surfaces", i, "body"), msg)
        surfaces[s.name] = s
    for i, m in enumerate(model.muscles):
        if (m.via or m.wraps) and m.path != "line":
            msg = (
                f"muscle {m.name!r} has via points or wraps; its path is the polyline with "
                f"those wraps, so path must be 'line', not {m.path!r}"
            )
            raise field_error(("muscles", i, "path"), msg)
        for k, a in enumerate(m.via):
            if a.body not in known:
                msg = unknown_name("body", "bodies", a.body, known)
                raise field_error(("muscles", i, "via", k, "body"), msg)
            if a.joint is not None:
                raise field_error(("muscles", i, "via", k, "joint"), "via points take no joint")
        n_points = len(m.via) + 2
        for k, w in enumerate(m.wraps):
            if w.surface not in surfaces:
                msg = unknown_name("wrap surface", "wrap_surfaces", w.surface, list(surfaces))
                raise field_error(("muscles", i, "wraps", k, "surface"), msg)
            if w.points is not None:
                lo, hi = w.points
                if not 1 <= lo < hi <= n_points:
                    msg = f"points must satisfy 1 <= first < last <= {n_points}, found {w.points}"
                    raise field_error(("muscles", i, "wraps", k, "points"), msg)
