"""``biooc check --replay``: the stored controls of an optimum re-simulated.

:func:`replay_result` re-simulates the stored controls (and muscle activations) from the
stored initial state through the continuous equations of motion in minimal coordinates
(DOP853, rtol 1e-10, controls and activations held constant over each interval as the
discrete forcing assumes, the Hill forces at the continuous path length and velocity) and
through the variational integrator at a 10 times finer step, and reports how far the
replayed motion ends from the optimum. An open-loop replay from the start also amplifies any
instability of the motion (a fast throw diverges by decimetres from millimetre differences),
so it further integrates one interval of the continuous dynamics from every node of the
optimum and reports the largest end-effector defect: the local transcription error of the
mesh. Forward simulations are reported as not replayed.
"""

from __future__ import annotations

import numpy as np

from biooc.errors import SimulationError
from biooc.mechanics.bodies import rotation_matrix_numeric

REPLAY_RTOL = 1e-10
REPLAY_ATOL = 1e-12
REPLAY_REFINE = 10


def end_effector(problem) -> tuple[str, np.ndarray]:
    """The body point a replay is measured at: the first final point target, else the centre
    of mass of the last body."""
    if problem.final_points:
        fp = problem.final_points[0]
        return fp.body, np.asarray(fp.point, float)
    return problem.chain.bodies[-1].name, np.zeros(3)


def replay_result(
    problem,
    q: np.ndarray,
    controls: np.ndarray,
    dt: float,
    p: np.ndarray | None = None,
    activations: np.ndarray | None = None,
    excitations: np.ndarray | None = None,
    activation_nodes: np.ndarray | None = None,
) -> dict[str, float | str]:
    """Re-simulate stored controls (and activations) from the stored initial state; deviations
    from ``q``.

    Returns
    -------
    dict
        ``continuous_end_m`` / ``continuous_max_m``: distance of the end effector from the
        optimum's at the final node / over all nodes (m) under the continuous dynamics
        (DOP853, rtol 1e-10, controls and activations constant per interval, muscle forces at
        the continuous path velocity); ``continuous_angle_rad``: the largest joint-angle
        deviation at the final node (rad, the rotation between the joint's relative
        orientations, :func:`joint_rotation_deviation`) and ``continuous_angle_joint`` the
        joint it occurs at; ``continuous_target_miss_m`` (when the problem has a final
        point): distance from the target; the same with ``fine_`` for the variational
        integrator at dt / 10 (for muscles, Newton on the forced DEL with the Hill forces,
        :mod:`biooc.results.muscle_replay`; when it fails, ``fine_note`` says where instead);
        with the node momenta ``p``: ``defect_max_m``, the largest distance of the end
        effector after one interval of the continuous dynamics started from the optimum's node
        state, from the optimum's next node, and ``defect_interval`` (0-based) where it
        occurs (:func:`biooc.mechanics.minimal.interval_defects`).

        With activation dynamics (``excitations`` (N, n_muscles) held per interval and the
        node activations (N+1, n_muscles)) the continuous replays integrate the activation
        ODE with the mechanics (:mod:`biooc.results.activation`) and
        ``continuous_activation_max`` is the largest distance of the replayed activations
        from the stored ones at the nodes (the midpoint rule's error); the fine replay uses
        the midpoint rule's activations at its own step.
    """
    from biooc.mechanics.minimal import replay
    from biooc.mechanics.simulate import simulate_variational
    from biooc.muscles.actuation import muscle_applied_force
    from biooc.results.muscle_replay import replay_muscle_driven

    chain = problem.chain
    N = q.shape[0] - 1
    tau = problem.joint_torques(controls)
    muscles = problem.muscles if problem.n_muscles else None
    if problem.starts_at_rest:
        qdot0 = np.zeros(chain.n_q)
    else:
        qdot0 = problem.p_init / np.diag(chain.mass_matrix)
    dynamics = bool(muscles) and problem.has_activation_dynamics and excitations is not None
    if dynamics:
        from biooc.results.activation import replay_with_activation

        q_cont, a_cont = replay_with_activation(
            problem, q[0], qdot0, tau, excitations, dt, REPLAY_RTOL, REPLAY_ATOL
        )
    else:
        q_cont = replay(
            chain, q[0], qdot0, tau, dt, REPLAY_RTOL, REPLAY_ATOL,
            applied=muscle_applied_force(chain, muscles) if muscles else None,
            inputs=activations,
        )  # fmt: skip
    body, point = end_effector(problem)
    x_opt = np.array([chain.body_point_numeric(qn, body, point) for qn in q])

    def deviation(q_other: np.ndarray, prefix: str) -> dict[str, float]:
        x_rep = np.array([chain.body_point_numeric(qn, body, point) for qn in q_other])
        dist = np.linalg.norm(x_rep - x_opt, axis=1)
        angle, joint = joint_rotation_deviation(chain, q[-1], q_other[-1])
        out = {
            f"{prefix}_end_m": float(dist[-1]),
            f"{prefix}_max_m": float(dist.max()),
            f"{prefix}_angle_rad": angle,
            f"{prefix}_angle_joint": joint,
        }
        if problem.final_points:
            fp = problem.final_points[0]
            out[f"{prefix}_target_miss_m"] = float(np.linalg.norm(x_rep[-1] - fp.target))
        return out

    out = deviation(q_cont, "continuous")
    if dynamics:
        out["continuous_activation_max"] = float(np.abs(a_cont - activation_nodes).max())
    if muscles:
        try:
            sub = None
            if dynamics:
                from biooc.results.activation import substep_activations

                sub = substep_activations(problem, excitations, dt, REPLAY_REFINE)
            q_fine = replay_muscle_driven(
                problem, q, controls, activations, dt, REPLAY_REFINE, substep_activations=sub
            )
            out.update(deviation(q_fine, "fine"))
        except SimulationError as exc:
            out["fine_note"] = str(exc)
    else:

        def held(t: float) -> np.ndarray:
            return tau[min(int(t / dt), N - 1)]

        fine = simulate_variational(
            chain, q[0], np.zeros(chain.n_dof), dt / REPLAY_REFINE, N * REPLAY_REFINE, held
        )
        out.update(deviation(fine.q[::REPLAY_REFINE], "fine"))
    if p is not None:
        _, x_end = end_effector_after_intervals(
            problem, q, p, tau, dt, activations,
            excitations=excitations if dynamics else None, activation_nodes=activation_nodes,
        )  # fmt: skip
        defects = np.linalg.norm(x_end - x_opt[1:], axis=1)
        out["defect_max_m"] = float(defects.max())
        out["defect_interval"] = int(np.argmax(defects))
    return out


def end_effector_after_intervals(
    problem,
    q: np.ndarray,
    p: np.ndarray,
    tau: np.ndarray,
    dt: float,
    activations=None,
    excitations=None,
    activation_nodes=None,
) -> tuple[np.ndarray, np.ndarray]:
    """End effector (:func:`end_effector`) at the optimum's nodes, (N+1, 3) m, and after one
    interval of the continuous dynamics from each node, (N, 3) m
    (:func:`biooc.mechanics.minimal.interval_defects`; row n is to be compared with node
    n + 1)."""
    from biooc.mechanics.minimal import interval_defects
    from biooc.muscles.actuation import muscle_applied_force

    chain = problem.chain
    muscles = problem.muscles if problem.n_muscles else None
    if excitations is not None:  # activation dynamics: from (q_n, p_n, a_n)
        from biooc.results.activation import interval_defects_with_activation

        ends = interval_defects_with_activation(
            problem, q, p, tau, excitations, activation_nodes, dt, REPLAY_RTOL, REPLAY_ATOL
        )
    else:
        ends = interval_defects(
            chain, q, p, tau, dt, REPLAY_RTOL, REPLAY_ATOL,
            applied=muscle_applied_force(chain, muscles) if muscles else None,
            inputs=activations,
        )  # fmt: skip
    body, point = end_effector(problem)
    x_nodes, x_ends = (
        np.array([chain.body_point_numeric(qn, body, point) for qn in x]) for x in (q, ends)
    )
    return x_nodes, x_ends


def _rotation(chain, q: np.ndarray, body: str | None) -> np.ndarray:
    """Directors of a body as the columns of a rotation matrix (ground: identity)."""
    if body is None:
        return np.eye(3)
    return rotation_matrix_numeric(chain.body_coordinates(q, body))


def joint_rotation_deviation(chain, q_a: np.ndarray, q_b: np.ndarray) -> tuple[float, str]:
    """The largest rotation (rad) between the relative orientations ``R_parent^T R_child`` of
    one joint in two configurations, over the joints, and that joint's name: the joint-angle
    deviation, free of the chart singularities of Cardan angles (a spherical shoulder near
    90 deg of elevation)."""
    worst, name = 0.0, chain.joints[0].name
    for j in chain.joints:
        rel_a = _rotation(chain, q_a, j.parent).T @ _rotation(chain, q_a, j.child)
        rel_b = _rotation(chain, q_b, j.parent).T @ _rotation(chain, q_b, j.child)
        cos = (np.trace(rel_a.T @ rel_b) - 1) / 2
        angle = float(np.arccos(np.clip(cos, -1.0, 1.0)))
        if angle > worst:
            worst, name = angle, j.name
    return worst, name
