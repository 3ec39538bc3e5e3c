"""The variational replay of muscle-driven optima (biooc.results.muscle_replay)."""

from __future__ import annotations

import numpy as np
import pytest

from biooc.results.checks import rebuild
from biooc.results.muscle_replay import replay_muscle_driven
from biooc.results.read import read_result

DIRECTION = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)  # the throw direction of (7.14)


def _replay(path, refine):
    s = read_result(path)
    chain, problem = rebuild(s)
    acts = np.column_stack([s.activations[m.geometry.name] for m in problem.muscles])
    q = replay_muscle_driven(problem, s.q, s.controls, acts, s.dt, refine)
    hand = [
        np.array([chain.body_point_numeric(qn, "hand", np.zeros(3)) for qn in x]) for x in (s.q, q)
    ]
    speeds = [DIRECTION @ (x[-1] - x[-2]) / s.dt for x in hand]
    return np.linalg.norm(hand[1] - hand[0], axis=1).max(), speeds


@pytest.mark.parametrize("name", ["throw", "shotput"])
def test_replay_at_the_optimum_step_reproduces_the_optimum(shipped_results, name):
    # the optimum solves the same discrete equations: an independent forward solve finds it.
    # Not yet on every optimum: on the shot put's -5.662 m/s, which 3 of 12 round-off starts
    # of its guess reach, the replay's Newton stalls at step 8 (|R| 0.79), so a machine whose
    # round-off leads there fails this test (Newton's robustness, not the optimum)
    deviation, (v_opt, v_rep) = _replay(shipped_results[name], 1)
    assert deviation <= 1e-6
    assert v_rep == pytest.approx(v_opt, rel=1e-6)


def test_throw_replayed_at_a_tenth_of_the_step(shipped_results):
    deviation, (v_opt, v_rep) = _replay(shipped_results["throw"], 10)
    print(
        f"\nthrow replayed at dt/10: hand {deviation:.3f} m off, "
        f"speed {v_rep:.2f} vs {v_opt:.2f} m/s"
    )
    assert deviation < 0.2  # m
    # the coarse optimum overstates the final speed: 10.70 against 12.78 m/s measured for the
    # shipped throw (N = 15), the transcription error of its 20 deg steps (10.08 against 11.78
    # on the other optimum its guess reaches after round-off)
    assert v_rep == pytest.approx(v_opt, rel=0.2)
