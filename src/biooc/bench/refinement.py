"""Refinement studies: the reach optimum at finer grids and its replay through the continuous
dynamics, and the throws' speeds under refinement checked against the continuous dynamics.
"""

from __future__ import annotations

import numpy as np

from biooc.bench import solve_scenario


def reach_refinement(steps=(26, 52, 104)) -> list[dict]:
    """Optimal effort of reach at refined grids, and the replay error of each optimum."""
    from biooc.mechanics.minimal import replay

    rows = []
    for n in steps:
        _, setup, motion, total = solve_scenario("reach", steps=n)
        problem, traj = setup.problem, motion.trajectory
        q = replay(problem.chain, problem.q_init, np.zeros(problem.chain.n_q), traj.tau, traj.dt)
        target = problem.final_points[0]
        miss = np.linalg.norm(
            problem.chain.body_point_numeric(q[-1], target.body, target.point) - target.target
        )
        drift = max(
            np.linalg.norm(
                problem.chain.body_point_numeric(q[k], "hand", np.zeros(3))
                - problem.chain.body_point_numeric(traj.q[k], "hand", np.zeros(3))
            )
            for k in range(len(q))
        )
        rows.append(
            {
                "steps": n,
                "status": motion.result.status,
                "objective": motion.result.objective,
                "iterations": motion.result.iterations,
                "total_wall_time_s": total,
                "replay_final_miss_m": float(miss),
                "replay_max_hand_deviation_m": float(drift),
            }
        )
    return rows


def throw_speed_row(name: str, variant: str | None = None, overrides: dict | None = None) -> dict:
    """A throw's (7.14) optimum checked against the continuous dynamics: the final speed, the
    final speed with the last interval integrated continuously from its start node, and the
    largest one-interval hand defect
    (:func:`biooc.results.replay.end_effector_after_intervals`; the end effector of the throws
    is the hand's centre of mass)."""
    from biooc.results.replay import end_effector_after_intervals

    direction = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    loaded, setup, motion, total = solve_scenario(name, variant=variant, overrides=overrides)
    problem, traj = setup.problem, motion.trajectory
    acts = np.column_stack([motion.muscles[m.name]["activation"] for m in problem.muscles])
    nodes, ends = end_effector_after_intervals(problem, traj.q, traj.p, traj.tau, traj.dt, acts)
    n = problem.n_steps
    bound = loaded.spec.problem.max_increment_deg
    return {
        "scenario": name + (f" ({variant})" if variant else ""),
        "steps": n,
        "max_increment_deg": bound or "none",
        "cap_deg_per_15_steps": bound * n / 15 if bound else "none",
        "status": motion.result.status,
        "iterations": motion.result.iterations,
        "total_wall_time_s": total,
        "duration_s": traj.dt * n,
        "final_speed_m_s": float(direction @ (nodes[-1] - nodes[-2]) / traj.dt),
        "continuous_final_speed_m_s": float(direction @ (ends[-1] - nodes[-2]) / traj.dt),
        "max_interval_defect_m": float(np.linalg.norm(ends - nodes[1:], axis=1).max()),
    }


def throw_speed_study(
    cases=(
        ("throw", 15, 20.0),
        ("throw", 15, 45.0),
        ("throw", 15, None),
        ("throw", 30, 20.0),
        ("throw", 30, 45.0),
        ("throw", 60, 45.0),
        ("shotput", 15, 20.0),
        ("shotput", 15, 45.0),
        ("shotput", 15, None),
        ("shotput", 30, 20.0),
        ("shotput", 30, 45.0),
        ("shotput", 30, None),
    ),
) -> list[dict]:
    """How fast can the reference arm throw? throw and shotput at N steps over the same range
    of durations (dt_range scaled by 15 / N) and with the per-step increment bound scaled to
    the same joint speed (``cap`` deg per N = 15 step; None: no bound), each optimum checked
    against the continuous dynamics (:func:`throw_speed_row`)."""
    rows = []
    for name, n, cap in cases:
        f = n / 15
        overrides = {
            "problem.steps": n,
            "problem.dt_range": [0.0175 / f, 0.0225 / f],
            "problem.max_increment_deg": None if cap is None else cap / f,
        }
        rows.append(throw_speed_row(name, overrides=overrides))
    return rows
