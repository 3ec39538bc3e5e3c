"""The HDF5 result layout (a contract later issues extend and never rename), and its writer;
:mod:`biooc.results.read` is its one reader.

Every dataset carries a ``unit`` attribute. Files are written to a temporary file in the
target directory and renamed into place, so a failed or interrupted write (KeyboardInterrupt
included: the temporary file is removed in a ``finally``) never leaves a half-written file
and never destroys an earlier result.

Datasets are deterministic: the same scenario solved twice gives bitwise identical datasets.
Only these attributes record when and how fast and differ between runs: root ``created``,
``diagnostics`` ``wall_time_s`` and ``steps_per_second``, ``solver`` ``wall_time_s``,
``nlp_function_time_s``, ``construction_time_s`` and ``compilation_time_s``.

Layout
------
root attributes  biooc_version, scenario_name, kind ("simulation" | "optimal_control"),
                 created (ISO 8601), integrator
scenario         the YAML text as loaded (attributes: resolved YAML, sha256, variant)
model/           bodies (names), mass (K,) kg, inertia (K, 3) kg m^2, gravity (3,) m/s^2,
                 reference_point (3,) m, joints (JSON list: name, type, parent, child,
                 points in m, axes, formulation)
time             (N+1,) s
q                (N+1, 12K) director configuration (m for phi, 1 for the directors)
p                (N+1, 12K) node momenta (N s for phi, kg m^2/s for the directors)
multipliers      (N+1, m) Lagrange multipliers (N)
bodies/<b>/com   (N+1, 3) m
joints/<j>/angle (N+1, r_J) rad (a free joint: its 3 orientation angles); torque (N, r_J)
                 N m where actuated;
                 reaction_force, reaction_torque (N+1, 3) N, N m on the child, global frame
diagnostics/     energy_kinetic, energy_potential, energy_total (N+1,) J; angular_momentum
                 (N+1, 3) kg m^2/s about the reference point; momentum_residual (N, 3)
                 kg m^2/s; constraint_residual (N+1,) (max |g|, m or 1);
                 attributes max_constraint_residual, max_momentum_residual, wall_time_s,
                 steps_per_second
optimal control adds controls/tau (N, n_c) N m, time_step s, a solver group (status,
                 iterations, objective, terms, provenance; wall_time_s of Ipopt,
                 construction_time_s of the transcription and its derivatives,
                 compilation_time_s of cache entries compiled before the solve, all s)
                 and, with muscles,
                 muscles/<m>/activation, force, velocity, fl, fv (N,), length (N+1,),
                 direction_origin, direction_insertion (N+1, 3), path_kind (N+1,); with
                 activation dynamics also excitation (N,) and activation_node (N+1,)
                 (activation is then the midpoint of the node activations of each interval)
"""

from __future__ import annotations

import json
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from biooc import __version__
from biooc.results.atomic import write_atomically
from biooc.results.stored import Kind


def _dataset(group: h5py.Group, name: str, data, unit: str, description: str = "") -> None:
    ds = group.create_dataset(name, data=np.asarray(data))
    ds.attrs["unit"] = unit
    if description:
        ds.attrs["description"] = description


def model_description(chain) -> list[dict[str, Any]]:
    """The joint list of a chain as plain data."""
    out = []
    for j in chain.joints:
        entry = {
            "name": j.name,
            "type": j.kind,
            "parent": j.parent or "ground",
            "child": j.child,
            "point_parent_m": j.point_parent.tolist(),
            "point_child_m": j.point_child.tolist(),
            "formulation": j.formulation,
            "n_dof": j.n_dof,
        }
        if j.kind == "revolute":
            entry["axis"] = j.axis.tolist()
        if j.kind == "cardan":
            entry["axes"] = [j.axis_parent.tolist(), j.axis_child.tolist()]
        out.append(entry)
    return out


def write_result(
    path: str | Path,
    *,
    loaded,
    chain,
    traj,
    diag,
    kind: Kind = Kind.SIMULATION,
    actuated: set[str] | None = None,
    extra=None,
) -> Path:
    """Write a trajectory and its diagnostics atomically to ``path``.

    Parameters
    ----------
    loaded : the LoadedScenario (text, resolved YAML, hash). chain, traj, diag : the model,
        trajectory and :class:`Diagnostics`. actuated : joint names whose torques are stored.
    extra : optional ``callable(h5py.File)`` that adds groups (optimal control: solver).

    Raises
    ------
    ResultError
        If the directory does not exist or the file cannot be written.
    """

    def fill(f: h5py.File) -> None:
        _fill(f, loaded, chain, traj, diag, kind, actuated or set())
        if extra is not None:
            extra(f)

    return write_hdf5(path, fill)


def write_header(f: h5py.File, loaded, kind: Kind, integrator: str) -> None:
    """The root attributes and the ``scenario`` dataset every result file starts with."""
    f.attrs["biooc_version"] = __version__
    f.attrs["scenario_name"] = loaded.spec.name
    f.attrs["kind"] = Kind(kind).value
    f.attrs["created"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
    f.attrs["integrator"] = integrator
    sc = f.create_dataset("scenario", data=loaded.text)
    sc.attrs["unit"] = "text"
    sc.attrs["resolved"] = loaded.resolved_yaml
    sc.attrs["sha256"] = loaded.sha256
    sc.attrs["variant"] = loaded.variant or ""
    sc.attrs["source"] = str(loaded.path)


def _fill(f: h5py.File, loaded, chain, traj, diag, kind: Kind, actuated: set[str]) -> None:
    write_header(f, loaded, kind, traj.integrator)

    m = f.create_group("model")
    m.create_dataset("bodies", data=np.array([b.name for b in chain.bodies], dtype="S"))
    m["bodies"].attrs["unit"] = "name"
    _dataset(m, "mass", [b.mass for b in chain.bodies], "kg")
    _dataset(
        m,
        "inertia",
        [b.inertia for b in chain.bodies],
        "kg m^2",
        "principal moments J11, J22, J33 about the centre of mass",
    )
    _dataset(m, "gravity", chain.gravity, "m/s^2")
    _dataset(m, "reference_point", chain.reference_point, "m")
    js = m.create_dataset("joints", data=json.dumps(model_description(chain)))
    js.attrs["unit"] = "JSON"

    _dataset(f, "time", traj.time, "s")
    _dataset(
        f,
        "q",
        traj.q,
        "m (phi); 1 (directors)",
        "per body: centre of mass phi, directors d1, d2, d3 (global frame)",
    )
    _dataset(f, "p", traj.p, "N s (phi); kg m^2/s (directors)", "node momenta")
    _dataset(
        f,
        "multipliers",
        traj.lam,
        "N (translational); N m (rotational)",
        "Lagrange multipliers of g(q), internal constraints first",
    )
    bodies = f.create_group("bodies")
    for b in chain.bodies:
        _dataset(bodies.create_group(b.name), "com", diag.com[b.name], "m")
    joints = f.create_group("joints")
    for j in chain.joints:
        g = joints.create_group(j.name)
        g.attrs["type"] = j.kind
        _dataset(g, "angle", np.asarray(diag.angles[j.name]).reshape(len(traj.time), -1), "rad")
        if j.name in actuated:
            unit = "N, N m (force, torque)" if j.kind == "free" else "N m"
            _dataset(g, "torque", traj.tau[:, chain.dof_slices[j.name]], unit)
        if j.name in diag.reaction_force:
            _dataset(
                g,
                "reaction_force",
                diag.reaction_force[j.name],
                "N",
                "force of the parent on the child, global frame",
            )
            _dataset(
                g,
                "reaction_torque",
                diag.reaction_torque[j.name],
                "N m",
                "constraint couple of the parent on the child, global frame",
            )
    d = f.create_group("diagnostics")
    _dataset(d, "energy_kinetic", diag.energy_kinetic, "J")
    _dataset(d, "energy_potential", diag.energy_potential, "J")
    _dataset(d, "energy_total", diag.energy_total, "J")
    _dataset(d, "angular_momentum", diag.angular_momentum, "kg m^2/s", "about reference_point")
    _dataset(
        d,
        "momentum_residual",
        diag.momentum_residual,
        "kg m^2/s",
        "L(n+1) - L(n) - trapezoidal moment impulse of gravity, loads, ground couples",
    )
    _dataset(d, "constraint_residual", diag.constraint_residual, "m or 1", "max |g(q_n)|")
    if traj.newton_iterations.size:
        _dataset(d, "newton_iterations", traj.newton_iterations, "1")
    d.attrs["max_constraint_residual"] = diag.max_constraint_residual
    d.attrs["max_momentum_residual"] = diag.max_momentum_residual
    d.attrs["wall_time_s"] = traj.wall_time_s
    d.attrs["steps_per_second"] = traj.n_steps / traj.wall_time_s if traj.wall_time_s > 0 else 0.0


def optimal_control_writer(motion, provenance: dict):
    """The ``extra`` callable of :func:`write_result` for an optimal control result:
    ``controls/tau`` (N, n_c) N m, ``solver`` attributes and ``diagnostics`` additions."""

    def write(f: h5py.File) -> None:
        problem, res = motion.problem, motion.result
        c = f.create_group("controls")
        _dataset(c, "tau", motion.controls, "N m", "controls on each interval, actuated joints")
        c.attrs["joints"] = json.dumps(
            {name: [sl.start, sl.stop] for name, sl in problem.control_slices().items()}
        )
        _dataset(f, "time_step", motion.trajectory.dt, "s")
        s = f.create_group("solver")
        s.attrs["status"] = res.status
        s.attrs["success"] = bool(res.success)
        s.attrs["iterations"] = res.iterations
        s.attrs["wall_time_s"] = res.wall_time_s
        s.attrs["nlp_function_time_s"] = res.nlp_function_time_s
        s.attrs["construction_time_s"] = res.construction_time_s
        s.attrs["compilation_time_s"] = res.compilation_time_s
        s.attrs["objective"] = res.objective
        s.attrs["criterion"] = " + ".join(f"{c.weight:g}*{c.name}" for c in problem.criteria)
        s.attrs["constraint_violation"] = res.constraint_violation
        s.attrs["constraint_violation_by_block"] = json.dumps(res.block_violations)
        for name, value in res.terms.items():
            s.attrs[f"term_{name}"] = value
        s.attrs["guess"] = motion.guess
        _dataset(
            s,
            "x",
            res.x,
            "mixed (see the layout in transcription/layout.py)",
            "the NLP decision vector, for an exact warm start (--init)",
        )
        if res.lam_x is not None:
            _dataset(s, "lam_x", res.lam_x, "1 (NLP multipliers)", "Ipopt's bound multipliers")
            _dataset(
                s,
                "lam_g",
                res.lam_g,
                "1 (NLP multipliers)",
                "Ipopt's multipliers of the scaled constraints",
            )
        s.attrs["options"] = json.dumps(res.options, default=str)
        for key, value in provenance.items():
            s.attrs[key] = value
        d = f["diagnostics"]
        d.attrs["final_point_error"] = motion.final_point_error
        d.attrs["final_momentum"] = motion.final_momentum
        d.attrs["constraint_violation_by_block"] = json.dumps(motion.recovered_violations)
        if motion.muscles:
            _write_muscles(f, motion.muscles)

    return write


MUSCLE_UNITS = {
    "activation": ("1", "activation on each interval"),
    "force": ("N", "tension on each interval, (6.19)"),
    "velocity": ("m/s", "(l(q_n+1) - l(q_n)) / dt on each interval"),
    "fl": ("1", "force-length factor on each interval"),
    "fv": ("1", "force-velocity factor on each interval"),
    "length": ("m", "path length at each node"),
    "direction_origin": ("1", "unit force direction at the origin, each node"),
    "direction_insertion": ("1", "unit force direction at the insertion, each node"),
    "path_kind": (
        "name",
        "path case at each node (line, line-helix, helix-line, approx, sphere, multiple)",
    ),
}


ACTIVATION_DYNAMICS_UNITS = {
    "excitation": ("1", "neural excitation on each interval (the control)"),
    "activation_node": (
        "1",
        "activation state at each node; activation is the midpoint of each interval's two",
    ),
}


def _write_muscles(f: h5py.File, muscles: dict) -> None:
    group = f.create_group("muscles")
    for name, values in muscles.items():
        g = group.create_group(name)
        for key, (unit, description) in MUSCLE_UNITS.items():
            _dataset(g, key, values[key], unit, description)
        for key, (unit, description) in ACTIVATION_DYNAMICS_UNITS.items():
            if key in values:
                _dataset(g, key, values[key], unit, description)


def add_sweep_group(
    path: str | Path,
    *,
    task_key: str,
    task: dict,
    cell: str,
    seed: int,
    perturbation: float,
    values: dict,
    metrics: dict,
    summary: str,
    worker: str,
) -> None:
    """Add to the result ``path`` the ``sweep`` group of a sweep task: its key and inputs
    (JSON), the evaluated criteria and metrics (JSON), and its seed (1) and perturbation (1)
    as attributes. The file is modified in place (a task's result in its own temporary
    directory)."""
    with h5py.File(path, "a") as f:
        g = f.create_group("sweep")
        g.attrs["task_key"] = task_key
        g.attrs["task"] = json.dumps(task, default=str)
        g.attrs["cell"] = cell
        g.attrs["seed"] = seed
        g.attrs["perturbation"] = perturbation
        g.attrs["values"] = json.dumps(values)
        g.attrs["metrics"] = json.dumps(metrics)
        g.attrs["summary"] = summary
        g.attrs["worker"] = worker
        g.attrs["unit"] = "seed and perturbation: 1; values: the criteria's units; metrics: m"


def write_hdf5(path: str | Path, fill: Callable[[h5py.File], None]) -> Path:
    """Create the HDF5 file ``path`` by ``fill(h5py.File)``, atomically
    (:func:`biooc.results.atomic.write_atomically`).

    Raises
    ------
    ResultError
        If the directory does not exist or the file cannot be written.
    """

    def write(tmp: Path) -> None:
        with h5py.File(tmp, "w") as f:
            fill(f)

    return write_atomically(path, write)
