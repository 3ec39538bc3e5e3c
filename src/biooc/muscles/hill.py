"""The two-component Hill-type muscle for optimal control, Maas (2014) sec. 6.1.2.

The muscle force of an interval is ``F = fl(l) fv(v) act F_max + k_p l`` (6.19) with the
parabolic force-length relation (6.21) and the Hill force-velocity hyperbola (6.22). Both
curves are made smooth and strictly positive everywhere, so that an interior point solver
never meets a kink, a pole or a zero plateau:

- :func:`force_length` equals the parabola (6.21) exactly wherever the parabola is at least
  :data:`FL_BLEND` and continues it below that level by a rational tail (C2, positive,
  decaying like ``1/(l - l_opt)^4`` far outside ``(l_min, 2 l_opt - l_min)``).
- :func:`force_velocity` equals the concentric hyperbola for ``v < -w`` and the eccentric
  hyperbola for ``v > w`` (``w = FV_BLEND_WIDTH |v_max|``), blends them by a quintic
  smoothstep in between (C2) and clamps the concentric branch smoothly for shortening faster
  than ``|v_max|`` (softplus, width :data:`FV_FLOOR`).

Every function takes and returns CasADi expressions (SX, MX or DM); plain numbers are
converted to DM. Lengths in m, velocities in m/s (negative = shortening), forces in N.

Eccentric branch
----------------
The extracted thesis text of (6.9)/(6.22) reads ``B1 / (v/v_max - B2) + B3``, which with
Table C.1 (B1 = 1.4, B2 = 0.0525, B3 = 0.021) gives fv(0) = -26.6. The form

    fv(v) = B1 + B3 / (v/v_max - B2),    v >= 0  (v_max < 0)

is the mirrored hyperbola of van Soest & Bobbert (1993) as used by Siebert et al. (2008):
it gives fv(0) = B1 - B3/B2 = 1.4 - 0.4 = 1 exactly, rises monotonically towards B1 = 1.4
for fast lengthening, stays in [1, 1.4), and its slope at v = 0, ``B3 / (B2^2 |v_max|)
= 7.619/|v_max|``, equals the concentric slope ``(1 + 1/gamma)/|v_max| = 7.623/|v_max|`` to
0.05 %. So the parameters were fitted for a C1 join and this is the form read here; the
small window blend only removes the remaining 0.05 % slope jump.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca

L_MIN_RATIO = 0.5
"""l_min / l_opt of every arm muscle (thesis 6.1.2.1: one ratio for all muscles). With 0.5
the parabola (6.21) is positive for l in (0.5, 1.5) l_opt, which keeps fl in its parabolic
part over the anatomical range of the reference arm; the lead engineer may tune it."""

FL_BLEND = 0.05
"""Level of fl below which (6.21) is replaced by the smooth positive tail. The switch lies
``~ FL_BLEND/2 (l_opt - l_min)`` (2.5 %) inside each end of the parabolic range; at the
ends fl = FL_BLEND/3 instead of 0."""

FV_BLEND_WIDTH = 0.01
"""Half width of the velocity window, as a fraction of |v_max|, over which the concentric
and eccentric branches of (6.22) are blended."""

FV_FLOOR = 0.01
"""Width of the softplus that keeps the concentric branch positive for v below v_max
(there (6.22) turns negative and tends to -gamma). Deviation from (6.22) is below
``FV_FLOOR * exp(-fv/FV_FLOOR)``, i.e. < 1e-12 where fv > 0.25."""


def _ca(x):
    """CasADi form of an argument: SX/MX/DM are passed through, numbers become DM."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return x
    return ca.DM(x)


def force_length(l, l_opt, l_min):
    """Force-length factor fl(l) (-), the parabola of Maas (2014) eq. (6.21), made smooth.

    With the parabola ``p(l) = 1 - (l - l_opt)^2 / (l_opt - l_min)^2``::

        fl = p                               where p >= FL_BLEND = delta
        fl = delta / (1 - y + y^2),  y = (p - delta)/delta,   where p < delta

    The tail matches value, first and second derivative of p at p = delta (so fl is C2 in l),
    is positive, decreases monotonically away from ``l_opt`` and decays like
    ``1/(l - l_opt)^4``: no kink and no zero plateau. Inside ``(l_min, 2 l_opt - l_min)``
    fl equals (6.21) exactly except within ~2.5 % of ``l_opt - l_min`` of either end
    (largest deviation ``delta/3`` at the ends).

    Parameters
    ----------
    l : muscle length, m (scalar or column).
    l_opt : optimal length (fl = 1), m.
    l_min : lower end of the parabolic range, m (``0 < l_min < l_opt``).

    Returns
    -------
    fl : same shape as ``l``, in (0, 1].

    References
    ----------
    Maas (2014), eq. (6.21), Fig. 6.16.
    """
    l = _ca(l)
    p = 1 - (l - l_opt) ** 2 / (l_opt - l_min) ** 2
    delta = FL_BLEND
    y = (p - delta) / delta
    # evaluate the tail at min(y, 0) only, so the unused branch stays bounded
    y_t = ca.fmin(y, 0)
    tail = delta / (1 - y_t + y_t**2)
    return ca.if_else(p >= delta, p, tail)


def _smoothstep(s):
    """Quintic smoothstep on [0, 1] (C2), clipped outside."""
    s = ca.fmin(ca.fmax(s, 0), 1)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _softplus(x, width):
    """width * log(1 + exp(x/width)), evaluated without overflow."""
    z = x / width
    return width * (ca.fmax(z, 0) + ca.log1p(ca.exp(-ca.fabs(z))))


def force_velocity(v, v_max, gamma, B1, B2, B3):
    """Force-velocity factor fv(v) (-) of Maas (2014) eq. (6.22), made smooth and bounded.

    Concentric (v < 0): ``fv_c = (v_max - v) / (v_max + v/gamma)``, the Hill hyperbola.
    Eccentric (v >= 0): ``fv_e = B1 + B3 / (v/v_max - B2)``, the mirrored hyperbola of van
    Soest & Bobbert (1993) (see the module docstring for why this form).

    The result is ``(1 - s) softplus(fv_c) + s fv_e`` with ``s`` a quintic smoothstep from
    ``v = -w`` to ``v = w``, ``w = FV_BLEND_WIDTH |v_max|``: C2 everywhere, fv(0) = 1 (both
    branches are 1 there), positive, monotone increasing in v, bounded by B1. For v below
    v_max the softplus keeps the concentric branch small and positive (it tends to
    ``FV_FLOOR exp(-gamma/FV_FLOOR)``) instead of turning negative.

    Parameters
    ----------
    v : muscle velocity, m/s (negative = shortening).
    v_max : maximal shortening velocity, m/s, negative.
    gamma : curvature of the hyperbola (-).
    B1, B2, B3 : eccentric parameters (-); B1 is the limit for fast lengthening.

    Returns
    -------
    fv : same shape as ``v``, in (0, B1).

    References
    ----------
    Maas (2014), eqs. (6.9), (6.22), Table C.1; van Soest & Bobbert (1993); Siebert et al.
    (2008).
    """
    v = _ca(v)
    w = FV_BLEND_WIDTH * abs(v_max)
    # each branch is evaluated only on its side of the window (poles at v = -gamma v_max > 0
    # and v = B2 v_max < 0 lie outside), so no inf/nan enters values or derivatives
    v_c = ca.fmin(v, w)
    v_e = ca.fmax(v, -w)
    fv_c = _softplus((v_max - v_c) / (v_max + v_c / gamma), FV_FLOOR)
    fv_e = B1 + B3 / (v_e / v_max - B2)
    s = _smoothstep((v + w) / (2 * w))
    return (1 - s) * fv_c + s * fv_e


@dataclass(frozen=True, kw_only=True)
class MuscleParameters:
    """Parameters of a two-component Hill muscle (6.19).

    Parameters
    ----------
    name : muscle name (Table C.2 abbreviation for the arm muscles).
    l_opt : optimal length, m.
    l_min_ratio : l_min / l_opt (-), default :data:`L_MIN_RATIO`.
    F_max : maximal isometric force F_im_max, N.
    PCSA : physiological cross-sectional area, m^2 (documentation; not in (6.19)).
    v_max : maximal shortening velocity, m/s, negative; ``None`` gives -10 l_opt per second
        (inside the thesis' range -2 .. -20 l_opt/s).
    gamma, B1, B2, B3 : force-velocity parameters (-), Table C.1.
    k_p : parallel stiffness, N/m. The thesis gives no value for the arm muscles, so 0.
    tendon_slack_length : m. With a rigid tendon (imported OpenSim muscles) the fibre
        length along the tendon is the path length minus it; 0 (the thesis' muscles): the
        fibre is the whole path.
    pennation_at_optimal : pennation angle (rad) at ``l_opt``; the fibres keep the width
        ``l_opt sin(pennation_at_optimal)`` (see :func:`fibre_kinematics`).
    """

    name: str
    l_opt: float
    l_min_ratio: float = L_MIN_RATIO
    F_max: float
    PCSA: float = 0.0
    v_max: float | None = None
    gamma: float = 0.151
    B1: float = 1.4
    B2: float = 0.0525
    B3: float = 0.021
    k_p: float = field(default=0.0)
    tendon_slack_length: float = 0.0
    pennation_at_optimal: float = 0.0

    def __post_init__(self) -> None:
        if self.v_max is None:
            object.__setattr__(self, "v_max", -10.0 * self.l_opt)
        if self.k_p is None:
            object.__setattr__(self, "k_p", 0.0)

    @property
    def l_min(self) -> float:
        """Lower end of the parabolic force-length range, m."""
        return self.l_min_ratio * self.l_opt


def fibre_kinematics(l, v, params: MuscleParameters):
    """Fibre length (m), fibre velocity (m/s) and ``cos`` of the pennation angle of a muscle
    with a rigid tendon and constant width.

    The fibre projection along the tendon is ``l - l_s`` (path length minus tendon slack
    length), the width ``w = l_opt sin(alpha_opt)``, so ``l_f = sqrt((l - l_s)^2 + w^2)``,
    ``cos alpha = (l - l_s) / l_f`` and ``v_f = v cos alpha``. Without tendon and pennation
    (the thesis' muscles) this is ``(l, v, 1)`` exactly.
    """
    p = params
    if p.tendon_slack_length == 0 and p.pennation_at_optimal == 0:
        return _ca(l), _ca(v), 1.0
    w = p.l_opt * math.sin(p.pennation_at_optimal)
    along = _ca(l) - p.tendon_slack_length
    if w == 0:
        return along, _ca(v), 1.0
    l_f = ca.sqrt(along**2 + w * w)
    cos_a = along / l_f
    return l_f, _ca(v) * cos_a, cos_a


def force_factors(l, v, params: MuscleParameters):
    """(fl, fv) of a muscle at path length ``l`` (m) and path velocity ``v`` (m/s), on the
    fibre (:func:`fibre_kinematics`)."""
    p = params
    l_f, v_f, _ = fibre_kinematics(l, v, p)
    return (
        force_length(l_f, p.l_opt, p.l_min),
        force_velocity(v_f, p.v_max, p.gamma, p.B1, p.B2, p.B3),
    )


def muscle_force(act, l, v, params: MuscleParameters):
    """Muscle force ``F = fl(l) fv(v) act F_max + k_p l`` (N), Maas (2014) eq. (6.19).

    Parameters
    ----------
    act : activation (-), in [0, 1].
    l : muscle length, m. In the discrete scheme the length at t_n.
    v : muscle velocity, m/s; in the discrete scheme ``(l_n+1 - l_n)/dt``.
    params : the muscle's parameters.

    Returns
    -------
    F : tension, N (positive pulls origin and insertion together). With a tendon slack
        length or pennation, the active fibre force projected on the tendon,
        ``fl(l_f) fv(v_f) act F_max cos(alpha)`` (:func:`fibre_kinematics`).

    References
    ----------
    Maas (2014), eqs. (6.19)-(6.22).
    """
    p = params
    _, _, cos_a = fibre_kinematics(l, v, p)
    fl, fv = force_factors(l, v, p)
    return fl * fv * _ca(act) * p.F_max * cos_a + p.k_p * _ca(l)


def muscle_force_function(params: MuscleParameters) -> ca.Function:
    """Named ``casadi.Function`` ``hill_force_<name>``: (act, l, v) -> (force, fl, fv)."""
    act, l, v = ca.SX.sym("act"), ca.SX.sym("l"), ca.SX.sym("v")
    p = params
    return ca.Function(
        f"hill_force_{p.name}",
        [act, l, v],
        [
            muscle_force(act, l, v, p),
            *force_factors(l, v, p),
        ],
        ["act", "l", "v"],
        ["force", "fl", "fv"],
    )


def _arm_muscle(name: str, l_opt: float, pcsa_cm2: float, F_max: float) -> MuscleParameters:
    return MuscleParameters(name=name, l_opt=l_opt, PCSA=pcsa_cm2 * 1e-4, F_max=F_max)


ARM_MUSCLES: dict[str, MuscleParameters] = {
    m.name: m
    for m in (
        _arm_muscle("BIC", 0.331, 5.1, 435.6),
        _arm_muscle("BRD", 0.274, 1.2, 261.3),
        _arm_muscle("ECRL", 0.315, 1.5, 304.9),
        _arm_muscle("BRA", 0.263, 5.4, 987.3),
        _arm_muscle("PT", 0.150, 2.8, 566.2),
        _arm_muscle("SUP", 0.150, 2.8, 476.0),
        _arm_muscle("TRI", 0.365, 14.9, 624.3),
    )
}
"""The seven elbow muscles of Maas (2014) Table C.2 (l_opt in m, PCSA in m^2, F_max in N),
with v_max = -10 l_opt/s, the force-velocity parameters of Table C.1 and l_min/l_opt =
:data:`L_MIN_RATIO`."""
