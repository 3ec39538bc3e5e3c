"""The three-component Hill-type muscle for forward dynamics, Maas (2014) sec. 6.1.1.

A contractile component (CC) with a parallel elastic component (PEC), both in series with a
serial elastic component (SEC) (Fig. 6.1 left, Siebert et al. 2008):
``F_m = F_SEC = F_CC + F_PEC`` (6.1) with ``F_CC = fl fv A F_im`` (6.3).

Lengths (SI, m). The muscle length is ``l_m = l_ref + dl_CC + dl_SEC`` with
``l_ref = 44.8 mm`` (Table C.1 "l_m"): at ``l_m = l_ref`` the CC is at its optimal length
(``dl_CC = 0``, the origin of the lengths l1..l4 of (6.8)) and the SEC is slack. The PEC is
parallel to the CC and slack at the optimal CC length, ``dl_PEC = dl_CC``. (Table C.1 does
not state the reference lengths; with this reading a 0.05 kg mass hangs at rest on the
pre-activated muscle at ``l_m = 53.2 mm``, the start length of the thesis' Figs. 6.5-6.6.)

The state of the muscle is ``dl_CC``; per step of Fig. 6.2 the SEC and PEC elongations give
``F_m`` and ``F_PEC``, (6.3) gives ``fv``, the inverse of (6.9) the CC velocity ``v_CC`` and
the trapezoidal rule (6.10) the next ``dl_CC``.

Every curve works on floats / numpy arrays and on CasADi expressions alike (the branches are
selected by ``numpy.where`` or ``casadi.if_else``), so the same formulas give the numpy
per-step functions and the exact Jacobians of the implicit step.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from biooc.errors import SimulationError

FL_FLOOR = 1e-3
"""Lower bound of fl in the division of (6.3): outside [l1, l4] fl = 0 and fv would be
undefined (the thesis guards the activation by A0 only)."""

FV_HIGH = 1.35
"""Above this fv the inverse of the eccentric hyperbola (pole at fv = B1 = 1.4) is continued
linearly (C1); below fv = 0 the concentric inverse is continued linearly (C1). (6.3) can
yield such fv when the activation or fl drop faster than the SEC force (thesis 6.1.2)."""


PEC_CAP = 0.1
"""PEC elongation (m) beyond which (6.7) is continued linearly."""


# -- backend-neutral elementary functions ----------------------------------------------------
def _symbolic(*xs) -> bool:
    return any(isinstance(x, (ca.SX, ca.MX)) for x in xs)


def _where(c, a, b):
    if _symbolic(c, a, b):
        return ca.if_else(c, a, b)
    return np.where(c, a, b)


def _fmin(a, b):
    return ca.fmin(a, b) if _symbolic(a, b) else np.minimum(a, b)


def _fmax(a, b):
    return ca.fmax(a, b) if _symbolic(a, b) else np.maximum(a, b)


def _exp(x):
    return ca.exp(x) if _symbolic(x) else np.exp(x)


# -- parameters ------------------------------------------------------------------------------
@dataclass(frozen=True)
class ThreeComponentParameters:
    """Parameters of the three-component model in SI units (Table C.1 is in mm, N, mm/s).

    Defaults: rat M. gastrocnemius medialis, Maas (2014) Table C.1 (Till et al. 2008).

    Parameters
    ----------
    l1, l2, l3, l4 : CC lengths of the piecewise-linear fl (6.8), relative to the optimum, m.
    fc : fl at l2 (-).
    v_max : maximal CC shortening velocity, m/s (negative).
    gamma : curvature of the concentric hyperbola (-).
    k1 : PEC force scale, N. k2 : PEC exponent, 1/m.
    F1 : SEC force at the exponential-linear transition, N. dl_sec1 : its elongation, m.
    ksh : SEC shape parameter (-).
    l_ref : muscle length with the CC at its optimum and the SEC slack, m.
    F_im : maximal isometric CC force, N.
    St : stimulus (-). A0 : pre-activation (-). c : activation time constant, s.
    B1, B2, B3 : eccentric force-velocity parameters (-).
    """

    l1: float = -7.23e-3
    l2: float = -2.5e-3
    l3: float = 1.05e-3
    l4: float = 21e-3
    fc: float = 0.84
    v_max: float = -0.1822
    gamma: float = 0.151
    k1: float = 0.4509
    k2: float = 83.6
    F1: float = 1.3482
    dl_sec1: float = 0.7427e-3
    ksh: float = 4.3555
    l_ref: float = 44.8e-3
    F_im: float = 11.2
    St: float = 1.0
    A0: float = 0.01
    c: float = 0.065
    B1: float = 1.4
    B2: float = 0.0525
    B3: float = 0.021

    @property
    def k_el(self) -> float:
        """Linear SEC stiffness beyond dl_sec1 (N/m), eq. (6.6): C1 join with (6.5)."""
        e = np.exp(self.ksh)
        return self.F1 / (e - 1) * self.ksh / self.dl_sec1 * e

    def scaled(self, factor: float) -> ThreeComponentParameters:
        """The same muscle with every force (F_im, k1, F1) multiplied by ``factor``."""
        return replace(self, F_im=self.F_im * factor, k1=self.k1 * factor, F1=self.F1 * factor)


RAT_GASTROCNEMIUS = ThreeComponentParameters()
"""Rat M. gastrocnemius medialis, Maas (2014) Table C.1, in SI units."""


# -- components ------------------------------------------------------------------------------
def sec_force(dl_sec, p: ThreeComponentParameters):
    """SEC force (N) of its elongation dl_sec (m), Maas (2014) eqs. (6.5)-(6.6).

    Exponential up to (dl_sec1, F1), linear with stiffness k_el beyond, zero when slack.
    """
    x = _fmin(dl_sec, p.dl_sec1)  # keeps the unused exponential bounded
    expo = p.F1 / (np.exp(p.ksh) - 1) * (_exp(p.ksh * x / p.dl_sec1) - 1)
    lin = p.F1 + p.k_el * (dl_sec - p.dl_sec1)
    return _where(dl_sec <= 0, 0 * dl_sec, _where(dl_sec < p.dl_sec1, expo, lin))


def sec_elongation(F, p: ThreeComponentParameters) -> float:
    """Inverse of :func:`sec_force` for F > 0 (m); 0 for F <= 0 (numbers only)."""
    if F <= 0:
        return 0.0
    if F < p.F1:
        return p.dl_sec1 / p.ksh * np.log1p(F * (np.exp(p.ksh) - 1) / p.F1)
    return p.dl_sec1 + (F - p.F1) / p.k_el


def pec_force(dl_pec, p: ThreeComponentParameters):
    """PEC force (N) of its elongation dl_pec (m), Maas (2014) eq. (6.7).

    Beyond :data:`PEC_CAP` (far outside any muscle's range) the exponential is continued
    linearly (C1), so that trial steps of adaptive integrators cannot overflow.
    """
    x = _fmin(_fmax(dl_pec, 0), PEC_CAP)
    expo = p.k1 * (_exp(p.k2 * x) - 1)
    slope = p.k1 * p.k2 * np.exp(p.k2 * PEC_CAP)
    return _where(dl_pec > PEC_CAP, expo + slope * (dl_pec - PEC_CAP), expo)


def cc_force_length(l_cc, p: ThreeComponentParameters):
    """Piecewise-linear force-length factor fl (-) of the CC length l_cc (m, relative to the
    optimum), Maas (2014) eq. (6.8)."""
    l1, l2, l3, l4, fc = p.l1, p.l2, p.l3, p.l4, p.fc
    rising1 = fc / (l2 - l1) * (l_cc - l1)
    rising2 = fc + (fc - 1) / l2 * (l_cc - l2)
    falling = 1 - (l_cc - l3) / (l4 - l3)
    one = 0 * l_cc + 1
    zero = 0 * l_cc
    return _where(
        l_cc < l1,
        zero,
        _where(
            l_cc <= l2,
            rising1,
            _where(l_cc <= 0, rising2, _where(l_cc <= l3, one, _where(l_cc <= l4, falling, zero))),
        ),
    )


def cc_force_velocity(v_cc, p: ThreeComponentParameters):
    """Force-velocity factor fv (-) of the CC velocity v_cc (m/s), Maas (2014) eq. (6.9).

    Concentric ``(v_max - v)/(v_max + v/gamma)``; eccentric ``B1 + B3/(v/v_max - B2)`` (the
    mirrored hyperbola, see :mod:`biooc.muscles.hill`). Exactly the inverse of
    :func:`cc_contraction_velocity`, including its linear continuations.
    """
    vm, g = p.v_max, p.gamma
    v_hi = _eccentric_velocity(FV_HIGH, p)
    s_hi = _eccentric_slope(FV_HIGH, p)
    s_lo = -vm * (1 + 1 / g)  # dv/dfv of the concentric inverse at fv = 0 (m/s)
    v_c = _fmin(_fmax(v_cc, vm), 0)
    v_e = _fmin(_fmax(v_cc, 0), v_hi)
    conc = (vm - v_c) / (vm + v_c / g)
    ecc = p.B1 + p.B3 / (v_e / vm - p.B2)
    below = (v_cc - vm) / s_lo
    above = FV_HIGH + (v_cc - v_hi) / s_hi
    return _where(v_cc < vm, below, _where(v_cc < 0, conc, _where(v_cc <= v_hi, ecc, above)))


def _eccentric_velocity(fv, p):
    return p.v_max * (p.B2 + p.B3 / (fv - p.B1))


def _eccentric_slope(fv, p):
    return -p.v_max * p.B3 / (fv - p.B1) ** 2


def cc_contraction_velocity(fv, p: ThreeComponentParameters):
    """CC velocity v_CC(fv) (m/s), the inverse of (6.9) used in Fig. 6.2.

    Concentric (0 <= fv < 1): ``v = v_max (1 - fv)/(1 + fv/gamma)``; eccentric
    (1 <= fv <= FV_HIGH): ``v = v_max (B2 + B3/(fv - B1))``. Below fv = 0 and above
    :data:`FV_HIGH` the inverse is continued linearly with the end slopes, so v_CC is finite,
    increasing and C1 for every fv.
    """
    vm, g = p.v_max, p.gamma
    f_c = _fmin(_fmax(fv, 0), 1)
    f_e = _fmin(_fmax(fv, 1), FV_HIGH)
    conc = vm * (1 - f_c) / (1 + f_c / g)
    ecc = _eccentric_velocity(f_e, p)
    below = vm - vm * (1 + 1 / g) * fv
    v_hi = _eccentric_velocity(FV_HIGH, p)
    above = v_hi + _eccentric_slope(FV_HIGH, p) * (fv - FV_HIGH)
    return _where(fv < 0, below, _where(fv < 1, conc, _where(fv <= FV_HIGH, ecc, above)))


# -- activation ------------------------------------------------------------------------------
def activation(t, p: ThreeComponentParameters, t_on: float = 0.0):
    """Activation A(t) (-) of one stimulation from t_on, Maas (2014) eq. (6.4):
    ``A = St - exp(-(t - t_on)/c)`` where that exceeds A0, else A0 (numbers or arrays)."""
    tau = np.maximum(np.asarray(t, float) - t_on, 0.0)
    return np.maximum(p.St - np.exp(-tau / p.c), p.A0)


def square_wave_activation(t, p: ThreeComponentParameters, period: float, duty: float = 0.5):
    """Activation (-) under a square-wave stimulus: on for ``duty * period`` from each
    multiple of ``period``, then off.

    On: (6.4) generalised to a start value A_k, ``A = St - (St - A_k) exp(-tau/c)`` (A_k = 0
    in the first cycle, so the first rise is (6.4) exactly, clamped at A0). Off: relaxation
    with the same time constant, ``A = A0 + (A_off - A0) exp(-tau/c)`` (the thesis sets A to
    A0 at once; a jump would ask the CC for an unbounded lengthening velocity). The start
    values follow the linear recursion ``A_k+1 = alpha + beta A_k`` in closed form, so A(t)
    is a pure function of time.
    """
    t = np.asarray(t, float)
    T_on, T_off = duty * period, (1 - duty) * period
    a, b = np.exp(-T_on / p.c), np.exp(-T_off / p.c)
    beta = a * b
    alpha = p.A0 + (p.St * (1 - a) - p.A0) * b
    A_fix = alpha / (1 - beta)
    k = np.floor(np.maximum(t, 0.0) / period)
    A_k = A_fix + (0.0 - A_fix) * beta**k
    tau = np.maximum(t, 0.0) - k * period
    on = p.St - (p.St - A_k) * np.exp(-np.minimum(tau, T_on) / p.c)
    A_end = p.St - (p.St - A_k) * a
    off = p.A0 + (A_end - p.A0) * np.exp(-np.maximum(tau - T_on, 0.0) / p.c)
    return np.maximum(np.where(tau < T_on, on, off), p.A0)


# -- the per-node evaluation and the step of Fig. 6.2 ----------------------------------------
class MuscleNode(NamedTuple):
    """Muscle quantities at one node (left column of Fig. 6.2)."""

    force: object  # F_m = F_SEC, N
    pec_force: object  # N
    fl: object  # -
    fv: object  # -
    v_cc: object  # m/s


def evaluate_node(l_m, dl_cc, act, p: ThreeComponentParameters) -> MuscleNode:
    """F_m, F_PEC, fl, fv (from (6.3)) and v_CC at a node, as in Fig. 6.2.

    Parameters
    ----------
    l_m : muscle length, m. dl_cc : CC length relative to its optimum, m.
    act : activation (-), >= A0. p : parameters.
    """
    F_sec = sec_force(l_m - p.l_ref - dl_cc, p)
    F_pec = pec_force(dl_cc, p)
    fl = cc_force_length(dl_cc, p)
    fv = (F_sec - F_pec) / (_fmax(fl, FL_FLOOR) * act * p.F_im)
    return MuscleNode(F_sec, F_pec, fl, fv, cc_contraction_velocity(fv, p))


def cc_velocity(l_m, dl_cc, act, p: ThreeComponentParameters):
    """d(dl_CC)/dt (m/s): the CC state equation for ODE integrators."""
    return evaluate_node(l_m, dl_cc, act, p).v_cc


def cc_step_residual(dl_cc_next, dl_cc_now, v_cc_now, l_m_next, act_next, dt, p):
    """Residual (m) of the trapezoidal rule (6.10) for the CC length:
    ``dl_next - dl_now - dt/2 (v_CC,n + v_CC,n+1)``.

    The extracted (6.10) reads ``(dl_n+1 - dl_n)/dt = 1/2 (v_n + v_n+1)``; this is the
    trapezoidal rule with its factor 1/2, used as such.
    """
    v_next = cc_velocity(l_m_next, dl_cc_next, act_next, p)
    return dl_cc_next - dl_cc_now - dt / 2 * (v_cc_now + v_next)


def update_cc_length(
    l_m_next: float,
    dl_cc_now: float,
    v_cc_now: float,
    act_next: float,
    dt: float,
    p: ThreeComponentParameters,
    tol: float = 1e-15,
) -> float:
    """dl_CC,n+1 (m) from (6.10) for a known next muscle length (scalar Newton with a
    bracketing fallback). Pure: returns the new CC length only."""

    def res(x):
        return float(cc_step_residual(x, dl_cc_now, v_cc_now, l_m_next, act_next, dt, p))

    x = dl_cc_now + dt * v_cc_now
    for _ in range(50):
        r = res(x)
        if abs(r) <= tol:
            return x
        h = 1e-9
        d = (res(x + h) - res(x - h)) / (2 * h)
        x_new = x - r / d
        if not np.isfinite(x_new) or abs(res(x_new)) >= abs(r):
            break
        x = x_new
    # the residual increases monotonically in dl_next (v_CC decreases in dl_CC): bracket it
    lo, hi = dl_cc_now - 1e-3, dl_cc_now + 1e-3
    while res(lo) > 0:
        lo -= 10 * (hi - lo)
    while res(hi) < 0:
        hi += 10 * (hi - lo)
    return brentq(res, lo, hi, xtol=1e-16, rtol=4 * np.finfo(float).eps)


def isometric_cc_length(l_m: float, act: float, p: ThreeComponentParameters) -> float:
    """dl_CC (m) with the muscle in isometric equilibrium (fv = 1, v_CC = 0) at length l_m:
    ``F_SEC(l_m - l_ref - dl) - F_PEC(dl) = fl(dl) act F_im``."""

    def res(x):
        return float(
            sec_force(l_m - p.l_ref - x, p) - pec_force(x, p) - cc_force_length(x, p) * act * p.F_im
        )

    hi = l_m - p.l_ref
    lo = hi - 0.01
    while res(lo) < 0:
        lo -= 0.01
        if lo < hi - 1.0:
            msg = f"no isometric equilibrium at l_m = {l_m:.6g} m"
            raise SimulationError(msg)
    return brentq(res, lo, hi, xtol=1e-16, rtol=4 * np.finfo(float).eps)


def hanging_equilibrium(force: float, act: float, p: ThreeComponentParameters):
    """(l_m, dl_CC) (m) of a muscle that holds the tension ``force`` (N) at rest (fv = 1).

    Solves ``F_PEC(dl) + fl(dl) act F_im = force`` for the CC (the largest root, on the
    PEC-dominated side) and inverts the SEC: ``l_m = l_ref + dl + dl_SEC(force)``.
    """

    def res(x):
        return float(pec_force(x, p) + cc_force_length(x, p) * act * p.F_im - force)

    lo, hi = p.l3, p.l3 + 0.01
    while res(hi) < 0:
        hi += 0.01
    if res(lo) > 0:
        lo = p.l1
    dl = brentq(res, lo, hi, xtol=1e-16, rtol=4 * np.finfo(float).eps)
    return p.l_ref + dl + sec_elongation(force, p), dl
