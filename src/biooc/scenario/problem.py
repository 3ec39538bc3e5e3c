"""Schema of the optimal control sections: ``problem`` (Maas 2014, (7.1)) and ``solver``.

Cross references (bodies, joints, criteria) are checked by :class:`~biooc.scenario.schema.
Scenario`, which knows the model.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

from biooc.scenario._base import Name, NonNegative, Positive, Spec, Vec3, field_error
from biooc.scenario.limits import MAX_STEPS

NodeSet = Literal["all", "final", "interior"]


class BodyPointSpec(Spec):
    """A point fixed in a body: body components (m) from its centre of mass."""

    body: Name
    point: Vec3 = Field((0.0, 0.0, 0.0), description="Body components from the COM, m.")


class PointTargetSpec(BodyPointSpec):
    """A body point that must be at ``target`` (global, m)."""

    target: Vec3 = Field(description="Global position, m.")


class DirectorSpec(Spec):
    """``min <= d_I . w <= max`` for director I of a body at the selected nodes, where w is
    ``direction`` (global, normalised) or the unit vector from the COM ``toward`` a point."""

    body: Name
    director: Literal[1, 2, 3]
    direction: Vec3 | None = None
    toward: Vec3 | None = Field(None, description="Global point, m.")
    min: float | None = None
    max: float | None = None
    nodes: NodeSet = "all"

    @model_validator(mode="after")
    def _check(self) -> DirectorSpec:
        if (self.direction is None) == (self.toward is None):
            raise field_error(("direction",), "give exactly one of 'direction' and 'toward'")
        if self.min is None and self.max is None:
            raise field_error(("min",), "give 'min', 'max' or both")
        if self.direction is not None and sum(c * c for c in self.direction) < 1e-24:
            raise field_error(("direction",), "must be a non-zero vector")
        if self.min is not None and self.max is not None and self.min > self.max:
            msg = f"min {self.min:g} is above max {self.max:g}; no director can satisfy both"
            raise field_error(("min",), msg)
        too_high = self.min is not None and self.min > 1
        if too_high or (self.max is not None and self.max < -1):
            key, v = ("min", self.min) if too_high else ("max", self.max)
            msg = f"{key} {v:g} is outside [-1, 1], the range of d_I . w for unit vectors"
            raise field_error((key,), msg)
        return self


class HalfSpaceSpec(BodyPointSpec):
    """``normal . x >= offset`` for a body point x (m) at the selected nodes."""

    normal: Vec3
    offset: float = Field(0.0, description="m")
    nodes: NodeSet = "all"


class CircleSpec(BodyPointSpec):
    """The body point stays on a circle at every node (centre m, radius m, plane normal)."""

    center: Vec3
    radius: Positive
    normal: Vec3


class JointLimitSpec(Spec):
    """Bounds on a joint's angles (deg) in the order of its axes; null = unbounded."""

    min_deg: list[float | None]
    max_deg: list[float | None]

    @model_validator(mode="after")
    def _check_order(self) -> JointLimitSpec:
        for i, (lo, hi) in enumerate(zip(self.min_deg, self.max_deg, strict=False)):
            if lo is not None and hi is not None and lo > hi:
                msg = f"lower bound {lo:g} deg is above the upper bound {hi:g} deg"
                raise field_error(("min_deg", i), msg)
        return self


class CriterionSpec(Spec):
    """A weighted criterion; further keys are the criterion's options (e.g. jerk's body)."""

    weight: float = 1.0
    body: Name | None = None
    point: Vec3 | None = None
    direction: Vec3 | None = None
    effort_weight: NonNegative | None = Field(
        None,
        description="jerk of a body point: weight of the control effort added as a tie-break, "
        "(m^2/s^5) / (N^2 m^2 s) = 1 / (N^2 s^6); see the jerk criterion.",
    )

    def options(self) -> dict[str, Any]:
        pairs = (
            ("body", self.body),
            ("point", self.point),
            ("direction", self.direction),
            ("effort_weight", self.effort_weight),
        )
        return {k: v for k, v in pairs if v is not None}


class LogSpiralSpec(BodyPointSpec):
    """A body point whose path ``biooc compare`` measures against the logarithmic spiral
    through its start and end points about ``center`` in the plane normal to ``normal``
    (Kamper et al. 2003; Maas (2014) Fig. 8.2)."""

    center: Vec3 = Field((0.0, 0.0, 0.0), description="m")
    normal: Vec3 = (1.0, 0.0, 0.0)


class ProblemInitialSpec(Spec):
    """Start posture: joint angles (deg), or the closest posture that puts a body point at a
    target (inverse kinematics from ``angles_deg``), always from rest."""

    angles_deg: dict[str, list[float]] = Field(default_factory=dict)
    point: PointTargetSpec | None = None
    directors: list[DirectorSpec] = Field(default_factory=list, description="For the IK.")


class ProblemFinalSpec(Spec):
    """End conditions: rest (zero generalised momentum, (A.20)), body points at targets
    ((A.18)) and director inequalities."""

    rest: bool = True
    points: list[PointTargetSpec] = Field(default_factory=list)
    directors: list[DirectorSpec] = Field(default_factory=list)


class ProblemSpec(Spec):
    """An optimal control problem (DMOCC, Maas (2014) ch. 7).

    Time: ``steps`` N and exactly one of ``duration`` (fixed T, s), ``dt`` (fixed, s),
    ``dt_range`` (free time step bounds, s) or ``duration_range`` (free T bounds, s).
    """

    steps: int = Field(ge=4, description="Number of time steps N (N+1 nodes).")
    duration: Positive | None = Field(None, description="s")
    dt: Positive | None = Field(None, description="s")
    dt_range: tuple[Positive, Positive] | None = Field(None, description="s")
    duration_range: tuple[Positive, Positive] | None = Field(None, description="s")
    initial: ProblemInitialSpec = Field(default_factory=ProblemInitialSpec)
    final: ProblemFinalSpec = Field(default_factory=ProblemFinalSpec)
    actuation: dict[str, float | None] = Field(
        description="Actuated joint -> symmetric torque bound (N m; null = unbounded)."
    )
    activation_bounds: tuple[float, float] = Field(
        (0.0, 1.0), description="Bounds on every muscle activation (1)."
    )
    max_increment_deg: Positive | None = Field(
        None,
        description="Bound on every rotational increment u of one step (deg): keeps the "
        "motion resolved by the time grid, so that an optimiser cannot gain energy from the "
        "discretisation error of huge steps.",
    )
    joint_limits: dict[str, JointLimitSpec] = Field(default_factory=dict)
    circle: CircleSpec | None = None
    half_spaces: list[HalfSpaceSpec] = Field(default_factory=list)
    directors: list[DirectorSpec] = Field(default_factory=list)
    effort_max: Positive | None = Field(None, description="Bound on 1/2 dt sum |tau|^2, N^2 m^2 s.")
    criteria: dict[str, CriterionSpec | float] = Field(
        description="Criterion name -> weight or {weight, options}; the objective is the sum."
    )
    criterion_options: dict[str, CriterionSpec] = Field(
        default_factory=dict,
        description="Options of criteria used when they are selected or evaluated (compare).",
    )
    log_spiral: LogSpiralSpec | None = None

    @model_validator(mode="after")
    def _check_time(self) -> ProblemSpec:
        if self.steps > MAX_STEPS:
            msg = f"at most {MAX_STEPS} time steps are supported (got {self.steps})"
            raise field_error(("steps",), msg)
        given = [
            k
            for k in ("duration", "dt", "dt_range", "duration_range")
            if getattr(self, k) is not None
        ]
        fixed = self.duration / self.steps if self.duration is not None else self.dt
        for key in ("dt_range", "duration_range"):
            rng = getattr(self, key)
            if fixed is None or rng is None:
                continue
            lo, hi = (r / self.steps for r in rng) if key == "duration_range" else rng
            if not lo <= fixed <= hi:
                msg = (
                    f"the time step range [{lo:g}, {hi:g}] s excludes the fixed time step "
                    f"{fixed:g} s ({'duration / steps' if self.duration else 'dt'}); give "
                    "either a fixed time or a range"
                )
                raise field_error((key,), msg)
        if len(given) != 1:
            msg = "give exactly one of duration, dt, dt_range, duration_range; found " + (
                ", ".join(given) if given else "none"
            )
            raise field_error(("steps",), msg)
        for key in ("dt_range", "duration_range"):
            rng = getattr(self, key)
            if rng is not None and not rng[0] < rng[1]:
                raise field_error((key,), f"lower bound {rng[0]} must be below {rng[1]}")
        if not self.criteria:
            raise field_error(("criteria",), "at least one criterion is needed")
        lo, hi = self.activation_bounds
        if not 0 <= lo <= hi <= 1:
            msg = f"need 0 <= lower <= upper <= 1 for activations, found [{lo:g}, {hi:g}]"
            raise field_error(("activation_bounds",), msg)
        return self

    def time_step(self) -> tuple[float | None, tuple[float, float] | None]:
        """(fixed dt, None) or (None, (dt_min, dt_max)) in s."""
        if self.duration is not None:
            return self.duration / self.steps, None
        if self.dt is not None:
            return self.dt, None
        if self.dt_range is not None:
            return None, (self.dt_range[0], self.dt_range[1])
        lo, hi = self.duration_range
        return None, (lo / self.steps, hi / self.steps)

    def options_for(self, name: str) -> dict[str, Any]:
        """Options of criterion ``name``: ``criterion_options`` overlaid by ``criteria``."""
        base = self.criterion_options.get(name)
        options = base.options() if base else {}
        spec = self.criteria.get(name)
        if isinstance(spec, CriterionSpec):
            options.update(spec.options())
        return options

    def criterion_list(self) -> list[tuple[str, float, dict[str, Any]]]:
        """(name, weight, options): options from ``criteria`` over ``criterion_options``."""
        return [
            (
                name,
                spec.weight if isinstance(spec, CriterionSpec) else float(spec),
                self.options_for(name),
            )
            for name, spec in self.criteria.items()
        ]


class SolverSpec(Spec):
    """Ipopt settings (casadi.nlpsol, exact derivatives)."""

    tol: Positive = 1e-8
    max_iter: int = Field(3000, ge=1)
    hessian: Literal["exact", "limited-memory"] = "exact"
    linear_solver: str = "mumps"
    feasibility_first: bool = Field(
        False, description="First solve with objective 0 (feasibility), then optimise."
    )
    initial_guess: Literal["interpolation", "simulation"] = "interpolation"
    continuation: Literal["none", "activation_dynamics"] = Field(
        "none",
        description="activation_dynamics: each start first solves the problem without the "
        "activation dynamics (activations as controls, excitation criteria as activation "
        "criteria), then the problem with them from that optimum. Needs "
        "model.activation_dynamics; --init replaces the first solve.",
    )
    print_level: int = Field(0, ge=0, le=12)
    starts: int = Field(
        1,
        ge=1,
        le=64,
        description="Deterministic starts (seed 0 the plain guess, the others perturbed), "
        "solved on local worker processes; the best feasible optimum is written with "
        "solver/starts (biooc solve --starts overrides it).",
    )
    options: dict[str, float | int | str] = Field(
        default_factory=dict,
        description="Further Ipopt options: any of Ipopt's registered options but those that "
        "name files or have their own field here, typed and bounded as Ipopt registers them "
        "(:mod:`biooc.scenario.ipopt_options`).",
    )

    @field_validator("linear_solver")
    @classmethod
    def _check_linear_solver(cls, v: str) -> str:
        from biooc.scenario.ipopt_options import LINEAR_SOLVERS

        if v not in LINEAR_SOLVERS:
            msg = f"unknown linear solver {v!r}; Ipopt knows {', '.join(LINEAR_SOLVERS)}"
            raise PydanticCustomError("biooc_solver", msg)
        return v

    @field_validator("options")
    @classmethod
    def _check_options(cls, v: dict[str, Any]) -> dict[str, Any]:
        from biooc.scenario.ipopt_options import check_ipopt_option, ipopt_value

        for name, value in v.items():
            problem = check_ipopt_option(name, value)
            if problem is not None:
                raise field_error((name,), problem)
        return {name: ipopt_value(name, value) for name, value in v.items()}
