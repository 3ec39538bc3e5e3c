"""Forward simulation checked by physical invariants on the shipped scenarios."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biooc.errors import SimulationError
from biooc.mechanics.discrete import DiscreteMechanics
from biooc.mechanics.simulate import diagnose, simulate
from biooc.scenario.build import build_simulation
from biooc.scenario.load import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def run(name: str, variant: str | None = None, **overrides):
    setup = build_simulation(load_scenario(SCENARIOS / name, variant=variant).spec, **overrides)
    dm = DiscreteMechanics(setup.chain)
    traj = setup.run(dm=dm)
    return setup, traj, diagnose(setup.chain, traj, dm)


@pytest.fixture(scope="module")
def pendulum():
    return run("pendulum3.yaml")


def test_pendulum_keeps_constraints_and_energy(pendulum):
    _, traj, diag = pendulum
    E = diag.energy_total
    last_second = E[traj.time >= traj.time[-1] - 1.0].mean()
    rel = (last_second - E[0]) / abs(E[0])
    print(
        f"\nvariational dt=1e-2: max |g| {diag.max_constraint_residual:.2e}, "
        f"mean E over last second rel. to E(0): {rel:+.2e}"
    )
    assert diag.max_constraint_residual <= 1e-12
    assert abs(rel) <= 1e-3


def test_rk4_drifts_where_the_variational_integrator_does_not():
    """Over 50 s the variational energy has no trend; RK4 at the same dt loses energy."""
    slopes = {}
    for integrator in ("variational", "rk4"):
        _, traj, diag = run("pendulum3.yaml", integrator=integrator, duration=50.0)
        E = diag.energy_total
        slopes[integrator] = np.polyfit(traj.time, E, 1)[0]
        last = E[traj.time >= traj.time[-1] - 1.0].mean()
        print(
            f"\n{integrator}: energy trend {slopes[integrator]:+.3e} J/s, mean over last "
            f"second rel. to E(0): {(last - E[0]) / abs(E[0]):+.3e}"
        )
    assert slopes["rk4"] < 0
    assert abs(slopes["variational"]) < abs(slopes["rk4"]) / 20


def test_pendulum_momentum_balance_about_the_pivot_axis(pendulum):
    """Gravity is the only moment about e1: the discrete balance holds to round-off."""
    _, _, diag = pendulum
    scale = np.abs(diag.angular_momentum).max()
    assert np.abs(diag.momentum_residual[:, 0]).max() <= 1e-12 * scale


def test_baselines_break_the_momentum_balance(pendulum):
    _, _, diag_v = pendulum
    for integrator in ("rk4", "dop853", "radau"):
        _, _, diag = run("pendulum3.yaml", integrator=integrator, duration=1.0)
        res = np.abs(diag.momentum_residual[:, 0]).max()
        print(f"\n{integrator}: max momentum residual about e1 {res:.2e} kg m^2/s")
        assert res > 1e3 * np.abs(diag_v.momentum_residual[:, 0]).max()


def test_variational_integrator_converges_with_order_two():
    _, _, diag_ref = run("pendulum3.yaml", integrator="dop853", dt=1e-3, duration=1.0)
    exact = np.concatenate([diag_ref.angles[j][-1].ravel() for j in ("pivot", "joint2", "joint3")])
    dts = np.array([4e-3, 2e-3, 1e-3, 5e-4])
    errors = []
    for dt in dts:
        _, traj, diag = run("pendulum3.yaml", dt=float(dt), duration=1.0)
        assert traj.time[-1] == pytest.approx(1.0)
        angles = np.concatenate([diag.angles[j][-1].ravel() for j in ("pivot", "joint2", "joint3")])
        errors.append(np.abs(angles - exact).max())
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    print(f"\nangle errors at t=1 s: {[f'{e:.2e}' for e in errors]}, slope {slope:.3f}")
    assert 1.8 <= slope <= 2.2


@pytest.fixture(scope="module")
def pyramids():
    return {v: run("pyramids_cardan.yaml", variant=v) for v in (None, "torque_independent")}


def test_pyramid_momentum_changes_exactly_by_the_torque_impulse(pyramids):
    for traj_diag in pyramids.values():
        _, traj, diag = traj_diag
        scale = np.abs(diag.angular_momentum).max()
        rel = np.abs(diag.momentum_residual).max() / scale
        print(f"\nmax |L| {scale:.3e} kg m^2/s, max residual rel. {rel:.2e} over {traj.time[-1]} s")
        assert traj.time[-1] == pytest.approx(25.0)
        assert rel <= 1e-12
        assert diag.max_constraint_residual <= 1e-12


def test_both_formulations_give_the_same_motion_under_torques(pyramids):
    (_, rel, _), (_, ind, _) = pyramids[None], pyramids["torque_independent"]
    assert np.abs(rel.q - ind.q).max() <= 1e-8
    assert np.abs(rel.u[:, 6:] - ind.u[:, 6:]).max() > 1e-3  # the coordinates do differ


def test_initial_rates_compensated_in_the_relative_form_match_the_independent_form():
    """Fig. 5.8: the relative form needs the opposite cardan rate to reproduce Fig. 5.6."""
    _, ind, _ = run("pyramids_cardan.yaml", variant="velocity_independent")
    _, comp, _ = run("pyramids_cardan.yaml", variant="velocity_relative_compensated")
    _, rel, _ = run("pyramids_cardan.yaml", variant="velocity_relative")
    assert np.abs(ind.q - comp.q).max() <= 1e-8
    assert np.abs(ind.q - rel.q).max() > 1e-2


def test_newton_failure_names_the_step():
    with pytest.raises(SimulationError, match=r"step 1 \(t = 0.01 s\).*residual"):
        setup = build_simulation(load_scenario(SCENARIOS / "pendulum3.yaml").spec)
        simulate(setup.chain, setup.q0, setup.nu0, setup.dt, 3, setup.torque, max_iter=0)
