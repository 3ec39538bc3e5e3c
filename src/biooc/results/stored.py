"""What a result file holds, typed: its :class:`Kind` and the :class:`StoredResult` that
:func:`biooc.results.read.read_result` returns, with the groups of the layout of
:mod:`biooc.results.hdf5` (and :mod:`biooc.results.example_hdf5`) as dataclasses. Arrays in SI
units.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from biooc.errors import ResultError


class Kind(str, Enum):
    """The root attribute ``kind`` of a result file."""

    SIMULATION = "simulation"
    OPTIMAL_CONTROL = "optimal_control"
    MUSCLE_EXAMPLE = "muscle_example"  # the thesis examples E1, E2 (biooc.results.example_hdf5)

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class Provenance:
    """The root attributes: who wrote the file, when, and with which integrator.
    ``example`` is the example's kind (``point_mass``, ``arm_lift``) of a muscle example,
    else ""."""

    biooc_version: str
    scenario_name: str
    created: str
    integrator: str
    example: str = ""


@dataclass(frozen=True)
class StoredScenario:
    """The ``scenario`` dataset: the YAML text as loaded and, as attributes, the resolved
    YAML (what the result was computed from), its sha256, the variant and the source path."""

    text: str
    resolved: str
    sha256: str
    variant: str
    source: str

    def resolved_mapping(self, path: Path) -> dict:
        """The resolved YAML parsed (``{}`` when empty).

        Raises
        ------
        ResultError
            If it does not parse or is not a mapping (message naming ``path``).
        """
        import yaml

        try:
            resolved = yaml.safe_load(self.resolved) or {}
        except yaml.YAMLError as exc:
            msg = f"{path}: unreadable biooc result ({exc})"
            raise ResultError(" ".join(msg.split())) from exc
        if not isinstance(resolved, dict):
            msg = f"{path}: unreadable biooc result (the stored resolved scenario is not a mapping)"
            raise ResultError(msg)
        return resolved


@dataclass(frozen=True)
class StoredJointSpec:
    """One entry of ``model/joints``: the joint's name and type, its parent ('ground' for the
    inertial frame) and child bodies, its points on them (m, body frames), the unit axis of a
    revolute joint, the two axes of a cardan joint (parent's, child's; None otherwise), its
    velocity formulation and its number of degrees of freedom."""

    name: str
    type: str
    parent: str
    child: str
    point_parent_m: list[float]
    point_child_m: list[float]
    formulation: str
    n_dof: int
    axis: list[float] | None = None
    axes: list[list[float]] | None = None


@dataclass(frozen=True)
class StoredModel:
    """The ``model`` group: body names, masses (K,) kg, principal inertias (K, 3) kg m^2,
    gravity (3,) m/s^2, the reference point (3,) m and the joints
    (:class:`StoredJointSpec`, in the chain's order)."""

    bodies: list[str]
    mass: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    reference_point: np.ndarray
    joints: list[StoredJointSpec]


@dataclass(frozen=True)
class StoredJoint:
    """``joints/<j>``: its minimal coordinates ``angle`` (N+1, r_J) rad, the ``torque``
    (N, r_J) N m where actuated, and the reactions (N+1, 3) N, N m where stored."""

    name: str
    type: str
    angle: np.ndarray
    torque: np.ndarray | None = None
    reaction_force: np.ndarray | None = None
    reaction_torque: np.ndarray | None = None


@dataclass(frozen=True)
class StoredDiagnostics:
    """The ``diagnostics`` group. A dataset is None when the file lacks it or was read
    without arrays; an attribute None when the file lacks it.

    Datasets of a simulation or optimal control result: ``energy_kinetic``,
    ``energy_potential``, ``energy_total`` (N+1,) J; ``angular_momentum`` (N+1, 3) kg m^2/s
    about the reference point; ``momentum_residual`` (N, 3) kg m^2/s; ``constraint_residual``
    (N+1,) max |g| (m or 1); of the variational integrator ``newton_iterations`` (N,).
    Of a muscle example (E1, E2): ``energy_total`` (N+1,) J; ``muscle_work`` (N,) J per step
    (6.15); ``energy_error`` Echec (N,) J (6.14); ``energy_error_percent`` Eerr (N,) %
    (6.16), NaN where the work is 0; ``energy_error_state`` (N,) J against the work as an
    ODE state (NaN for the variational integrator); for E2 ``angular_momentum`` (N+1, 3)
    kg m^2/s about the shoulder and ``angular_momentum_error`` Lchec (N, 3) N m s (6.18).

    Attributes: ``max_constraint_residual`` (m or 1), ``max_momentum_residual``
    (kg m^2/s), ``wall_time_s`` (s), ``steps_per_second``; of an optimal control result
    ``final_point_error`` (m), ``final_momentum`` (N s) and
    ``constraint_violation_by_block`` (JSON text: block -> violation); of a muscle example
    ``max_abs_energy_error`` (J).
    """

    energy_total: np.ndarray | None = None
    energy_kinetic: np.ndarray | None = None
    energy_potential: np.ndarray | None = None
    angular_momentum: np.ndarray | None = None
    momentum_residual: np.ndarray | None = None
    constraint_residual: np.ndarray | None = None
    newton_iterations: np.ndarray | None = None
    muscle_work: np.ndarray | None = None
    energy_error: np.ndarray | None = None
    energy_error_percent: np.ndarray | None = None
    energy_error_state: np.ndarray | None = None
    angular_momentum_error: np.ndarray | None = None
    max_constraint_residual: float | None = None
    max_momentum_residual: float | None = None
    wall_time_s: float | None = None
    steps_per_second: float | None = None
    final_point_error: float | None = None
    final_momentum: float | None = None
    constraint_violation_by_block: str | None = None
    max_abs_energy_error: float | None = None


@dataclass(frozen=True)
class StoredMuscle:
    """``muscles/<m>`` of an optimal control result with muscles. Per interval (N,):
    ``activation`` 1, ``force`` N, ``velocity`` m/s, ``fl``, ``fv`` 1; per node: ``length``
    (N+1,) m, ``direction_origin``, ``direction_insertion`` (N+1, 3) unit vectors,
    ``path_kind`` (N+1,) the path case (bytes). With activation dynamics also
    ``excitation`` (N,) 1 and ``activation_node`` (N+1,) 1 (``activation`` is then the
    midpoint of the node activations of each interval), else None."""

    activation: np.ndarray
    force: np.ndarray
    velocity: np.ndarray
    fl: np.ndarray
    fv: np.ndarray
    length: np.ndarray
    direction_origin: np.ndarray
    direction_insertion: np.ndarray
    path_kind: np.ndarray
    excitation: np.ndarray | None = None
    activation_node: np.ndarray | None = None

    @property
    def has_activation_dynamics(self) -> bool:
        return self.excitation is not None and self.activation_node is not None


@dataclass(frozen=True)
class StoredExampleMuscle:
    """``muscle`` of a muscle example (E1, E2), per node (N+1,): the muscle-tendon length
    ``length`` l_m m, the contractile element length ``cc_length`` dl_CC m, the ``force``
    F_m N and the ``activation`` A 1."""

    length: np.ndarray
    cc_length: np.ndarray
    force: np.ndarray
    activation: np.ndarray


@dataclass(frozen=True)
class StoredStart:
    """One start of a multi-start solve (a row of ``solver/starts``): its seed, whether
    Ipopt succeeded, its iterations, objective (the criterion's unit), Ipopt's wall time
    (s) and return status."""

    seed: int
    success: bool
    iterations: int
    objective: float
    wall_time_s: float
    status: str


@dataclass(frozen=True)
class StoredSolver:
    """The ``solver`` group of an optimal control result: its attributes (status, success,
    iterations, objective, criterion, terms, options, provenance; text decoded), the NLP
    decision vector ``x`` and Ipopt's multipliers, and of a multi-start solve the ``starts``
    columns (seed, objective, status, ...) with their attributes (summary, best_seed, ...)."""

    attrs: dict[str, Any]
    x: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    starts: dict[str, np.ndarray] = field(default_factory=dict)
    starts_attrs: dict[str, Any] = field(default_factory=dict)

    @property
    def status(self) -> str:
        """Ipopt's return status (KeyError when the file lacks it, as every field below)."""
        return str(self.attrs["status"])

    @property
    def success(self) -> bool:
        return bool(self.attrs["success"])

    @property
    def iterations(self) -> int:
        return int(self.attrs["iterations"])

    @property
    def objective(self) -> float:
        return float(self.attrs["objective"])

    @property
    def criterion(self) -> str:
        """The optimised criterion, ``1*effort``."""
        return str(self.attrs["criterion"])

    @property
    def wall_time_s(self) -> float:
        """Ipopt's wall time (s)."""
        return float(self.attrs["wall_time_s"])

    @property
    def constraint_violation(self) -> float:
        """The NLP's constraint violation at the optimum."""
        return float(self.attrs["constraint_violation"])

    @property
    def terms(self) -> dict[str, Any]:
        """The value of each term of the criterion, by term name."""
        return {k.removeprefix("term_"): v for k, v in self.attrs.items() if k.startswith("term_")}

    @property
    def has_starts(self) -> bool:
        """A multi-start result (``biooc solve --starts``)."""
        return bool(self.starts_attrs or self.starts)

    @property
    def starts_summary(self) -> str:
        """The spread of a multi-start solve, one line ("" when not stored)."""
        return str(self.starts_attrs.get("summary", ""))

    @property
    def best_seed(self) -> int:
        """The seed of the start the file holds (-1 when not stored)."""
        return int(self.starts_attrs.get("best_seed", -1))

    @property
    def start_rows(self) -> list[StoredStart]:
        """The ``starts`` columns as one :class:`StoredStart` per start."""
        s = self.starts
        return [
            StoredStart(
                seed=int(s["seed"][i]),
                success=bool(s["success"][i]),
                iterations=int(s["iterations"][i]),
                objective=float(s["objective"][i]),
                wall_time_s=float(s["wall_time_s"][i]),
                status=str(s["status"][i]),
            )
            for i in range(len(s.get("seed", ())))
        ]


@dataclass(frozen=True)
class StoredSweep:
    """The ``sweep`` group a sweep task adds: the task key, its inputs, cell, seed and
    perturbation, the criteria values and metrics, the summary line and the worker."""

    task_key: str
    task: dict
    cell: str
    seed: int
    perturbation: float
    values: dict
    metrics: dict
    summary: str
    worker: str


@dataclass
class StoredResult:
    """One result file, read. Arrays in SI units (the layout of :mod:`biooc.results.hdf5`).

    Every kind has ``kind``, ``provenance``, ``scenario``, ``time`` (N+1,) s and the
    ``diagnostics`` (:class:`StoredDiagnostics`). A simulation or optimal control result
    (``is_director``) also has ``model``, ``q``, ``p`` (N+1, 12K), ``multipliers`` (N+1, m),
    ``com[body]`` (N+1, 3), ``joints``; an optimal control result ``controls`` (N, n_c) N m,
    ``control_joints`` (joint -> [start, stop] columns), ``time_step`` s, ``solver``, and with
    muscles ``muscles[name]`` (:class:`StoredMuscle`). A muscle example (E1, E2) has
    ``coordinates`` (N+1, n) and ``muscle`` (:class:`StoredExampleMuscle`) instead.
    """

    path: Path
    kind: Kind
    provenance: Provenance
    scenario: StoredScenario
    time: np.ndarray
    diagnostics: StoredDiagnostics
    model: StoredModel | None = None
    q: np.ndarray | None = None
    p: np.ndarray | None = None
    multipliers: np.ndarray | None = None
    com: dict[str, np.ndarray] = field(default_factory=dict)
    joints: dict[str, StoredJoint] = field(default_factory=dict)
    controls: np.ndarray | None = None
    control_joints: dict[str, list[int]] = field(default_factory=dict)
    time_step: float | None = None
    muscles: dict[str, StoredMuscle] = field(default_factory=dict)
    solver: StoredSolver | None = None
    sweep: StoredSweep | None = None
    coordinates: np.ndarray | None = None
    muscle: StoredExampleMuscle | None = None

    def header_fields(self) -> dict:
        """The fields every report view of a result starts with: ``path``, ``name`` (the
        scenario's), ``kind``, ``integrator``, ``created``, ``description`` (stripped),
        ``scenario_text``, ``resolved`` (the stored resolved scenario as a mapping) and
        ``time`` (N+1,) s.

        Raises
        ------
        ResultError
            If the stored resolved scenario does not parse or is not a mapping.
        """
        resolved = self.scenario.resolved_mapping(self.path)
        return {
            "path": self.path,
            "name": self.provenance.scenario_name,
            "kind": str(self.kind),
            "integrator": self.provenance.integrator,
            "created": self.provenance.created,
            "description": str(resolved.get("description", "") or "").strip(),
            "scenario_text": self.scenario.text,
            "resolved": resolved,
            "time": self.time,
        }

    @property
    def n_steps(self) -> int:
        return len(self.time) - 1

    @property
    def is_director(self) -> bool:
        """A result of the director-formulation chain (simulation or optimal control)."""
        return self.kind is not Kind.MUSCLE_EXAMPLE

    @property
    def dt(self) -> float:
        """The time step (s): the stored ``time_step`` of an optimal control result, else
        the first step of the time grid."""
        if self.time_step is not None:
            return self.time_step
        return float(self.time[1] - self.time[0])

    @property
    def activations(self) -> dict[str, np.ndarray]:
        """The muscle activations on each interval (N,), by muscle name."""
        return {name: m.activation for name, m in self.muscles.items()}

    @property
    def excitations(self) -> dict[str, np.ndarray]:
        """With activation dynamics: the excitations on each interval (N,), by muscle name."""
        return {n: m.excitation for n, m in self.muscles.items() if m.excitation is not None}

    @property
    def activation_nodes(self) -> dict[str, np.ndarray]:
        """With activation dynamics: the activation states at the nodes (N+1,)."""
        return {
            n: m.activation_node for n, m in self.muscles.items() if m.activation_node is not None
        }

    def example_series(self) -> dict[str, np.ndarray]:
        """The series of a muscle example by dataset path, as ``biooc check`` names them and
        :func:`biooc.results.example_hdf5.run_series` gives a run's: ``coordinates``,
        ``muscle/<key>``, ``diagnostics/energy_total``, ``diagnostics/muscle_work`` and, for
        E2, ``diagnostics/angular_momentum``."""
        d, m = self.diagnostics, self.muscle
        series = {"coordinates": self.coordinates}
        series.update(
            {
                "muscle/length": m.length,
                "muscle/cc_length": m.cc_length,
                "muscle/force": m.force,
                "muscle/activation": m.activation,
            }
        )
        series["diagnostics/energy_total"] = d.energy_total
        series["diagnostics/muscle_work"] = d.muscle_work
        if d.angular_momentum is not None:
            series["diagnostics/angular_momentum"] = d.angular_momentum
        return series

    @property
    def torques(self) -> dict[str, np.ndarray]:
        """The stored joint torques (N, r_J), actuated joints only."""
        return {n: j.torque for n, j in self.joints.items() if j.torque is not None}
