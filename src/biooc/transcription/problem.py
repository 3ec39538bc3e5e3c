"""An optimal control problem on a chain, independent of how it is transcribed or solved.

Built from a scenario by :mod:`biooc.scenario.build`; read by :mod:`biooc.transcription.dmocc`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biooc.mechanics.bodies import centre_of_mass, directors
from biooc.mechanics.chain import Chain
from biooc.muscles.actuation import Muscle


@dataclass(frozen=True)
class PointTarget:
    """A body point (body components from the COM, m) that must reach ``target`` (m)."""

    body: str
    point: np.ndarray
    target: np.ndarray


@dataclass(frozen=True)
class JointLimit:
    """Bounds (rad) on a joint's angles computed from the directors; NaN means unbounded."""

    joint: str
    lower: np.ndarray
    upper: np.ndarray


@dataclass(frozen=True)
class Circle:
    """A body point stays on a circle (centre m, radius m, unit plane normal) at every node."""

    body: str
    point: np.ndarray
    center: np.ndarray
    radius: float
    normal: np.ndarray


@dataclass(frozen=True)
class HalfSpace:
    """``normal . x >= offset`` (m) for a body point x at the selected nodes."""

    body: str
    point: np.ndarray
    normal: np.ndarray
    offset: float
    nodes: str  # "all" | "final" | "interior"


@dataclass(frozen=True)
class DirectorBound:
    """``lower <= d_I . w <= upper`` for director I (1-3) of a body, at the selected nodes.

    ``w`` is ``direction`` or, with ``toward`` set, the unit vector from the body's COM to
    that point (m).
    """

    body: str
    director: int
    direction: np.ndarray | None
    toward: np.ndarray | None
    lower: float
    upper: float
    nodes: str

    def value(self, q_body):
        """``d_I . w`` of a body's 12 coordinates (CasADi)."""
        import casadi as ca

        d = directors(q_body)[self.director - 1]
        if self.toward is not None:
            w = ca.DM(self.toward) - centre_of_mass(q_body)
            w = w / ca.norm_2(w)
        else:
            w = ca.DM(self.direction)
        return ca.dot(d, w)


@dataclass(frozen=True)
class Criterion:
    """A term of the objective: registry name, weight and its options."""

    name: str
    weight: float = 1.0
    options: dict = field(default_factory=dict)


@dataclass
class OptimalControlProblem:
    """Rest-to-rest (or from rest) optimal control of a chain, Maas (2014) (7.1).

    Attributes
    ----------
    chain : the model. n_steps : N (N+1 nodes).
    dt : fixed time step (s), or None with ``dt_bounds`` (s) for a free time step.
    q_init : (12K,) initial configuration.
    p_init : (12K,) initial momentum (N s), zero for a start from rest.
    final_rest : impose zero final generalised momentum (A.20).
    actuated : joint name -> torque bound (N m, inf for unbounded); unlisted joints carry
        no torque.
    """

    chain: Chain
    n_steps: int
    q_init: np.ndarray
    dt: float | None = None
    dt_bounds: tuple[float, float] | None = None
    p_init: np.ndarray | None = None
    final_rest: bool = True
    actuated: dict[str, float] = field(default_factory=dict)
    final_points: list[PointTarget] = field(default_factory=list)
    joint_limits: list[JointLimit] = field(default_factory=list)
    circles: list[Circle] = field(default_factory=list)
    half_spaces: list[HalfSpace] = field(default_factory=list)
    director_bounds: list[DirectorBound] = field(default_factory=list)
    effort_max: float | None = None
    criteria: list[Criterion] = field(default_factory=list)
    muscles: list[Muscle] = field(default_factory=list)
    activation_bounds: tuple[float, float] = (0.0, 1.0)
    max_increment: float | None = None  # rad per step on rotational increments
    # with :class:`biooc.muscles.activation.ActivationDynamics`, excitations are the controls
    # and activations states at the nodes (issue 17); None: activations are the controls
    activation_dynamics: object | None = None

    @property
    def n_muscles(self) -> int:
        return len(self.muscles)

    @property
    def has_activation_dynamics(self) -> bool:
        return self.activation_dynamics is not None and self.n_muscles > 0

    @property
    def free_time(self) -> bool:
        return self.dt is None

    @property
    def initial_momentum(self) -> np.ndarray:
        """p_0 (12K,), N s: ``p_init``, zero for a start from rest."""
        return np.zeros(self.chain.n_q) if self.p_init is None else self.p_init

    @property
    def starts_at_rest(self) -> bool:
        return self.p_init is None or not np.any(self.p_init)

    @property
    def nominal_dt(self) -> float:
        """The time step (s): the fixed one, else the middle of a free one's bounds."""
        return self.dt if self.dt is not None else float(np.mean(self.dt_bounds))

    def control_slices(self) -> dict[str, slice]:
        """Slices of the actuated joints' torques in the control vector of an interval."""
        out, start = {}, 0
        for j in self.chain.joints:
            if j.name in self.actuated:
                out[j.name] = slice(start, start + j.n_dof)
                start += j.n_dof
        return out

    @property
    def n_controls(self) -> int:
        return sum(self.chain.joint_by_name[n].n_dof for n in self.actuated)

    def control_matrix(self) -> np.ndarray:
        """S (n_dof, n_controls): the chain's torque vector is ``tau = S c``."""
        S = np.zeros((self.chain.n_dof, self.n_controls))
        for name, sl in self.control_slices().items():
            dof = self.chain.dof_slices[name]
            S[dof, sl] = np.eye(sl.stop - sl.start)
        return S

    def joint_torques(self, controls: np.ndarray) -> np.ndarray:
        """The chain's torques ``tau = S c`` (N, n_dof) of controls (N, n_controls)."""
        if not self.n_controls:
            return np.zeros((len(controls), self.chain.n_dof))
        return controls @ self.control_matrix().T

    def control_bounds(self) -> np.ndarray:
        """(n_controls,) symmetric bounds (N m)."""
        b = np.zeros(self.n_controls)
        for name, sl in self.control_slices().items():
            b[sl] = self.actuated[name]
        return b
