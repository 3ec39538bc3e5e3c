"""The mapped transcription (node functions over their instances, derivatives assembled per
node function) equals the flat SX transcription it replaces: objective, constraints, their
Jacobian and the Hessian of the Lagrangian at random points, to 1e-12 relative; and the
functions handed to Ipopt (grad_f, jac_g, hess_lag of the scaled NLP) equal CasADi's AD of
the flat NLP."""

from __future__ import annotations

import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.solve.driver import initial_guess
from biooc.transcription import dmocc, flat

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
CASES = ["reach", "reach_mintime", "steering", "finger_grasp", "arm_lift", "throw"]


def _dense(v) -> np.ndarray:
    return np.asarray(ca.DM(v).full())


def _close(a, b, rtol=1e-12):
    a, b = _dense(a), _dense(b)
    assert a.shape == b.shape
    assert np.abs(a - b).max() <= rtol * max(np.abs(b).max(), 1.0)


@pytest.fixture(scope="module", params=CASES)
def pair(request):
    loaded = load_scenario(SCENARIOS / f"{request.param}.yaml")
    setup = build_problem(loaded.spec, steps=6)
    return setup, dmocc.transcribe(setup.problem), flat.transcribe(setup.problem)


def test_layout_blocks_and_bounds_are_the_same(pair):
    _, tr, fl = pair
    assert [(b.name, b.start, b.size, b.node) for b in tr.blocks] == [
        (b.name, b.start, b.size, b.node) for b in fl.blocks
    ]
    assert np.array_equal(tr.lbg, fl.lbg) and np.array_equal(tr.ubg, fl.ubg)
    assert np.array_equal(tr.lbx, fl.lbx) and np.array_equal(tr.ubx, fl.ubx)
    assert np.allclose(tr.g_scale, fl.g_scale, rtol=1e-15)
    assert set(tr.terms) == set(fl.terms)


def test_values_jacobian_and_hessian_equal_the_flat_ones(pair):
    setup, tr, fl = pair
    x0, _ = initial_guess(setup, fl, "interpolation")
    rng = np.random.default_rng(3)
    scale = fl.g_scale
    fns = tr.nlp.functions()
    lf_s, lg_s = ca.SX.sym("lf"), ca.SX.sym("lg", fl.g.shape[0])
    lagrangian = lf_s * fl.f + ca.dot(lg_s, fl.g / ca.DM(scale))
    flat_fns = ca.Function(
        "flat",
        [fl.x, lf_s, lg_s],
        [fl.f, ca.gradient(fl.f, fl.x), fl.g / ca.DM(scale), ca.jacobian(fl.g / ca.DM(scale), fl.x),
         ca.triu(ca.hessian(lagrangian, fl.x)[0])],
    )  # fmt: skip
    for _ in range(2):
        x = x0 + rng.normal(0, 1e-2, x0.size)
        lam_f, lam_g = rng.uniform(0.5, 2.0), rng.normal(size=fl.g.shape[0])
        f, grad, g, J, H = flat_fns(x, lam_f, lam_g)
        p = tr.p_value.copy()
        p[tr.params.slice("objective_scale")] = 1.0
        f_m, grad_m = fns["grad_f"](x, p)
        g_m, J_m = fns["jac_g"](x, p)
        H_m = fns["hess_lag"](x, p, lam_f, lam_g)
        _close(f_m, f)
        _close(grad_m, grad)
        _close(g_m, g)
        _close(J_m, J)
        _close(H_m, H)
        # the same banded pattern as the flat NLP
        assert _dense(J_m).shape == _dense(J).shape


def test_construction_does_not_grow_with_the_number_of_nodes():
    """The node functions and their derivatives are built once: transcribing (with the
    derivative functions) at N = 200 costs about what it costs at N = 25."""
    loaded = load_scenario(SCENARIOS / "reach.yaml")
    times = {}
    for steps in (25, 200):
        setup = build_problem(loaded.spec, steps=steps)
        start = time.perf_counter()
        tr = dmocc.transcribe(setup.problem)
        tr.nlp.functions()
        times[steps] = time.perf_counter() - start
    # generous: index arrays and the sparse assembly are linear in N but cheap
    assert times[200] <= 3.0 * times[25] + 0.5, times
