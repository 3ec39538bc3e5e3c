"""A rigid body in the director formulation, Maas (2014) sec. 5.1.

The configuration of a body is ``q = (phi, d1, d2, d3)`` in R^12: the centre of mass and three
orthonormal directors along the principal axes of inertia.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from biooc.errors import ModelError
from biooc.mechanics.rotation import skew


@dataclass(frozen=True)
class RigidBody:
    """Mass properties of a rigid body.

    Parameters
    ----------
    name : body name.
    mass : kg.
    inertia : principal moments of inertia J11, J22, J33 about the centre of mass, kg m^2.
    """

    name: str
    mass: float
    inertia: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not self.mass > 0:
            msg = f"body {self.name!r}: mass must be positive, found {self.mass} kg"
            raise ModelError(msg)
        J = np.asarray(self.inertia, dtype=float)
        if np.any(J <= 0) or np.any(J.sum() - J + 1e-15 * J.sum() < J):
            msg = (
                f"body {self.name!r}: principal inertia {tuple(float(x) for x in J)} kg m^2 "
                "must be positive and satisfy J_i <= J_j + J_k"
            )
            raise ModelError(msg)

    @property
    def euler_tensor(self) -> np.ndarray:
        """Principal values of Euler's tensor ``E = tr(J)/2 I - J`` (kg m^2), eq. (5.5)."""
        J = np.asarray(self.inertia, dtype=float)
        return 0.5 * J.sum() - J

    @property
    def mass_matrix(self) -> np.ndarray:
        """Constant 12x12 mass matrix ``diag(M I, E1 I, E2 I, E3 I)``, eq. (5.6)."""
        diag = np.repeat(np.concatenate([[self.mass], self.euler_tensor]), 3)
        return np.diag(diag)


BODY_COORDINATES = 12
"""Numbers per body in ``q``: the centre of mass ``phi`` (``q[0:3]``), then the directors
d1, d2, d3 (``q[3:6]``, ``q[6:9]``, ``q[9:12]``)."""


def body_slice(k: int) -> slice:
    """The entries of body k in a chain's q, p or redundant force (12K,)."""
    return slice(BODY_COORDINATES * k, BODY_COORDINATES * (k + 1))


def centre_of_mass(q):
    """The centre of mass phi (3,) of a body configuration q (12,), m; of numeric
    configurations (..., 12), (..., 3)."""
    if isinstance(q, np.ndarray):
        return q[..., 0:3]
    return q[0:3]


def directors(q) -> tuple:
    """The directors d1, d2, d3 of a body configuration q (12,) (or of any 12-vector laid out
    like it, e.g. a body's momentum or redundant force); of numeric (..., 12), each (..., 3)."""
    if isinstance(q, np.ndarray):
        return q[..., 3:6], q[..., 6:9], q[..., 9:12]
    return q[3:6], q[6:9], q[9:12]


def rotation_matrix(q: ca.SX) -> ca.SX:
    """``R = [d1 d2 d3]``: maps body components to global components."""
    return ca.horzcat(*directors(q))


def body_vector(q: ca.SX, components) -> ca.SX:
    """Global vector ``rho_I d_I`` of body components ``rho`` (3,)."""
    d1, d2, d3 = directors(q)
    return components[0] * d1 + components[1] * d2 + components[2] * d3


def body_point(q: ca.SX, rho) -> ca.SX:
    """Global position ``phi + rho_I d_I`` (m) of the body point with body components ``rho``
    (3,) from the centre of mass, Maas (2014) eq. (5.9)."""
    return centre_of_mass(q) + body_vector(q, rho)


def body_point_numeric(q: np.ndarray, rho) -> np.ndarray:
    """:func:`body_point` of numeric configurations q (..., 12): positions (..., 3), m.

    The same operations in the same order as the symbolic twin, so equal bit for bit.
    """
    q = np.asarray(q, float)
    rho = np.asarray(rho, float)
    d1, d2, d3 = directors(q)
    return centre_of_mass(q) + (rho[0] * d1 + rho[1] * d2 + rho[2] * d3)


def rotation_matrix_numeric(q: np.ndarray) -> np.ndarray:
    """:func:`rotation_matrix` of numeric configurations q (..., 12): (..., 3, 3), columns
    d1, d2, d3."""
    return np.stack(directors(np.asarray(q, float)), axis=-1)


def internal_constraints(q: ca.SX) -> ca.SX:
    """The six orthonormality constraints of the directors, eq. (5.3)."""
    d1, d2, d3 = directors(q)
    return ca.vertcat(
        0.5 * (ca.dot(d1, d1) - 1),
        0.5 * (ca.dot(d2, d2) - 1),
        0.5 * (ca.dot(d3, d3) - 1),
        ca.dot(d1, d2),
        ca.dot(d2, d3),
        ca.dot(d3, d1),
    )


def internal_constraint_jacobian(q: ca.SX) -> ca.SX:
    """Jacobian (6, 12) of the internal constraints, eq. (5.4)."""
    d1, d2, d3 = directors(q)
    z = ca.SX.zeros(1, 3)
    return ca.vertcat(
        ca.horzcat(z, d1.T, z, z),
        ca.horzcat(z, z, d2.T, z),
        ca.horzcat(z, z, z, d3.T),
        ca.horzcat(z, d2.T, d1.T, z),
        ca.horzcat(z, z, d3.T, d2.T),
        ca.horzcat(z, d3.T, z, d1.T),
    )


def internal_null_space(q: ca.SX) -> ca.SX:
    """Internal null space matrix (12, 6) mapping (v, omega) to q-dot, eq. (5.7)."""
    d1, d2, d3 = directors(q)
    eye, zero = ca.SX.eye(3), ca.SX.zeros(3, 3)
    return ca.vertcat(
        ca.horzcat(eye, zero),
        ca.horzcat(zero, -skew(d1)),
        ca.horzcat(zero, -skew(d2)),
        ca.horzcat(zero, -skew(d3)),
    )


def lever_arm_matrix(rho: ca.SX) -> ca.SX:
    """Lever-arm matrix C_rb (6, 6) of a force applied at the global offset rho, eq. (5.10).

    ``C_rb @ (F, T) = (F, rho x F + T)``.
    """
    eye, zero = ca.SX.eye(3), ca.SX.zeros(3, 3)
    return ca.vertcat(ca.horzcat(eye, zero), ca.horzcat(skew(rho), eye))


def redundant_wrench(q: ca.SX, force: ca.SX, torque: ca.SX) -> ca.SX:
    """Redundant force (12,) of a force (N) at the centre of mass and a torque (N m).

    ``f = P_int diag(I, I/2) (F, T)``, the body block of eq. (5.14): the director forces
    ``T x d_I / 2`` have the resultant torque ``sum d_I x f_I = T``.
    """
    return internal_null_space(q) @ ca.vertcat(force, 0.5 * torque)
