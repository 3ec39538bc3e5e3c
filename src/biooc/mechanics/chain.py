"""Open kinematic chains (trees) of rigid bodies assembled from a joint list, Maas (2014) 5.2.

The configuration is ``q = (q_1, ..., q_K)`` in R^(12K); the incremental (reduced) coordinates
``u`` stack the joints' coordinates in the order of :attr:`Chain.joints` (parents first).

All methods take and return CasADi SX expressions so that the same expressions serve forward
simulation and the optimal control transcription.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from biooc.errors import ModelError
from biooc.mechanics.bodies import (
    BODY_COORDINATES,
    RigidBody,
    body_point,
    body_point_numeric,
    body_slice,
    body_vector,
    centre_of_mass,
    directors,
    internal_constraint_jacobian,
    internal_constraints,
    internal_null_space,
    redundant_wrench,
    rotation_matrix,
)
from biooc.mechanics.joints import FreeJoint, Joint, child_reaction


def _sort_joints(bodies: Sequence[RigidBody], joints: Sequence[Joint]) -> list[Joint]:
    names = [b.name for b in bodies]
    by_child: dict[str, Joint] = {}
    for j in joints:
        for ref in (j.parent, j.child):
            if ref is not None and ref not in names:
                msg = f"joint {j.name!r}: unknown body {ref!r}; known bodies: {', '.join(names)}"
                raise ModelError(msg)
        if j.child in by_child:
            first = by_child[j.child].name
            msg = f"body {j.child!r} is the child of two joints: {first!r}, {j.name!r}"
            raise ModelError(msg)
        by_child[j.child] = j
    missing = [n for n in names if n not in by_child]
    if missing:
        msg = f"bodies without a joint (add a 'free' joint for a body free in space): {missing}"
        raise ModelError(msg)
    ordered: list[Joint] = []
    placed: set[str] = set()
    while len(ordered) < len(joints):
        ready = [
            j for j in joints if j.child not in placed and (j.parent is None or j.parent in placed)
        ]
        if not ready:
            rest = sorted(set(names) - placed)
            msg = f"the joints form a cycle or are not connected to the ground: bodies {rest}"
            raise ModelError(msg)
        for j in ready:
            ordered.append(j)
            placed.add(j.child)
    return ordered


@dataclass
class Chain:
    """A tree of rigid bodies connected by joints, rooted at the ground.

    Parameters
    ----------
    bodies : the bodies; their order fixes the layout of ``q``.
    joints : one joint per body (the joint whose child it is), in any order.
    gravity : (3,) gravitational acceleration, m/s^2.
    reference_point : (3,) point about which angular momentum is taken, m.
    """

    bodies: list[RigidBody]
    joints: list[Joint]
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    reference_point: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self.joints = _sort_joints(self.bodies, self.joints)
        self.gravity = np.asarray(self.gravity, float).reshape(3)
        self.reference_point = np.asarray(self.reference_point, float).reshape(3)
        self.body_index = {b.name: k for k, b in enumerate(self.bodies)}
        self.joint_by_name = {j.name: j for j in self.joints}
        offsets = np.cumsum([0] + [j.n_dof for j in self.joints])
        self.dof_slices = {
            j.name: slice(int(a), int(b))
            for j, a, b in zip(self.joints, offsets[:-1], offsets[1:], strict=True)
        }
        self.n_bodies = len(self.bodies)
        self.n_q = BODY_COORDINATES * self.n_bodies
        self.n_dof = int(offsets[-1])
        self.n_constraints = 6 * self.n_bodies + sum(j.n_constraints for j in self.joints)
        if self.n_q - self.n_constraints != self.n_dof:
            msg = "constraint count and degrees of freedom do not add up"  # guards new joint types
            raise ModelError(msg)
        self.mass_matrix = np.zeros((self.n_q, self.n_q))
        for k, b in enumerate(self.bodies):
            self.mass_matrix[self.body_slice(k), self.body_slice(k)] = b.mass_matrix
        self.total_mass = float(sum(b.mass for b in self.bodies))

    # -- layout -------------------------------------------------------------------------------
    def body_slice(self, body: str | int) -> slice:
        """The entries of one body (by name or index) in q, p and redundant forces (12K,)."""
        return body_slice(body if isinstance(body, int) else self.body_index[body])

    def body_q(self, q, name: str):
        """The 12 coordinates of one body of q (12K,), symbolic or numeric."""
        return q[self.body_slice(name)]

    def body_coordinates(self, q: np.ndarray, name: str) -> np.ndarray:
        """The 12 coordinates of one body at every node of numeric q (..., 12K): (..., 12)."""
        return np.asarray(q)[..., self.body_slice(name)]

    def _pair(self, q: ca.SX, joint: Joint):
        q_p = None if joint.parent is None else self.body_q(q, joint.parent)
        return q_p, self.body_q(q, joint.child)

    def body_point(self, q: ca.SX, body: str, rho) -> ca.SX:
        """Global position (m) of the point ``rho`` (body components from the COM)."""
        return body_point(self.body_q(q, body), rho)

    def body_point_numeric(self, q: np.ndarray, body: str, rho) -> np.ndarray:
        """:meth:`body_point` of numeric q (..., 12K): positions (..., 3), m."""
        return body_point_numeric(self.body_coordinates(q, body), rho)

    # -- constraints --------------------------------------------------------------------------
    def constraints(self, q: ca.SX) -> ca.SX:
        """g(q): internal constraints of every body (6 each), then each joint's, eq. (5.3)."""
        parts = [internal_constraints(self.body_q(q, b.name)) for b in self.bodies]
        parts += [j.constraints(*self._pair(q, j)) for j in self.joints]
        return ca.vertcat(*parts)

    def constraint_jacobian(self, q: ca.SX) -> ca.SX:
        """G(q) = dg/dq assembled from the explicit blocks (5.4), (5.17), (5.23), (5.37)."""
        rows = []
        for b in self.bodies:
            row = ca.SX.zeros(6, self.n_q)
            row[:, self.body_slice(b.name)] = internal_constraint_jacobian(self.body_q(q, b.name))
            rows.append(row)
        for j in self.joints:
            if j.n_constraints == 0:
                continue
            jac_p, jac_c = j.constraint_jacobian(*self._pair(q, j))
            row = ca.SX.zeros(j.n_constraints, self.n_q)
            row[:, self.body_slice(j.child)] = jac_c
            if jac_p is not None:
                row[:, self.body_slice(j.parent)] = jac_p
            rows.append(row)
        return ca.vertcat(*rows)

    def joint_constraint_rows(self) -> dict[str, slice]:
        """Rows of each joint's external constraints in g (and of its multipliers)."""
        start, out = 6 * self.n_bodies, {}
        for j in self.joints:
            out[j.name] = slice(start, start + j.n_constraints)
            start += j.n_constraints
        return out

    # -- velocities and the null space --------------------------------------------------------
    def twists(self, q: ca.SX, nu: ca.SX) -> dict[str, tuple[ca.SX, ca.SX]]:
        """(v, omega) of every body for generalised velocities ``nu`` (n_dof,)."""
        out: dict[str, tuple[ca.SX, ca.SX]] = {}
        zero = ca.SX.zeros(3)
        for j in self.joints:
            q_p, q_c = self._pair(q, j)
            v_p, w_p = (zero, zero) if j.parent is None else out[j.parent]
            out[j.child] = j.child_twist(q_p, q_c, v_p, w_p, nu[self.dof_slices[j.name]])
        return out

    def velocity(self, q: ca.SX, nu: ca.SX) -> ca.SX:
        """q-dot = P(q) nu: body blocks ``(v, omega x d_I)`` of eq. (5.7)."""
        tw = self.twists(q, nu)
        parts = []
        for b in self.bodies:
            v, w = tw[b.name]
            parts.append(internal_null_space(self.body_q(q, b.name)) @ ca.vertcat(v, w))
        return ca.vertcat(*parts)

    def null_space(self, q: ca.SX) -> ca.SX:
        """Null space matrix P(q) (12K, n_dof) with G P = 0, eqs. (5.11), (5.18)-(5.34)."""
        nu = ca.SX.sym("nu", self.n_dof)
        return ca.jacobian(self.velocity(q, nu), nu)  # velocity is linear in nu

    # -- nodal reparametrisation --------------------------------------------------------------
    def reparametrise(self, u: ca.SX, q: ca.SX) -> ca.SX:
        """q_next = F(u, q), eqs. (4.13), (5.8), (5.19), (5.25), (5.27), (5.33), (5.35).

        Every body's directors are rotated by its increment; its centre of mass follows from the
        updated joint point, so every constraint holds to round-off at q_next.
        """
        new: dict[str, ca.SX] = {}
        rot: dict[str, tuple[ca.SX, ca.SX]] = {}
        for j in self.joints:
            q_p, q_c = self._pair(q, j)
            u_j = u[self.dof_slices[j.name]]
            if isinstance(j, FreeJoint):
                du, rot_c, w_c = j.free_increment(u_j)
                phi_next = centre_of_mass(q_c) + du
            else:
                rot_p, w_p = (ca.SX.eye(3), ca.SX.zeros(3)) if j.parent is None else rot[j.parent]
                rot_c, w_c = j.child_increment(q_p, q_c, rot_p, w_p, u_j)
                if j.parent is None:
                    joint_next = ca.SX(j.point_parent)
                else:
                    joint_next = body_point(new[j.parent], j.point_parent)
                phi_next = joint_next - rot_c @ body_vector(q_c, j.point_child)
            rot[j.child] = (rot_c, w_c)
            d_next = [rot_c @ d for d in directors(q_c)]
            new[j.child] = ca.vertcat(phi_next, *d_next)
        return ca.vertcat(*[new[b.name] for b in self.bodies])

    # -- minimal coordinates ------------------------------------------------------------------
    def configuration(self, theta: ca.SX) -> ca.SX:
        """q(theta): configuration of the minimal coordinates (joint angles, rad; a free joint's
        COM position (m) and X-Y-Z Cardan angles). theta stacks the joints like u."""
        new: dict[str, ca.SX] = {}
        for j in self.joints:
            th = theta[self.dof_slices[j.name]]
            if isinstance(j, FreeJoint):
                R_c = j.relative_rotation(None, th[3:6])
                phi = th[0:3]
            else:
                R_p = ca.SX.eye(3) if j.parent is None else rotation_matrix(new[j.parent])
                R_c = j.relative_rotation(R_p, th)
                joint_pt = (
                    ca.SX(j.point_parent)
                    if j.parent is None
                    else body_point(new[j.parent], j.point_parent)
                )
                phi = joint_pt - R_c @ ca.SX(j.point_child)
            new[j.child] = ca.vertcat(phi, R_c[:, 0], R_c[:, 1], R_c[:, 2])
        return ca.vertcat(*[new[b.name] for b in self.bodies])

    def configuration_function(self) -> ca.Function:
        """:meth:`configuration` as a named Function ``theta -> q``."""
        th = ca.SX.sym("theta", self.n_dof)
        return ca.Function("configuration", [th], [self.configuration(th)], ["theta"], ["q"])

    def minimal_coordinates_function(self) -> ca.Function:
        """:meth:`minimal_coordinates` as a named Function ``q -> theta``."""
        q = ca.SX.sym("q", self.n_q)
        return ca.Function(
            "minimal_coordinates", [q], [self.minimal_coordinates(q)], ["q"], ["theta"]
        )

    def joint_angles(self, q: ca.SX) -> dict[str, ca.SX]:
        """Joint angles (rad) computed from the directors, one (r_J,) entry per joint.

        Revolute: the angle about the axis; cardan: about the parent axis, then about the
        child axis; spherical: intrinsic X-Y-Z Cardan angles of the child in the parent frame;
        free: X-Y-Z Cardan angles of the body in the global frame (3 entries).
        """
        out = {}
        for j in self.joints:
            q_p, q_c = self._pair(q, j)
            R_p = ca.SX.eye(3) if q_p is None else rotation_matrix(q_p)
            out[j.name] = j.angles(R_p, rotation_matrix(q_c))
        return out

    def minimal_coordinates(self, q: ca.SX) -> ca.SX:
        """theta(q), the inverse of :meth:`configuration` (stacked like u)."""
        angles = self.joint_angles(q)
        parts = []
        for j in self.joints:
            if isinstance(j, FreeJoint):
                parts.append(centre_of_mass(self.body_q(q, j.child)))
            parts.append(angles[j.name])
        return ca.vertcat(*parts)

    # -- forces -------------------------------------------------------------------------------
    def potential(self, q: ca.SX) -> ca.SX:
        """Gravitational potential ``-sum m_k g . phi_k`` (J)."""
        return -sum(
            b.mass * ca.dot(ca.SX(self.gravity), centre_of_mass(self.body_q(q, b.name)))
            for b in self.bodies
        )

    def gravity_force(self) -> ca.DM:
        """The redundant force (12K,) of gravity: ``m_k g`` on every centre of mass (N)."""
        return ca.vertcat(
            *[ca.vertcat(ca.DM(b.mass * self.gravity), ca.DM.zeros(9)) for b in self.bodies]
        )

    def joint_forces(self, q: ca.SX, tau: ca.SX) -> ca.SX:
        """Redundant forces f = B(q) tau (12K,) of joint torques tau (n_dof,), eq. (5.13)."""
        f = ca.SX.zeros(self.n_q)
        for j in self.joints:
            q_p, q_c = self._pair(q, j)
            force, t_child, t_parent = j.torques(q_p, q_c, tau[self.dof_slices[j.name]])
            f[self.body_slice(j.child)] += redundant_wrench(q_c, force, t_child)
            if q_p is not None:
                f[self.body_slice(j.parent)] += redundant_wrench(q_p, ca.SX.zeros(3), t_parent)
        return f

    def input_matrix(self, q: ca.SX) -> ca.SX:
        """B(q) (12K, n_dof) of eqs. (5.13)-(5.14) for joint torques."""
        tau = ca.SX.sym("tau", self.n_dof)
        return ca.jacobian(self.joint_forces(q, tau), tau)

    def point_force(self, q: ca.SX, body: str, rho, force: ca.SX) -> ca.SX:
        """Redundant force (12K,) of a force (N) at the body point rho, eqs. (5.9)-(5.10)."""
        qb = self.body_q(q, body)
        f = ca.SX.zeros(self.n_q)
        torque = ca.cross(body_vector(qb, rho), force)
        f[self.body_slice(body)] = redundant_wrench(qb, force, torque)
        return f

    def reactions(self, q: ca.SX, lam: ca.SX) -> dict[str, tuple[ca.SX, ca.SX]]:
        """Per joint: (force, couple) the parent exerts on the child (N, N m), global frame."""
        rows = self.joint_constraint_rows()
        out = {}
        for j in self.joints:
            if j.n_constraints:
                out[j.name] = child_reaction(j, *self._pair(q, j), lam[rows[j.name]])
        return out

    # -- momenta ------------------------------------------------------------------------------
    def angular_momentum(self, q: ca.SX, p: ca.SX) -> ca.SX:
        """``sum_k (phi_k - x0) x p_phi,k + sum_I d_I x p_dI`` (kg m^2/s) about x0."""
        x0 = ca.SX(self.reference_point)
        L = ca.SX.zeros(3)
        for k in range(self.n_bodies):
            qk, pk = q[self.body_slice(k)], p[self.body_slice(k)]
            L += ca.cross(centre_of_mass(qk) - x0, centre_of_mass(pk))
            for d, p_d in zip(directors(qk), directors(pk), strict=True):
                L += ca.cross(d, p_d)
        return L

    def moment(self, q: ca.SX, f: ca.SX) -> ca.SX:
        """Moment (N m) about x0 of redundant forces f: the pairing with rotations."""
        return self.angular_momentum(q, f)
