"""Muscle geometry on a chain: attachment points, path length l(q) and the generalised force
of a muscle tension, Maas (2014) sec. 6.2 and (6.20), (6.23)-(6.24).

A muscle of tension F does the virtual work ``-F dl``, so its redundant force is
``f = -F dl/dq``. For a straight line this is the pair of point forces along the line at
origin and insertion; for a wrapping path (the shortest path, so the envelope theorem holds)
it is the pair of forces along the path tangents. The same expression serves every path kind.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from biooc.mechanics.bodies import body_vector
from biooc.mechanics.chain import Chain
from biooc.mechanics.joints import CardanJoint

PATH_KINDS = ("line", "wrap", "smooth")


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
            return qb[0:3] + body_vector(qb, self.point)
        joint = chain.joint_by_name[self.joint]
        if not isinstance(joint, CardanJoint) or joint.child != self.body:
            msg = f"attachment frame joint {self.joint!r} must be a cardan joint of {self.body!r}"
            raise ValueError(msg)
        q_p = chain.body_q(q, joint.parent)
        e1, e3 = joint.rotation_axes(q_p, qb)
        e2 = ca.cross(e3, e1)
        return qb[0:3] + self.point[0] * e1 + self.point[1] * e2 + self.point[2] * e3


@dataclass(frozen=True)
class MuscleGeometry:
    """Origin, insertion and path kind of a muscle."""

    name: str
    origin: Attachment
    insertion: Attachment
    path: str = "line"

    def length(self, chain: Chain, q: ca.SX) -> ca.SX:
        """Path length l(q) (m)."""
        if self.path != "line":
            msg = f"muscle {self.name!r}: path {self.path!r} is not available yet"
            raise NotImplementedError(msg)
        d = self.insertion.position(chain, q) - self.origin.position(chain, q)
        return ca.sqrt(ca.dot(d, d))

    def directions(self, chain: Chain, q: ca.SX) -> tuple[ca.SX, ca.SX]:
        """Unit force directions at the origin and at the insertion (pulling along the path)."""
        xo, xi = self.origin.position(chain, q), self.insertion.position(chain, q)
        d = xi - xo
        n = ca.sqrt(ca.dot(d, d))
        return d / n, -d / n


def length_jacobian(chain: Chain, muscles: list[MuscleGeometry], q: ca.SX) -> ca.SX:
    """dl/dq (n_muscles, 12K): the redundant force of tensions F is ``-(dl/dq)^T F``."""
    lengths = ca.vertcat(*[m.length(chain, q) for m in muscles])
    return ca.jacobian(lengths, q)
