"""Rotations as CasADi expressions: skew matrices and the exponential map (Rodrigues).

References
----------
Maas (2014), eqs. (3.23)-(3.24).
"""

from __future__ import annotations

import casadi as ca

# Below this squared angle the exponential map uses its Taylor series, so that value and every
# derivative stay finite at theta = 0 (sqrt has an infinite derivative there).
_SMALL_ANGLE_SQ = 1e-8


def skew(a: ca.SX) -> ca.SX:
    """Skew-symmetric matrix of a 3-vector, ``skew(a) @ b == cross(a, b)``, Maas (2014) (3.23)."""
    return ca.vertcat(
        ca.horzcat(0, -a[2], a[1]),
        ca.horzcat(a[2], 0, -a[0]),
        ca.horzcat(-a[1], a[0], 0),
    )


def _sinc_and_versine(angle_sq: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``sin(a)/a`` and ``(1 - cos a)/a**2`` as smooth functions of ``a**2``."""
    small = angle_sq < _SMALL_ANGLE_SQ
    # the exact branch is only evaluated where angle_sq >= _SMALL_ANGLE_SQ; if_else zeroes the
    # branch not taken, so its NaN at zero never reaches values or derivatives
    safe = ca.if_else(small, 1.0, angle_sq)
    angle = ca.sqrt(safe)
    sinc_exact = ca.sin(angle) / angle
    vers_exact = (1 - ca.cos(angle)) / safe
    sinc_series = 1 - angle_sq / 6 + angle_sq**2 / 120
    vers_series = 0.5 - angle_sq / 24 + angle_sq**2 / 720
    return ca.if_else(small, sinc_series, sinc_exact), ca.if_else(small, vers_series, vers_exact)


def rodrigues(theta: ca.SX) -> ca.SX:
    """Rotation matrix ``exp(skew(theta))`` of a rotation vector (m: none, rad).

    Parameters
    ----------
    theta : (3,) rotation vector in the global frame, rad.

    Returns
    -------
    (3, 3) rotation matrix, exactly orthogonal up to round-off for any theta.

    References
    ----------
    Maas (2014), eq. (3.24).
    """
    sinc, vers = _sinc_and_versine(ca.dot(theta, theta))
    hat = skew(theta)
    return ca.SX.eye(3) + sinc * hat + vers * (hat @ hat)


def axis_rotation(axis: ca.SX, angle: ca.SX) -> ca.SX:
    """Rotation by ``angle`` (rad) about a unit ``axis``: ``exp(angle * skew(axis))``."""
    hat = skew(axis)
    return ca.SX.eye(3) + ca.sin(angle) * hat + (1 - ca.cos(angle)) * (hat @ hat)


def cardan_xyz(angles: ca.SX) -> ca.SX:
    """Rotation ``Rx(a) Ry(b) Rz(c)`` of intrinsic X-Y-Z Cardan angles (rad)."""
    e = ca.SX.eye(3)
    return (
        axis_rotation(e[:, 0], angles[0])
        @ axis_rotation(e[:, 1], angles[1])
        @ axis_rotation(e[:, 2], angles[2])
    )


def cardan_xyz_angles(Q: ca.SX) -> ca.SX:
    """Inverse of :func:`cardan_xyz`: angles (a, b, c) in rad with b in [-pi/2, pi/2].

    Singular (gimbal lock) where ``|b| = pi/2``.
    """
    a = ca.atan2(-Q[1, 2], Q[2, 2])
    b = ca.atan2(Q[0, 2], ca.sqrt(Q[0, 0] ** 2 + Q[0, 1] ** 2))
    c = ca.atan2(-Q[0, 1], Q[0, 0])
    return ca.vertcat(a, b, c)
