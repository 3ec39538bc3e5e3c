"""Moment arms and lengths of the arm_lift muscles over the elbow's anatomical range
(flexion 0..150 deg, pronation -90..90 deg), :func:`biooc.muscles.moment_arms.sweep_moment_arms`:
r = -dl/dangle against central differences of the numpy length, Murray et al. (1995) signs
and magnitudes, no jumps on line paths, and every muscle inside the parabola of (6.21)."""

from __future__ import annotations

import numpy as np
import pytest

from biooc.muscles import hill
from biooc.muscles.moment_arms import MURRAY_1995, murray_check, sweep_moment_arms
from biooc.scenario.build import build_chain, build_muscles
from tests.muscles.numpy_muscles import (
    ARM_LIFT,
    configuration_function,
    lengths,
    load_line,
    numpy_muscles,
)

H = 1e-5  # rad, central differences: truncation ~ H^2 l''' ~ 1e-11 m


@pytest.fixture(scope="module")
def arm():
    spec = load_line(ARM_LIFT).spec
    chain = build_chain(spec.model)
    muscles = build_muscles(spec.model)
    return chain, numpy_muscles(spec), sweep_moment_arms(chain, muscles)


def test_sweep_covers_the_anatomical_range(arm):
    _, muscles, sweep = arm
    assert sweep.names == [m.name for m in muscles] == list(MURRAY_1995)
    assert np.degrees(sweep.flexion[[0, -1]]) == pytest.approx([0.0, 150.0], abs=1e-12)
    assert np.degrees(sweep.pronation[[0, -1]]) == pytest.approx([-90.0, 90.0], abs=1e-12)
    shape = (len(muscles), sweep.flexion.size, sweep.pronation.size)
    assert sweep.length.shape == sweep.arm_flexion.shape == sweep.arm_pronation.shape == shape


def test_moment_arms_are_minus_the_length_derivative(arm):
    chain, muscles, sweep = arm
    conf = configuration_function(chain)
    sl = chain.dof_slices["elbow"]

    def numpy_lengths(a: float, b: float) -> np.ndarray:
        theta = np.zeros(chain.n_dof)
        theta[sl] = (a, b)
        return lengths(muscles, np.asarray(conf(theta)).ravel())[0]

    worst = 0.0
    for i, a in enumerate(sweep.flexion):
        for j, b in enumerate(sweep.pronation):
            assert np.allclose(sweep.length[:, i, j], numpy_lengths(a, b), rtol=1e-13, atol=0)
            r_flex = -(numpy_lengths(a + H, b) - numpy_lengths(a - H, b)) / (2 * H)
            r_pron = -(numpy_lengths(a, b + H) - numpy_lengths(a, b - H)) / (2 * H)
            worst = max(
                worst,
                np.abs(sweep.arm_flexion[:, i, j] - r_flex).max(),
                np.abs(sweep.arm_pronation[:, i, j] - r_pron).max(),
            )
    assert worst <= 1e-6


def test_elbow_frame_insertions_have_no_pronation_arm(arm):
    """BRA and TRI insert on the ulna, in the elbow frame that does not follow pronation."""
    _, muscles, sweep = arm
    for k, m in enumerate(muscles):
        if m.insertion.parent is not None:
            assert np.abs(sweep.arm_pronation[k]).max() <= 1e-14, m.name
    assert sum(m.insertion.parent is not None for m in muscles) == 2


def test_murray_check_passes_for_every_muscle(arm):
    _, _, sweep = arm
    rows = murray_check(sweep)
    assert len(rows) == 2 * len(sweep.names)
    off = [(name, axis, value, ref) for name, axis, value, ref, ok in rows if not ok]
    assert not off
    # the check itself: signs agree and magnitudes within a factor of two where given
    for _, _, value, ref, _ in rows:
        if ref is not None:
            assert np.sign(value) == np.sign(ref)
            assert 0.5 <= value / ref <= 2.0


def test_no_jumps_on_line_paths(arm):
    _, _, sweep = arm
    assert sweep.jumps() == []


def test_lengths_stay_in_the_parabolic_part_of_the_force_length_relation(arm):
    _, muscles, sweep = arm
    for k, m in enumerate(muscles):
        p = m.parameters
        parabola = 1 - (sweep.length[k] - p.l_opt) ** 2 / (p.l_opt - p.l_min) ** 2
        assert parabola.min() > hill.FL_BLEND, m.name
        fl = np.asarray(hill.force_length(sweep.length[k].ravel(), p.l_opt, p.l_min)).ravel()
        assert np.allclose(fl, parabola.ravel(), rtol=1e-14, atol=0), m.name
