"""Muscle geometry on a chain: attachment points, path length l(q) and the generalised force
of a muscle tension, Maas (2014) sec. 6.2 and (6.20), (6.23)-(6.24).

A muscle of tension F does the virtual work ``-F dl``, so its redundant force is
``f = -F dl/dq``. For a straight line this is the pair of point forces along the line at
origin and insertion; for a wrapping path (the shortest path, so the envelope theorem holds)
it is the pair of forces along the path tangents. The same expression serves every path kind.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import casadi as ca
import numpy as np

from biooc.mechanics.bodies import body_point, centre_of_mass, directors
from biooc.mechanics.chain import Chain
from biooc.mechanics.joints import CardanJoint
from biooc.muscles.elbow_path import elbow_path_sx
from biooc.muscles.smooth_path import smooth_elbow_path
from biooc.muscles.wrap import Cylinder, Sphere


class PathKind(StrEnum):
    """How a muscle's path is computed; the values are the scenario's ``path`` strings."""

    LINE = "line"
    """Straight from origin to insertion."""
    WRAP = "wrap"
    """Table 6.2 around two bone cylinders and the joint sphere (:mod:`~.elbow_path`)."""
    SMOOTH = "smooth"
    """The line plus each surface's excess, no case switch (:mod:`biooc.muscles.smooth_path`)."""
    POINTS = "points"
    """Through fixed points with wrap surfaces (:mod:`biooc.muscles.point_path`)."""


PATH_CASES = ("line", "line-helix", "helix-line", "approx", "sphere", "multiple", "wrapped")
"""Path case at a node (a path reports the index into this tuple; result files store the name):
Table 6.2's four, the first four here, for ``wrap``; a ``smooth`` path reports ``line``,
``line-helix`` (insertion's bone touched), ``helix-line`` (origin's bone), ``sphere`` or
``multiple`` (:mod:`biooc.muscles.smooth_path`); a path through points with wrap surfaces
(:mod:`biooc.muscles.point_path`) ``line`` or ``wrapped``."""


class PathGeometry(Protocol):
    """What the muscle functions (:class:`biooc.muscles.actuation.MuscleSet`) need of a path:
    :class:`MuscleGeometry` and :class:`biooc.muscles.point_path.PointPathGeometry`."""

    name: str
    path: PathKind

    def length(self, chain: Chain, q: ca.SX) -> ca.SX:
        """Path length l(q) (m)."""

    def directions(self, chain: Chain, q: ca.SX) -> tuple[ca.SX, ca.SX]:
        """Force directions at the origin and at the insertion (pulling along the path)."""

    def case(self, chain: Chain, q: ca.SX) -> ca.SX:
        """Index into :data:`PATH_CASES` of the path case."""


@dataclass(frozen=True)
class Attachment:
    """A muscle attachment: a point (m) in a body's directors from its centre of mass, or,
    with ``joint`` set (a cardan joint whose child is the body), in the frame
    (n1, n2 x n1, n2) of that joint at the body's centre of mass. That frame follows the
    joint's first rotation only (for the elbow: flexion, not pronation), Maas (2014) (9.9)."""

    body: str
    point: np.ndarray
    joint: str | None = None

    def position(self, chain: Chain, q: ca.SX) -> ca.SX:
        qb = chain.body_q(q, self.body)
        if self.joint is None:
            return body_point(qb, self.point)
        joint = chain.joint_by_name[self.joint]
        if not isinstance(joint, CardanJoint) or joint.child != self.body:
            msg = f"attachment frame joint {self.joint!r} must be a cardan joint of {self.body!r}"
            raise ValueError(msg)
        q_p = chain.body_q(q, joint.parent)
        e1, e3 = joint.rotation_axes(q_p, qb)
        e2 = ca.cross(e3, e1)
        return centre_of_mass(qb) + self.point[0] * e1 + self.point[1] * e2 + self.point[2] * e3


@dataclass(frozen=True)
class BodyCylinder:
    """The wrapping cylinder of a body: its long axis is director ``axis`` (1-3) through the
    centre of mass; radius and half length in m."""

    body: str
    axis: int
    radius: float
    half_length: float

    def at(self, chain: Chain, q: ca.SX) -> Cylinder:
        qb = chain.body_q(q, self.body)
        return Cylinder(
            centre_of_mass(qb), directors(qb)[self.axis - 1], self.radius, self.half_length
        )


@dataclass(frozen=True)
class WrapSurfaces:
    """The smooth bodies a wrapping path goes around (Maas (2014) 6.2.2): the origin's and
    the insertion's cylinders and the sphere at the joint between them (radius m)."""

    origin_cylinder: BodyCylinder
    insertion_cylinder: BodyCylinder
    joint: str
    sphere_radius: float

    def at(self, chain: Chain, q: ca.SX) -> tuple[Cylinder, Cylinder, Sphere]:
        joint = chain.joint_by_name[self.joint]
        centre = chain.body_point(q, joint.parent, joint.point_parent)
        return (
            self.origin_cylinder.at(chain, q),
            self.insertion_cylinder.at(chain, q),
            Sphere(centre, self.sphere_radius),
        )


@dataclass(frozen=True)
class MuscleGeometry:
    """Origin, insertion and path of a muscle: ``line`` (straight), ``wrap`` (Table 6.2 around
    the surfaces in ``wrap``) or ``smooth`` (line plus the excess of each surface on its own,
    :mod:`biooc.muscles.smooth_path`; C1, no case switch)."""

    name: str
    origin: Attachment
    insertion: Attachment
    path: PathKind = PathKind.LINE
    wrap: WrapSurfaces | None = None
    # smooth path: which surfaces (origin's bone, insertion's bone, joint sphere) it can
    # touch over the joint's range (biooc.muscles.smooth_path.screen_surfaces)
    surfaces: tuple[bool, bool, bool] = (True, True, True)

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", PathKind(self.path))

    def smooth_inputs(self, chain: Chain, q):
        """The inputs of :func:`biooc.muscles.smooth_path.smooth_path_function` at q."""
        xo, xi = self.origin.position(chain, q), self.insertion.position(chain, q)
        c1, c2, s = self.wrap.at(chain, q)
        return [xo, xi, c1.center, c1.axis, c1.radius, c1.half_length,
                c2.center, c2.axis, c2.radius, c2.half_length, s.center, s.radius]  # fmt: skip

    def _path(self, chain: Chain, q: ca.SX):
        """(length, direction at origin, direction at insertion, case index)."""
        xo, xi = self.origin.position(chain, q), self.insertion.position(chain, q)
        if self.path is PathKind.LINE:
            d = xi - xo
            n = ca.sqrt(ca.dot(d, d))
            return n, d / n, -d / n, ca.SX(0)
        if self.wrap is None:
            msg = f"muscle {self.name!r}: path {self.path.value!r} needs wrapping surfaces"
            raise ValueError(msg)
        cyl1, cyl2, sphere = self.wrap.at(chain, q)
        if self.path is PathKind.SMOOTH:
            return smooth_elbow_path(xo, xi, cyl1, cyl2, sphere, self.surfaces)
        return elbow_path_sx(xo, xi, cyl1, cyl2, sphere)

    def length(self, chain: Chain, q: ca.SX) -> ca.SX:
        """Path length l(q) (m)."""
        return self._path(chain, q)[0]

    def directions(self, chain: Chain, q: ca.SX) -> tuple[ca.SX, ca.SX]:
        """Force directions at the origin and at the insertion (pulling along the path)."""
        _, d1, d2, _ = self._path(chain, q)
        return d1, d2

    def case(self, chain: Chain, q: ca.SX) -> ca.SX:
        """Index into :data:`PATH_CASES` of the path case."""
        return self._path(chain, q)[3]


def length_jacobian(chain: Chain, muscles: list[MuscleGeometry], q: ca.SX) -> ca.SX:
    """dl/dq (n_muscles, 12K): the redundant force of tensions F is ``-(dl/dq)^T F``."""
    lengths = ca.vertcat(*[m.length(chain, q) for m in muscles])
    return ca.jacobian(lengths, q)
