"""The two-component Hill model for optimal control, Maas (2014) (6.19)-(6.22)."""

import casadi as ca
import numpy as np
import pytest

from biooc.muscles import hill

P = hill.ARM_MUSCLES["BIC"]
L_OPT, L_MIN = P.l_opt, P.l_min
FV_ARGS = (P.v_max, P.gamma, P.B1, P.B2, P.B3)


def fl_of(l):
    return np.asarray(hill.force_length(ca.DM(np.asarray(l, float)), L_OPT, L_MIN)).ravel()


def fv_of(v):
    return np.asarray(hill.force_velocity(ca.DM(np.asarray(v, float)), *FV_ARGS)).ravel()


def derivative(fun, x):
    """Exact (AD) derivative of a scalar hill curve at the points x."""
    s = ca.SX.sym("s")
    d = ca.Function("d", [s], [ca.jacobian(fun(s), s)])
    return np.array([float(d(xi)) for xi in np.atleast_1d(x)])


def parabola(l):  # eq. (6.21), independent plain numpy
    return 1 - (l - L_OPT) ** 2 / (L_OPT - L_MIN) ** 2


def test_force_length_equals_parabola_inside():
    l = np.linspace(L_MIN, 2 * L_OPT - L_MIN, 20001)
    p = parabola(l)
    core = p >= hill.FL_BLEND
    assert np.max(np.abs(fl_of(l[core]) - p[core])) <= 1e-12
    # the documented deviation near the ends: at most FL_BLEND/3 above the parabola
    dev = fl_of(l[~core]) - p[~core]
    assert np.all(dev >= -1e-15)
    assert np.max(dev) <= hill.FL_BLEND / 3 + 1e-12
    assert fl_of([L_OPT])[0] == pytest.approx(1.0, abs=1e-15)


def test_force_length_positive_monotone_smooth_tail():
    l = np.linspace(-2 * L_OPT, 4 * L_OPT, 60001)
    f = fl_of(l)
    assert np.all(f > 0) and np.all(np.isfinite(f))
    assert np.all(np.diff(f[l < L_OPT]) > 0)  # rises towards l_opt ...
    assert np.all(np.diff(f[l > L_OPT]) < 0)  # ... and falls beyond: no plateau
    assert f.max() <= 1.0


@pytest.mark.parametrize("side", [-1, 1])
def test_force_length_c1_at_the_switch(side):
    # the switch where the parabola equals FL_BLEND, on either side of l_opt
    x_sw = L_OPT + side * (L_OPT - L_MIN) * np.sqrt(1 - hill.FL_BLEND)
    h = 1e-9 * L_OPT
    fun = lambda s: hill.force_length(s, L_OPT, L_MIN)  # noqa: E731
    lo, hi = derivative(fun, [x_sw - h, x_sw + h])
    assert abs(hi - lo) <= 1e-6 * abs(lo)
    vlo, vhi = fl_of([x_sw - h, x_sw + h])
    assert abs(vhi - vlo) <= 1e-6
    # central finite difference agrees with AD across the switch (C1)
    H = 1e-6 * L_OPT
    fd = (fl_of([x_sw + H])[0] - fl_of([x_sw - H])[0]) / (2 * H)
    assert fd == pytest.approx(lo, rel=1e-5)


def hill_concentric(v):  # eq. (6.22), concentric part
    vm, g = P.v_max, P.gamma
    return (vm - v) / (vm + v / g)


def hill_eccentric(v):  # eq. (6.22), eccentric part as read in biooc.muscles.hill
    return P.B1 + P.B3 / (v / P.v_max - P.B2)


def test_force_velocity_branches_away_from_the_window():
    w = hill.FV_BLEND_WIDTH * abs(P.v_max)
    v_c = np.linspace(0.25 * P.v_max, -1.01 * w, 2001)  # where fv > 0.28
    assert np.max(np.abs(fv_of(v_c) - hill_concentric(v_c))) <= 1e-12
    # closer to v_max only the documented softplus deviation
    v_s = np.linspace(0.999 * P.v_max, -1.01 * w, 2001)
    h = hill_concentric(v_s)
    assert np.all(np.abs(fv_of(v_s) - h) <= hill.FV_FLOOR * np.exp(-h / hill.FV_FLOOR) + 1e-15)
    v_e = np.linspace(1.01 * w, 20 * abs(P.v_max), 2001)
    assert np.max(np.abs(fv_of(v_e) - hill_eccentric(v_e))) <= 1e-12


def test_force_velocity_isometric_and_c1_at_zero():
    fun = lambda s: hill.force_velocity(s, *FV_ARGS)  # noqa: E731
    assert fv_of([0.0])[0] == pytest.approx(1.0, abs=1e-14)
    # both branches of (6.22) are 1 at v = 0 with nearly the same slope (the parameters fit)
    assert hill_eccentric(0.0) == pytest.approx(1.0, abs=1e-14)
    w = hill.FV_BLEND_WIDTH * abs(P.v_max)
    h = 1e-9 * w
    for x in (-w, 0.0, w):
        lo, hi = derivative(fun, [x - h, x + h])
        assert abs(hi - lo) <= 1e-6 * abs(lo)
    slope_c = derivative(lambda s: (P.v_max - s) / (P.v_max + s / P.gamma), [0.0])[0]
    assert derivative(fun, [0.0])[0] == pytest.approx(slope_c, rel=1e-3)


def test_force_velocity_bounded_monotone_finite():
    v = np.concatenate([np.linspace(-1e3, 1e3, 20001), np.linspace(-20, 20, 40001)]) * abs(P.v_max)
    v.sort()
    f = fv_of(v)
    assert np.all(np.isfinite(f))
    assert np.all(f > 0) and f.max() <= 1.45
    assert np.all(np.diff(f) >= 0)
    assert np.all(derivative(lambda s: hill.force_velocity(s, *FV_ARGS), v[::97]) > 0)
    # fast shortening beyond v_max: small and positive, not the negative (6.22)
    assert fv_of([2 * P.v_max])[0] < 1e-3


def test_symbolic_equals_numeric_and_muscle_force():
    fn = hill.muscle_force_function(P)
    assert fn.name() == "hill_force_BIC"
    assert fn.name_in() == ["act", "l", "v"] and fn.name_out() == ["force", "fl", "fv"]
    rng = np.random.default_rng(0)
    for _ in range(20):
        a, l, v = rng.uniform(0, 1), rng.uniform(0.3, 1.7) * L_OPT, rng.uniform(-1.5, 1.5)
        force, fl, fv = (float(x) for x in fn(a, l, v))
        assert fl == pytest.approx(float(hill.force_length(l, L_OPT, L_MIN)), abs=1e-15)
        assert fv == pytest.approx(float(hill.force_velocity(v, *FV_ARGS)), abs=1e-15)
        assert force == pytest.approx(fl * fv * a * P.F_max + P.k_p * l, rel=1e-14)
    stiff = hill.MuscleParameters(name="x", l_opt=0.2, F_max=100.0, k_p=50.0)
    assert float(hill.muscle_force(0.0, 0.2, 0.0, stiff)) == pytest.approx(10.0)


# Maas (2014) Table C.2 as fixed in the project's reference (l_opt m, PCSA cm^2, F_max N)
TABLE_C2 = {
    "BIC": (0.331, 5.1, 435.6),
    "BRD": (0.274, 1.2, 261.3),
    "ECRL": (0.315, 1.5, 304.9),
    "BRA": (0.263, 5.4, 987.3),
    "PT": (0.150, 2.8, 566.2),
    "SUP": (0.150, 2.8, 476.0),
    "TRI": (0.365, 14.9, 624.3),
}


def test_arm_muscles_match_table_c2():
    assert list(hill.ARM_MUSCLES) == list(TABLE_C2)
    ratios = set()
    for name, (l_opt, pcsa_cm2, f_max) in TABLE_C2.items():
        m = hill.ARM_MUSCLES[name]
        assert m.name == name
        assert m.l_opt == l_opt and m.F_max == f_max
        pcsa = m.PCSA
        assert pcsa == pytest.approx(pcsa_cm2 * 1e-4, rel=1e-12)
        assert m.v_max == pytest.approx(-10 * l_opt)
        assert (m.gamma, m.B1, m.B2, m.B3, m.k_p) == (0.151, 1.4, 0.0525, 0.021, 0.0)
        ratios.add(m.l_min_ratio)
    assert ratios == {hill.L_MIN_RATIO}
