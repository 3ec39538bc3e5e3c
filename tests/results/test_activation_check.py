"""``biooc check`` on a result with activation dynamics (issue 17): the midpoint rule and the
deactivation bound recomputed from the file, a tampered file caught, and the replay that
integrates the activation ODE with the mechanics."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

from biooc.muscles.activation import integrate_midpoint
from biooc.results.activation import TOL_ACTIVATION, TOL_DEACTIVATION
from biooc.results.checks import check_result, rebuild
from biooc.results.read import read_result


def test_the_result_is_sound_and_follows_its_excitations(activation_dynamics_result):
    path = activation_dynamics_result
    with h5py.File(path) as f:
        assert bool(f["solver"].attrs["success"])
        g = f["muscles/BIC"]
        assert g["excitation"].attrs["unit"] == "1"
        assert g["activation_node"].attrs["unit"] == "1"
        assert g["excitation"].shape == g["activation"].shape
        assert g["activation_node"].shape[0] == g["activation"].shape[0] + 1
    report = check_result(path)
    assert report.sound, report.problems
    assert report.figures["activation_residual"] <= TOL_ACTIVATION
    assert report.figures["deactivation_excess"] <= TOL_DEACTIVATION
    # the DEL recomputed with the Hill forces of the stored (midpoint) activations
    assert report.figures["del_residual_rel"] <= 1e-8
    # an independent integration of the stored excitations gives the stored activations
    s = read_result(path)
    _, problem = rebuild(s)
    names = [m.name for m in problem.muscles]
    dyn = problem.activation_dynamics
    e = np.column_stack([s.excitations[n] for n in names])
    nodes, mids = integrate_midpoint(e, dyn.initial, s.dt, dyn.tau_act, dyn.tau_deact)
    np.testing.assert_allclose(nodes, np.column_stack([s.activation_nodes[n] for n in names]),
                               atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(mids, np.column_stack([s.activations[n] for n in names]),
                               atol=1e-12)  # fmt: skip


@pytest.mark.parametrize(
    ("dataset", "change", "expected"),
    [
        ("activation_node", lambda a: a + np.r_[0, 0, 0.05, np.zeros(a.size - 3)],
         "activation dynamics residual"),
        ("excitation", lambda e: e + 0.03, "activation dynamics residual"),
        ("activation_node", lambda a: a + np.r_[0.02, np.zeros(a.size - 1)],
         "activation at node 0 differs"),
    ],
)  # fmt: skip
def test_tampered_activations_fail(activation_dynamics_result, tmp_path, dataset, change, expected):
    path = tmp_path / "tampered.h5"
    shutil.copy(activation_dynamics_result, path)
    with h5py.File(path, "r+") as f:
        ds = f[f"muscles/TRI/{dataset}"]
        ds[...] = change(np.asarray(ds))
    report = check_result(path)
    assert any(expected in p for p in report.problems), report.problems


def test_replay_integrates_the_activation_ode(activation_dynamics_result):
    report = check_result(activation_dynamics_result, replay=True)
    r = report.replay
    print(f"\nactivation-dynamics replay: {r}")
    assert "continuous_activation_max" in r
    # the midpoint rule's error at the mesh step (dt = 20 ms > tau_act) against DOP853 of the
    # same ODE: measured 0.054-0.064; open-loop, the light hand drifts, by how much depends on
    # the local optimum (straight paths: 7.7 cm at the end, 2.8 cm after one interval at most;
    # wrapping paths, in the bodies' coordinates and in joint space, two optima: 27-28 cm and
    # 5.4-6.0 cm)
    assert 0 < r["continuous_activation_max"] < 0.1
    assert r["continuous_max_m"] < 0.5
    assert r["defect_max_m"] < 0.1
    # the variational replay at dt/10 gets the midpoint rule's activations at its step
    # (measured 11.0 cm at the end against the continuous 7.7 cm: open loop, the light wrist
    # turns by 2-3 rad in both, so the two are not compared)
    assert "fine_end_m" in r or "fine_note" in r
