"""The MX transcription (used when muscle paths wrap) equals the SX one."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.solve.driver import initial_guess
from biooc.transcription.dmocc import transcribe

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_mx_and_sx_transcriptions_agree():
    setup = build_problem(load_scenario(SCENARIOS / "arm_lift.yaml").spec, steps=6)
    sx = transcribe(setup.problem, symbolic="SX")
    mx = transcribe(setup.problem, symbolic="MX")
    assert isinstance(mx.x, ca.MX) and isinstance(sx.x, ca.SX)
    x0, _ = initial_guess(setup, sx, "interpolation")
    x0 = x0 + np.random.default_rng(0).normal(0, 1e-3, x0.size)
    values = []
    for tr in (sx, mx):
        fn = ca.Function("fg", [tr.x], [tr.f, tr.g, ca.jacobian(tr.g, tr.x)])
        values.append([np.asarray(v.full() if hasattr(v, "full") else v) for v in fn(x0)])
    for a, b in zip(*values, strict=True):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12)


def _hessian(tr, x0, lam_f, lam_g):
    S = ca.MX if isinstance(tr.x, ca.MX) else ca.SX
    lf, lg = S.sym("lf"), S.sym("lg", tr.g.shape[0])
    lag = lf * tr.f + ca.dot(lg, tr.g / ca.DM(tr.g_scale))
    fn = ca.Function("h", [tr.x, lf, lg], [ca.triu(ca.hessian(lag, tr.x)[0])])
    return np.asarray(fn(x0, lam_f, lam_g).full())


def test_frozen_path_transcription_and_hessian():
    """The frozen-path NLP equals the NLP (values and Jacobian of g in the muscle-free rows)
    at xbar = x, and its Hessian equals the exact one but for the path curvature: exactly
    where the multipliers leave out every row that carries muscle forces, and within a
    small part of it where they do not."""
    from biooc.transcription.hessian import frozen_path_hessian

    setup = build_problem(load_scenario(SCENARIOS / "arm_lift.yaml").spec, steps=6)
    tr = transcribe(setup.problem, symbolic="MX")
    frozen = transcribe(setup.problem, symbolic="MX", frozen_paths=True)
    x0, _ = initial_guess(setup, tr, "interpolation")
    x0 = x0 + np.random.default_rng(0).normal(0, 1e-3, x0.size)
    fg = ca.Function("fg", [tr.x], [tr.f, tr.g])
    fg_frozen = ca.Function("fgf", [frozen.x, frozen.xbar], [frozen.f, frozen.g])
    for a, b in zip(fg(x0), fg_frozen(x0, x0), strict=True):
        assert np.allclose(np.asarray(a.full()), np.asarray(b.full()), rtol=1e-13, atol=1e-13)
    hess = frozen_path_hessian(tr)
    rng = np.random.default_rng(1)
    lam = rng.normal(size=tr.g.shape[0])
    muscle_rows = np.zeros(tr.g.shape[0], bool)
    for blk in tr.blocks:
        if blk.name in ("del", "momentum_start", "momentum_end"):
            muscle_rows[blk.start : blk.start + blk.size] = True
    # objective left out (lam_f = 0): the criteria may contain muscle forces
    lam_free = np.where(muscle_rows, 0.0, lam)
    H_exact = _hessian(tr, x0, 0.0, lam_free)
    H_frozen = np.asarray(hess(x0, [], 0.0, lam_free).full())
    assert np.allclose(H_exact, H_frozen, rtol=1e-12, atol=1e-12)
    H_exact = _hessian(tr, x0, 1.0, lam)
    H_frozen = np.asarray(hess(x0, [], 1.0, lam).full())
    rel = np.abs(H_exact - H_frozen).max() / np.abs(H_exact).max()
    print(f"\nfrozen-path Hessian, arm_lift (straight paths), N = 6: relative difference {rel:.2e}")
    assert 0 < rel < 0.5
