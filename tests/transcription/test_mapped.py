"""The derivatives handed to Ipopt (grad_f, jac_g and hess_lag of the scaled NLP, assembled
by hand from per-node Jacobians and Hessians with constant gathers) equal CasADi's
algorithmic differentiation of the mapped objective and constraints, at random points and
multipliers, to 1e-12 relative. (At 8cf5843 the mapped transcription was checked the same way
against the flat SX transcription it replaced, to 1e-12; the flat one is gone.)"""

from __future__ import annotations

import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.solve.driver import initial_guess
from biooc.transcription import dmocc

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
CASES = ["reach", "reach_mintime", "steering", "finger_grasp", "arm_lift", "throw"]
# arm_lift and throw wrap (joint-space paths: derivatives by the chain rule over the
# angles); the line variant's straight paths go through the chain rule too
CASES += ["arm_lift:line"]


def _dense(v) -> np.ndarray:
    return np.asarray(ca.DM(v).full())


def _close(a, b, rtol=1e-12):
    a, b = _dense(a), _dense(b)
    assert a.shape == b.shape
    assert np.abs(a - b).max() <= rtol * max(np.abs(b).max(), 1.0)


@pytest.fixture(scope="module", params=CASES)
def case(request):
    name, _, path = request.param.partition(":")
    loaded = load_scenario(SCENARIOS / f"{name}.yaml")
    if path:
        loaded.spec.model.muscle_path = path
    setup = build_problem(loaded.spec.with_steps(6))
    return setup, dmocc.transcribe(setup.problem)


def test_every_constraint_row_belongs_to_one_block(case):
    _, tr = case
    covered = np.zeros(tr.g.shape[0], int)
    for b in tr.blocks:
        covered[b.start : b.start + b.size] += 1
    assert np.all(covered == 1)
    assert tr.lbg.shape == tr.ubg.shape == (tr.g.shape[0],)
    assert np.all(tr.lbg <= tr.ubg)


def test_assembled_derivatives_equal_casadi_ad_of_the_mapped_nlp(case):
    setup, tr = case
    x0, _ = initial_guess(setup, tr, "interpolation")
    rng = np.random.default_rng(3)
    fns = tr.nlp.functions()
    n_g = tr.g.shape[0]
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", n_g)
    g_s = tr.g_scaled
    lagrangian = lf * tr.objective + ca.dot(lg, g_s)
    ad = ca.Function(
        "ad",
        [tr.x, tr.p, lf, lg],
        [tr.objective, ca.gradient(tr.objective, tr.x), g_s, ca.jacobian(g_s, tr.x),
         ca.triu(ca.hessian(lagrangian, tr.x)[0])],
    )  # fmt: skip
    for _ in range(2):
        x = x0 + rng.normal(0, 1e-2, x0.size)
        lam_f, lam_g = rng.uniform(0.5, 2.0), rng.normal(size=n_g)
        p = tr.p_value.copy()
        p[tr.params.slice("objective_scale")] = rng.uniform(0.5, 2.0)
        f, grad, g, J, H = ad(x, p, lam_f, lam_g)
        f_m, grad_m = fns["grad_f"](x, p)
        g_m, J_m = fns["jac_g"](x, p)
        H_m = fns["hess_lag"](x, p, lam_f, lam_g)
        _close(f_m, f)
        _close(grad_m, grad)
        _close(g_m, g)
        _close(J_m, J)
        _close(H_m, H)


def test_construction_does_not_grow_with_the_number_of_nodes():
    """The node functions and their derivatives are built once: transcribing (with the
    derivative functions) at N = 200 costs about what it costs at N = 25."""
    loaded = load_scenario(SCENARIOS / "reach.yaml")
    times = {}
    for steps in (25, 200):
        setup = build_problem(loaded.spec.with_steps(steps))
        start = time.perf_counter()
        tr = dmocc.transcribe(setup.problem)
        tr.nlp.functions()
        times[steps] = time.perf_counter() - start
    # generous: index arrays and the sparse assembly are linear in N but cheap
    assert times[200] <= 3.0 * times[25] + 0.5, times


@pytest.mark.parametrize("upper", [False, True])
def test_placement_sums_every_local_entry_into_its_slot(upper):
    """The assembly's gathers place and sum local values as the 0/1 matrix product would:
    up to 10 entries in one slot, and the lower triangle dropped."""
    from biooc.transcription.separable import _assembly

    rng = np.random.default_rng(7)
    n, size = 9, 400
    rows, cols = rng.integers(0, n, size), rng.integers(0, n, size)
    sp, row_of_nz, place = _assembly(n, n, rows, cols, upper=upper)
    v = rng.standard_normal(size)
    keep = rows <= cols if upper else np.ones(size, bool)
    expected = np.zeros((n, n))
    np.add.at(expected, (rows[keep], cols[keep]), v[keep])
    vs = ca.MX.sym("v", size)
    got = ca.Function("placed", [vs], [ca.MX(sp, place(vs))])(v)
    assert np.abs(_dense(got) - expected).max() <= 1e-14
    assert (np.asarray(sp.get_triplet()[0]) == row_of_nz).all()
    assert max((r.size for r, _ in place.ranks), default=0) > 0  # shared entries occurred


def test_local_upper_triangles_assemble_the_global_upper_triangle_with_shared_inputs():
    """Each local Hessian contributes its upper triangle only; where two inputs of one
    instance are the same entry of x, its off-diagonal entry stands for itself and its
    mirror: the result is triu(sum_k P_k^T H_k P_k), as from the full local Hessians."""
    from biooc.transcription.separable import _assembly, _upper_entries

    rng = np.random.default_rng(11)
    n_x, n_z, n = 7, 5, 4
    Z = rng.integers(0, n_x, (n_z, n))
    Z[1, :] = Z[3, :]  # two inputs of every instance are one entry of x
    hr, hc = np.triu_indices(n_z)
    H = [rng.standard_normal((n_z, n_z)) for _ in range(n)]
    H = [h + h.T for h in H]
    expected = np.zeros((n_x, n_x))
    for k in range(n):
        P = np.zeros((n_z, n_x))
        P[np.arange(n_z), Z[:, k]] = 1.0
        expected += P.T @ H[k] @ P
    expected = np.triu(expected)
    v = np.concatenate([h[hr, hc] for h in H])  # per instance its triangle, column-major
    rows, cols, twice = _upper_entries(hr, hc, Z)
    assert twice.any() and (rows <= cols).all()
    extra = np.flatnonzero(twice)
    sp, _, place = _assembly(
        n_x, n_x, np.r_[rows, rows[extra]], np.r_[cols, cols[extra]],
        source=np.r_[np.arange(rows.size), extra],
    )  # fmt: skip
    vs = ca.MX.sym("v", v.size)
    got = ca.Function("placed", [vs], [ca.MX(sp, place(vs))])(v)
    assert np.abs(_dense(got) - expected).max() <= 1e-13
