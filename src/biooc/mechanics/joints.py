"""Joints between two bodies or between a body and the ground, Maas (2014) sec. 5.2.

Every joint knows its external constraints and their Jacobian, the velocity map of its child
(the joint's block of the null space matrix), the child's nodal reparametrisation, the
redundant forces of its joint torques, and the minimal-coordinate map used for initial
conditions, joint angles and the minimal-coordinate baselines.

Conventions
-----------
* ``q_p`` and ``q_c`` are the 12-vectors of parent and child; ``q_p is None`` for the ground.
* The model's reference configuration has every director frame aligned with the global frame,
  so an axis has the same components in parent, child and (at the reference) global frame.
* ``formulation`` is ``"relative"`` (child angular velocity ``w_c = w_p + sum rate_i n_i``,
  eqs. (5.24), (5.32)) or ``"independent"`` (``w_c = I_J w_p + sum rate_i n_i`` with
  ``I_J = I - sum n_i n_i^T``, eqs. (5.26), (5.34)). A spherical joint's independent form is the
  absolute rotation of eq. (5.18).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from biooc.errors import ModelError
from biooc.mechanics.bodies import (
    body_point,
    body_vector,
    centre_of_mass,
    directors,
    rotation_matrix,
)
from biooc.mechanics.rotation import axis_rotation, cardan_xyz, cardan_xyz_angles, rodrigues

FORMULATIONS = ("relative", "independent")


def _unit(v, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=float).reshape(3)
    n = np.linalg.norm(v)
    if n < 1e-12:
        msg = f"{what} must be a non-zero vector, found {tuple(v)}"
        raise ModelError(msg)
    return v / n


def _complement(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing ``n`` to a right-handed orthonormal basis."""
    trial = np.eye(3)[int(np.argmin(np.abs(n)))]
    a = np.cross(n, trial)
    a /= np.linalg.norm(a)
    return a, np.cross(n, a)


@dataclass(frozen=True)
class Joint:
    """Base class: a joint with its child body and the parent (``None`` for the ground).

    Parameters
    ----------
    name : joint name.
    parent : parent body name, or ``None`` for the ground.
    child : child body name.
    point_parent : (3,) joint point in the parent's directors from its centre of mass (m), or
        the global point for the ground.
    point_child : (3,) joint point in the child's directors from its centre of mass (m).
    formulation : ``"relative"`` or ``"independent"`` velocity formulation.
    """

    name: str
    parent: str | None
    child: str
    point_parent: np.ndarray = field(default_factory=lambda: np.zeros(3))
    point_child: np.ndarray = field(default_factory=lambda: np.zeros(3))
    formulation: str = "relative"

    n_dof: int = 0
    n_constraints: int = 0
    kind: str = ""

    def __post_init__(self) -> None:
        if self.formulation not in FORMULATIONS:
            msg = f"joint {self.name!r}: formulation must be one of {FORMULATIONS}"
            raise ModelError(msg)
        object.__setattr__(self, "point_parent", np.asarray(self.point_parent, float).reshape(3))
        object.__setattr__(self, "point_child", np.asarray(self.point_child, float).reshape(3))

    # -- geometry -----------------------------------------------------------------------------
    def joint_point(self, q_p: ca.SX | None) -> ca.SX:
        """Global position of the joint point on the parent side (m)."""
        if q_p is None:
            return ca.SX(self.point_parent)
        return body_point(q_p, self.point_parent)

    def parent_axis(self, q_p: ca.SX | None, components: np.ndarray) -> ca.SX:
        """Global direction of an axis fixed in the parent (or the ground)."""
        if q_p is None:
            return ca.SX(components)
        return body_vector(q_p, components)

    def translational_constraints(self, q_p: ca.SX | None, q_c: ca.SX) -> ca.SX:
        """``phi_c + rho_c - phi_p - rho_p``, eq. (5.16)."""
        return body_point(q_c, self.point_child) - self.joint_point(q_p)

    def translational_jacobian(self, q_p: ca.SX | None) -> tuple[ca.SX | None, ca.SX]:
        """Blocks (3, 12) of eq. (5.17) for parent (None for ground) and child."""
        eye = ca.SX.eye(3)
        rc, rp = self.point_child, self.point_parent
        child = ca.horzcat(eye, rc[0] * eye, rc[1] * eye, rc[2] * eye)
        parent = None if q_p is None else -ca.horzcat(eye, rp[0] * eye, rp[1] * eye, rp[2] * eye)
        return parent, child

    # -- interface implemented by every joint type --------------------------------------------
    def constraints(self, q_p: ca.SX | None, q_c: ca.SX) -> ca.SX:
        """External constraints g_ext (n_constraints,)."""
        raise NotImplementedError

    def constraint_jacobian(self, q_p: ca.SX | None, q_c: ca.SX) -> tuple[ca.SX | None, ca.SX]:
        """Explicit blocks of dg_ext/dq for parent (None for ground) and child."""
        raise NotImplementedError

    def rotation_axes(self, q_p: ca.SX | None, q_c: ca.SX) -> list[ca.SX]:
        """Global unit axes of the joint's rotational degrees of freedom."""
        raise NotImplementedError

    def child_angular_velocity(self, q_p, q_c, w_p: ca.SX, rate: ca.SX) -> ca.SX:
        """Angular velocity of the child (rad/s) from the parent's and the joint rates."""
        axes = self.rotation_axes(q_p, q_c)
        w_rel = sum((rate[i] * axes[i] for i in range(len(axes))), ca.SX.zeros(3))
        if self.formulation == "relative":
            return w_p + w_rel
        return w_p - sum((ca.dot(a, w_p) * a for a in axes), ca.SX.zeros(3)) + w_rel

    def child_twist(self, q_p, q_c, v_p: ca.SX, w_p: ca.SX, rate: ca.SX):
        """(v_c, w_c): velocity of the child's centre of mass and its angular velocity.

        This is the joint's block of the null space matrix, eqs. (5.18), (5.24), (5.26),
        (5.32), (5.34): the joint point moves with the parent.
        """
        w_c = self.child_angular_velocity(q_p, q_c, w_p, rate)
        rho_p = ca.SX.zeros(3) if q_p is None else body_vector(q_p, self.point_parent)
        v_joint = v_p + ca.cross(w_p, rho_p)
        return v_joint - ca.cross(w_c, body_vector(q_c, self.point_child)), w_c

    def child_increment(self, q_p, q_c, rot_p: ca.SX, w_p: ca.SX, u: ca.SX):
        """Nodal reparametrisation of the child, eqs. (5.19), (5.25), (5.27), (5.33), (5.35).

        Parameters
        ----------
        q_p, q_c : configurations at node n.
        rot_p : (3, 3) rotation increment of the parent over the step (identity for ground).
        w_p : (3,) first-order rotation vector of that increment (rad).
        u : (n_dof,) the joint's incremental coordinates.

        Returns
        -------
        rot_c : (3, 3) rotation increment of the child; ``d_I(n+1) = rot_c d_I(n)``.
        w_c : (3,) its first-order rotation vector.
        """
        axes = self.rotation_axes(q_p, q_c)
        rot, w_rel = rot_p, ca.SX.zeros(3)
        for i, a in enumerate(axes):
            angle = u[i] if self.formulation == "relative" else u[i] - ca.dot(a, w_p)
            rot = rot @ axis_rotation(a, angle)
            w_rel += u[i] * a
        if self.formulation == "relative":
            return rot, w_p + w_rel
        return rot, w_p - sum((ca.dot(a, w_p) * a for a in axes), ca.SX.zeros(3)) + w_rel

    def torques(self, q_p, q_c, tau: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
        """Global (force on child, torque on child, torque on parent) of joint torques tau.

        Eqs. (5.20), (5.28), (5.36): the torque acts on the child and its reaction on the
        parent; only a free joint applies a force.
        """
        axes = self.rotation_axes(q_p, q_c)
        torque = sum((tau[i] * axes[i] for i in range(len(axes))), ca.SX.zeros(3))
        return ca.SX.zeros(3), torque, -torque

    def relative_rotation(self, R_p: ca.SX, angles: ca.SX) -> ca.SX:
        """Child rotation matrix ``R_c = R_p Q(angles)`` of the joint's minimal coordinates."""
        raise NotImplementedError

    def angles(self, R_p: ca.SX, R_c: ca.SX) -> ca.SX:
        """Joint angles (rad) from the directors, the inverse of :meth:`relative_rotation`."""
        raise NotImplementedError


@dataclass(frozen=True)
class FreeJoint(Joint):
    """No joint: the child body is free in space (6 dof: COM increment and rotation vector).

    Its "torques" are a body force (N) and torque (N m) at the centre of mass, global frame.
    """

    n_dof: int = 6
    n_constraints: int = 0
    kind: str = "free"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.parent is not None:
            msg = f"joint {self.name!r}: a free joint must have the ground as parent"
            raise ModelError(msg)

    def constraints(self, q_p, q_c):
        return ca.SX.zeros(0)

    def constraint_jacobian(self, q_p, q_c):
        return None, ca.SX.zeros(0, 12)

    def rotation_axes(self, q_p, q_c):
        return []

    def child_twist(self, q_p, q_c, v_p, w_p, rate):
        return rate[0:3], rate[3:6]

    def free_increment(self, u: ca.SX):
        """(translation increment, rotation increment, rotation vector) of eq. (5.8)."""
        return u[0:3], rodrigues(u[3:6]), u[3:6]

    def torques(self, q_p, q_c, tau):
        return tau[0:3], tau[3:6], ca.SX.zeros(3)

    def relative_rotation(self, R_p, angles):
        return cardan_xyz(angles)

    def angles(self, R_p, R_c):
        return cardan_xyz_angles(R_c)


@dataclass(frozen=True)
class SphericalJoint(Joint):
    """Spherical pair (3 rotational dof), eqs. (5.16)-(5.21). Minimal coordinates: intrinsic
    X-Y-Z Cardan angles of the child relative to the parent (singular at Y = +-90 deg)."""

    n_dof: int = 3
    n_constraints: int = 3
    kind: str = "spherical"

    def constraints(self, q_p, q_c):
        return self.translational_constraints(q_p, q_c)

    def constraint_jacobian(self, q_p, q_c):
        return self.translational_jacobian(q_p)

    def rotation_axes(self, q_p, q_c):
        e = np.eye(3)
        return [ca.SX(e[i]) for i in range(3)]

    def child_increment(self, q_p, q_c, rot_p, w_p, u):
        if self.formulation == "relative":
            return rodrigues(u) @ rot_p, w_p + u
        return rodrigues(u), u

    def relative_rotation(self, R_p, angles):
        return R_p @ cardan_xyz(angles)

    def angles(self, R_p, R_c):
        return cardan_xyz_angles(R_p.T @ R_c)


@dataclass(frozen=True)
class RevoluteJoint(Joint):
    """Revolute pair about ``axis`` fixed in the parent, eqs. (5.22)-(5.30).

    The constraints keep two child vectors c1, c2 (orthogonal to the axis at the reference
    configuration) orthogonal to the axis: ``n . c_a = 0`` (eq. (5.22) with eta = 0).
    """

    axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    n_dof: int = 1
    n_constraints: int = 5
    kind: str = "revolute"

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "axis", _unit(self.axis, f"joint {self.name!r}: axis"))

    @property
    def child_vectors(self) -> tuple[np.ndarray, np.ndarray]:
        return _complement(self.axis)

    def constraints(self, q_p, q_c):
        n = self.parent_axis(q_p, self.axis)
        c1, c2 = (body_vector(q_c, c) for c in self.child_vectors)
        return ca.vertcat(self.translational_constraints(q_p, q_c), ca.dot(n, c1), ca.dot(n, c2))

    def constraint_jacobian(self, q_p, q_c):
        """Eq. (5.23): rows ``n_I c_a^T`` in the parent and ``c_aI n^T`` in the child."""
        tp, tc = self.translational_jacobian(q_p)
        n = self.parent_axis(q_p, self.axis)
        rows_p, rows_c = [], []
        for comps in self.child_vectors:
            c = body_vector(q_c, comps)
            rows_c.append(ca.horzcat(ca.SX.zeros(1, 3), *[comps[i] * n.T for i in range(3)]))
            rows_p.append(ca.horzcat(ca.SX.zeros(1, 3), *[self.axis[i] * c.T for i in range(3)]))
        child = ca.vertcat(tc, *rows_c)
        parent = None if q_p is None else ca.vertcat(tp, *rows_p)
        return parent, child

    def rotation_axes(self, q_p, q_c):
        return [self.parent_axis(q_p, self.axis)]

    def relative_rotation(self, R_p, angles):
        return R_p @ axis_rotation(ca.SX(self.axis), angles[0])

    def angles(self, R_p, R_c):
        Q = R_p.T @ R_c
        n = self.axis
        sin_part = 0.5 * (
            n[0] * (Q[2, 1] - Q[1, 2]) + n[1] * (Q[0, 2] - Q[2, 0]) + n[2] * (Q[1, 0] - Q[0, 1])
        )
        cos_part = 0.5 * (Q[0, 0] + Q[1, 1] + Q[2, 2] - 1)
        return ca.atan2(sin_part, cos_part)


@dataclass(frozen=True)
class CardanJoint(Joint):
    """Cardan pair: ``axis_parent`` fixed in the parent, ``axis_child`` fixed in the child,
    kept orthogonal, eqs. (5.31)-(5.39). Minimal coordinates: the child rotation
    ``R_c = R_p exp(a n1) exp(b n2)``, first about the parent axis, then about the child axis.
    """

    axis_parent: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    axis_child: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    n_dof: int = 2
    n_constraints: int = 4
    kind: str = "cardan"

    def __post_init__(self) -> None:
        super().__post_init__()
        n1 = _unit(self.axis_parent, f"joint {self.name!r}: axes[0]")
        n2 = _unit(self.axis_child, f"joint {self.name!r}: axes[1]")
        if abs(n1 @ n2) > 1e-9:
            msg = f"joint {self.name!r}: cardan axes must be orthogonal, found n1.n2 = {n1 @ n2}"
            raise ModelError(msg)
        object.__setattr__(self, "axis_parent", n1)
        object.__setattr__(self, "axis_child", n2)

    def constraints(self, q_p, q_c):
        n1, n2 = self.rotation_axes(q_p, q_c)
        return ca.vertcat(self.translational_constraints(q_p, q_c), ca.dot(n1, n2))

    def constraint_jacobian(self, q_p, q_c):
        """Eq. (5.37): row ``n11_I n12^T`` in the parent and ``n12_I n11^T`` in the child."""
        tp, tc = self.translational_jacobian(q_p)
        n1, n2 = self.rotation_axes(q_p, q_c)
        a1, a2 = self.axis_parent, self.axis_child
        row_c = ca.horzcat(ca.SX.zeros(1, 3), *[a2[i] * n1.T for i in range(3)])
        row_p = ca.horzcat(ca.SX.zeros(1, 3), *[a1[i] * n2.T for i in range(3)])
        parent = None if q_p is None else ca.vertcat(tp, row_p)
        return parent, ca.vertcat(tc, row_c)

    def rotation_axes(self, q_p, q_c):
        return [self.parent_axis(q_p, self.axis_parent), body_vector(q_c, self.axis_child)]

    def relative_rotation(self, R_p, angles):
        return (
            R_p
            @ axis_rotation(ca.SX(self.axis_parent), angles[0])
            @ axis_rotation(ca.SX(self.axis_child), angles[1])
        )

    def angles(self, R_p, R_c):
        n1, n2 = self.axis_parent, self.axis_child
        B = ca.SX(np.column_stack([n1, n2, np.cross(n1, n2)]))
        Qb = B.T @ (R_p.T @ R_c) @ B  # = Rx(a) Ry(b) in the joint basis
        return ca.vertcat(ca.atan2(Qb[2, 1], Qb[1, 1]), ca.atan2(Qb[0, 2], Qb[0, 0]))


def child_reaction(joint: Joint, q_p, q_c, lam: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Constraint force (N) and couple (N m) the parent exerts on the child through the joint.

    From the multipliers: the constraint force on the system is ``-G^T lam``; its child part
    gives the force ``F`` at the centre of mass and the resultant torque ``sum d_I x f_I``,
    from which the moment ``rho_c x F`` of the force at the joint point is removed. Thesis
    eqs. (5.21), (5.30), (5.39): ``F = -lam_phi`` here (the thesis reports the force on the
    parent), couple ``lam_theta (n1 x n2)`` for the cardan pair.
    """
    _, jac_c = joint.constraint_jacobian(q_p, q_c)
    f = -(jac_c.T @ lam)
    d1, d2, d3 = directors(q_c)
    f1, f2, f3 = directors(f)  # the director forces
    force = centre_of_mass(f)
    torque = ca.cross(d1, f1) + ca.cross(d2, f2) + ca.cross(d3, f3)
    return force, torque - ca.cross(body_vector(q_c, joint.point_child), force)


__all__ = [
    "CardanJoint",
    "FreeJoint",
    "Joint",
    "RevoluteJoint",
    "SphericalJoint",
    "child_reaction",
    "rotation_matrix",
]
