"""A result file read into plain numpy arrays for the report, and the geometry the report
draws: body frames, body points, muscle attachment points and the scenario's targets.

Everything is recomputed from the stored configuration ``q`` (12 per body: centre of mass
``phi`` and directors ``d1, d2, d3``, Maas (2014) (5.2)), the ``model/`` group and the
resolved scenario stored with the result, so the report needs no extra datasets.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from biooc.errors import ResultError
from biooc.examples.data import ExampleData, example_data
from biooc.mechanics.bodies import (
    body_point_numeric,
    body_slice,
    centre_of_mass,
    rotation_matrix_numeric,
)
from biooc.results.read import read_result
from biooc.results.stored import (
    Kind,
    StoredDiagnostics,
    StoredJointSpec,
    StoredMuscle,
    StoredResult,
    StoredSolver,
    StoredStart,
)


@dataclass
class ResultData:
    """One result file as the report sees it. Arrays in SI units (s, m, rad, N, N m, J).

    ``q`` is (n_nodes, 12 K); ``angles[joint]`` (n_nodes, r_J) rad; ``torques[joint]``
    (n_nodes - 1, r_J) N m; ``reaction_force``/``reaction_torque[joint]`` (n_nodes, 3) N, N m;
    ``energy`` kinetic/potential/total (n_nodes,) J; ``momentum_residual`` (n_nodes - 1, 3)
    kg m^2/s; ``diagnostics`` the stored diagnostics (their attributes: residuals, wall
    time, final point error); ``muscles[name]`` the stored
    :class:`~biooc.results.stored.StoredMuscle` (activation, force, ... per interval; length,
    directions per node; with activation dynamics excitation and activation_node).
    """

    path: Path
    name: str
    kind: str
    integrator: str
    created: str
    description: str
    scenario_text: str
    resolved: dict
    time: np.ndarray
    q: np.ndarray
    bodies: list[str]
    mass: np.ndarray
    inertia: np.ndarray
    joints: list[StoredJointSpec]
    angles: dict[str, np.ndarray]
    torques: dict[str, np.ndarray]
    reaction_force: dict[str, np.ndarray]
    reaction_torque: dict[str, np.ndarray]
    energy: dict[str, np.ndarray]
    momentum_residual: np.ndarray
    constraint_residual: np.ndarray
    diagnostics: StoredDiagnostics
    solver: StoredSolver | None
    muscles: dict[str, StoredMuscle] = field(default_factory=dict)
    # a multi-start result (biooc solve --starts): one row per start and the spread's summary
    starts: list[StoredStart] = field(default_factory=list)
    starts_summary: str = ""

    @property
    def n_nodes(self) -> int:
        return len(self.time)

    @property
    def criterion(self) -> str:
        """The optimised criterion (``1*effort``), empty for a simulation."""
        return self.solver.criterion if self.solver else ""

    @property
    def problem(self) -> dict:
        return self.resolved.get("problem") or {}

    def body_index(self, body: str) -> int:
        return self.bodies.index(body)

    def frame(self, body: str) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass (n, 3) m and rotation (n, 3, 3) whose columns are d1, d2, d3."""
        qb = self.q[:, body_slice(self.body_index(body))]
        return centre_of_mass(qb), rotation_matrix_numeric(qb)

    def body_point(self, body: str, point) -> np.ndarray:
        """Global path (n, 3) m of a point given in the body's directors from its COM."""
        return body_point_numeric(self.q[:, body_slice(self.body_index(body))], point)

    def body_shape(self, body: str) -> dict | None:
        """The scenario's shape of a body (``kind`` and its dimensions), or None for a body
        given by mass and inertia."""
        for b in self.resolved.get("model", {}).get("bodies", []):
            if b.get("name") == body:
                return b.get("shape")
        return None


def load_result(path: str | Path) -> ResultData | ExampleData:
    """Read a biooc result file for the report: a :class:`ResultData`, or an
    :class:`~biooc.examples.data.ExampleData` for a muscle example (E1, E2).

    Raises
    ------
    ResultError
        If the file is missing, not a biooc result, or lacks a dataset the report needs.
    """
    stored = read_result(path)
    if stored.kind is Kind.MUSCLE_EXAMPLE:
        return example_data(stored)
    try:
        return result_data(stored)
    except KeyError as exc:
        msg = f"{stored.path}: incomplete biooc result ({exc.args[0] if exc.args else exc})"
        raise ResultError(msg) from exc


def _required(values: np.ndarray | None, name: str) -> np.ndarray:
    """A stored diagnostic as float array; KeyError naming it when the file lacks it."""
    if values is None:
        raise KeyError(name)
    return np.asarray(values, float)


def result_data(stored: StoredResult) -> ResultData:
    """The report's view of a read simulation or optimal control result.

    Raises
    ------
    ResultError
        If the stored resolved scenario does not parse or is not a mapping.
    KeyError
        If a diagnostic or muscle series the report needs is missing.
    """
    header = stored.header_fields()
    model = stored.model
    angles, torques, force, torque = {}, {}, {}, {}
    for j in model.joints:
        sj = stored.joints[j.name]
        angles[j.name] = sj.angle
        if sj.torque is not None:
            torques[j.name] = sj.torque
        if sj.reaction_force is not None:
            force[j.name] = sj.reaction_force
            torque[j.name] = sj.reaction_torque
    d = stored.diagnostics
    solver = stored.solver
    starts, starts_summary = [], ""
    if solver is not None and solver.has_starts:
        starts, starts_summary = solver.start_rows, solver.starts_summary
    return ResultData(
        **header,
        q=stored.q,
        bodies=model.bodies,
        mass=model.mass,
        inertia=model.inertia,
        joints=model.joints,
        angles=angles,
        torques=torques,
        reaction_force=force,
        reaction_torque=torque,
        energy={
            "kinetic": _required(d.energy_kinetic, "energy_kinetic"),
            "potential": _required(d.energy_potential, "energy_potential"),
            "total": _required(d.energy_total, "energy_total"),
        },
        momentum_residual=_required(d.momentum_residual, "momentum_residual").reshape(-1, 3),
        constraint_residual=_required(d.constraint_residual, "constraint_residual"),
        diagnostics=d,
        solver=solver,
        starts=starts,
        starts_summary=starts_summary,
        muscles=stored.muscles,
    )


# ----------------------------------------------------------------------------- geometry


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def attachment_path(data: ResultData, attachment: dict) -> np.ndarray:
    """Global path (n, 3) m of a muscle attachment ``{body, point, joint}``.

    With ``joint`` the point is in the frame (n1, n2 x n1, n2) of that cardan joint, as in
    :class:`biooc.muscles.geometry.Attachment` (Maas (2014) (9.9)).
    """
    body, point = attachment["body"], np.asarray(attachment["point"], float)
    if body == "ground":  # a path point fixed in space (imported OpenSim models)
        return np.broadcast_to(point, (data.n_nodes, 3)).copy()
    if not attachment.get("joint"):
        return data.body_point(body, point)
    joint = next(j for j in data.joints if j.name == attachment["joint"])
    phi, R_c = data.frame(body)
    n1 = _unit(joint.axes[0])
    if joint.parent == "ground":
        e1 = np.broadcast_to(n1, phi.shape)
    else:
        e1 = data.frame(joint.parent)[1] @ n1
    e3 = R_c @ _unit(joint.axes[1])
    e2 = np.cross(e3, e1)
    return phi + point[0] * e1 + point[1] * e2 + point[2] * e3


def muscle_endpoints(data: ResultData) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Origin and insertion paths (n, 3) m of every muscle of the scenario (the view draws
    the straight line between them; a wrapping path's stored length is longer)."""
    out = {}
    for m in data.resolved.get("model", {}).get("muscles") or []:
        if m.get("name") in data.muscles:
            out[m["name"]] = (
                attachment_path(data, m["origin"]),
                attachment_path(data, m["insertion"]),
            )
    return out


def end_effector(data: ResultData) -> tuple[str, np.ndarray]:
    """The point whose path the report draws: the scenario's log spiral point, its first
    final point, its circle point, else the centre of mass of the last body. Returns a label
    and the path (n, 3) m."""
    p = data.problem
    for key in ("log_spiral", "circle"):
        spec = p.get(key)
        if spec:
            return f"{spec['body']} point", data.body_point(spec["body"], spec["point"])
    points = (p.get("final") or {}).get("points") or []
    if points:
        return f"{points[0]['body']} point", data.body_point(points[0]["body"], points[0]["point"])
    body = data.bodies[-1]
    return f"{body} centre of mass", data.frame(body)[0]


def targets(data: ResultData) -> list[tuple[str, np.ndarray]]:
    """Target points (m) of the problem: final points, the initial point, the circle centre."""
    p = data.problem
    out = [
        (f"target of {t['body']}", np.asarray(t["target"], float))
        for t in (p.get("final") or {}).get("points") or []
    ]
    initial = (p.get("initial") or {}).get("point")
    if initial:
        out.append((f"start of {initial['body']}", np.asarray(initial["target"], float)))
    return out


def circle_points(data: ResultData, samples: int = 96) -> np.ndarray | None:
    """The constraint circle (the steering wheel) as (samples, 3) points (m), or None."""
    c = data.problem.get("circle")
    if not c:
        return None
    n = _unit(c["normal"])
    a = _unit(np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0]))
    b = np.cross(n, a)
    t = np.linspace(0, 2 * np.pi, samples)
    return np.asarray(c["center"], float) + c["radius"] * (
        np.outer(np.cos(t), a) + np.outer(np.sin(t), b)
    )


def plane_basis(normal) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An orthonormal basis (e_a, e_b, n) of the plane normal to ``normal``, the same as
    :func:`biooc.solve.evaluate.log_spiral_rms` uses."""
    n = _unit(normal)
    e_a = _unit(np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0]))
    return e_a, np.cross(n, e_a), n


def log_spiral_curve(path: np.ndarray, center, normal, samples: int = 200) -> np.ndarray:
    """The logarithmic spiral r = r0 exp(b (phi - phi0)) about ``center`` in the plane normal
    to ``normal`` through the first and last point of ``path`` (Kamper et al. 2003), as
    (samples, 3) global points (m)."""
    e_a, e_b, _ = plane_basis(normal)
    rel = path - np.asarray(center, float)
    x, y = rel @ e_a, rel @ e_b
    r = np.hypot(x, y)
    phi = np.unwrap(np.arctan2(y, x))
    r0, r1, p0, p1 = r[0], r[-1], phi[0], phi[-1]
    b = np.log(r1 / r0) / (p1 - p0) if abs(p1 - p0) > 1e-12 else 0.0
    ps = np.linspace(p0, p1, samples)
    rs = r0 * np.exp(b * (ps - p0))
    return (
        np.asarray(center, float) + np.outer(rs * np.cos(ps), e_a) + np.outer(rs * np.sin(ps), e_b)
    )


def dof_labels(data: ResultData, joint: StoredJointSpec) -> list[str]:
    """Names of a joint's minimal coordinates, in the order stored in ``joints/<j>/angle``."""
    n = data.angles[joint.name].shape[1]
    kind = joint.type
    if kind == "revolute":
        return [joint.name]
    if kind == "cardan":
        return [f"{joint.name} 1 (parent axis)", f"{joint.name} 2 (child axis)"][:n]
    return [f"{joint.name} {ax}" for ax in "xyz"][:n]
