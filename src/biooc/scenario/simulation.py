"""The ``simulation`` section of a scenario: integrator, time grid, initial state, loads."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from biooc.mechanics.integrators import INTEGRATORS, Integrator
from biooc.scenario._base import (
    Positive,
    Spec,
    Vec3,
    field_error,
)
from biooc.scenario.limits import MAX_SIMULATION_STEPS
from biooc.scenario.loads import LoadSpec

_STEP_TOL = 1e-9


class InitialSpec(Spec):
    """Initial configuration and velocity; joints not named start at the reference
    configuration, at rest."""

    angles_deg: dict[str, list[float]] = Field(
        default_factory=dict,
        description="Joint name -> minimal coordinates in degrees: revolute 1 angle; cardan 2 "
        "(about the first, then the second axis); spherical 3 (intrinsic X-Y-Z Cardan angles "
        "about the parent's axes); free 3 (X-Y-Z Cardan orientation of the body).",
    )
    position: dict[str, Vec3] = Field(
        default_factory=dict,
        description="Free joints only: joint name -> centre of mass position, in m "
        "(default (0, 0, 0), the reference configuration).",
    )
    velocity: dict[str, list[float]] = Field(
        default_factory=dict,
        description="Joint name -> generalised velocities: free 6 (v in m/s, omega in rad/s, "
        "global); spherical 3, revolute 1, cardan 2, in rad/s.",
    )


class SimulationSpec(Spec):
    """Forward simulation: integrator, time grid, initial state and applied loads."""

    integrator: Literal[INTEGRATORS] = Field(
        Integrator.VARIATIONAL.value,
        description="variational (DEL with the discrete null space method), or a minimal "
        "coordinate baseline: rk4 (fixed step), dop853 or radau (adaptive).",
    )
    dt: Positive = Field(description="Time step, in s (output step of adaptive baselines).")
    duration: Positive = Field(description="Simulated time, in s; an integer multiple of dt.")
    initial: InitialSpec = Field(default_factory=InitialSpec)
    loads: list[LoadSpec] = Field(default_factory=list, description="Applied joint loads.")
    newton_tol: Positive = Field(1e-13, description="Newton residual tolerance per step.")
    newton_max_iter: int = Field(30, ge=1, description="Newton iterations per step.")
    rtol: Positive = Field(1e-10, description="Relative tolerance of adaptive baselines.")
    atol: Positive = Field(1e-12, description="Absolute tolerance of adaptive baselines.")

    @model_validator(mode="after")
    def _check_grid(self) -> SimulationSpec:
        if self.duration / self.dt > MAX_SIMULATION_STEPS:
            msg = (
                f"duration / dt = {self.duration / self.dt:.3g} steps; at most "
                f"{MAX_SIMULATION_STEPS} are supported"
            )
            raise field_error(("dt",), msg)
        n = round(self.duration / self.dt)
        if n < 1 or abs(n * self.dt - self.duration) > _STEP_TOL * self.duration:
            msg = (
                f"duration {self.duration:g} s is not an integer multiple of dt {self.dt:g} s "
                f"(ratio {self.duration / self.dt:.6g})"
            )
            raise field_error(("duration",), msg)
        return self

    @property
    def n_steps(self) -> int:
        """Number of time steps, duration / dt."""
        return round(self.duration / self.dt)
