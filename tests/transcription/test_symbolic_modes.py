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
