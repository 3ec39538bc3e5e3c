"""The forward simulation speed of the variational integrator."""

from __future__ import annotations

from biooc.bench import SCENARIOS


def simulation_speed() -> dict:
    """Steps per second of the variational integrator on pendulum3 (5 s, dt 1e-2)."""
    from biooc.mechanics.discrete import DiscreteMechanics
    from biooc.mechanics.simulate import simulate
    from biooc.scenario.build import build_simulation
    from biooc.scenario.load import load_scenario

    setup = build_simulation(load_scenario(SCENARIOS / "pendulum3.yaml").spec)
    dm = DiscreteMechanics(setup.chain)
    simulate(setup.chain, setup.q0, setup.nu0, setup.dt, 5, setup.torque, dm=dm)  # warm-up
    traj = simulate(setup.chain, setup.q0, setup.nu0, setup.dt, setup.n_steps, setup.torque, dm=dm)
    return {
        "scenario": "pendulum3",
        "steps": traj.n_steps,
        "steps_per_second": traj.n_steps / traj.wall_time_s,
        "mean_newton_iterations": float(traj.newton_iterations.mean()),
    }
