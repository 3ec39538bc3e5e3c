"""Schema of a biooc scenario file (version 1): pydantic models, one per YAML section.

Top-level sections map one-to-one to classes: ``model`` -> :class:`ModelSpec`,
``simulation`` -> :class:`SimulationSpec`, ``output`` -> :class:`OutputSpec`. An optimal
control ``problem`` section will be added next to ``simulation`` as its own class.
Every model forbids unknown keys. SI units throughout; a key in another unit says so
(``angles_deg``, ``frequency_hz``, ``phase_deg``).

Errors that a validator finds across fields (an unknown body name, a load of the wrong width)
are raised as :class:`pydantic_core.PydanticCustomError` of type ``biooc_field`` whose context
carries ``loc``, the location of the offending value relative to the model that raised it, and
``detail``, the message without the location. :mod:`biooc.scenario.load` uses both to point
at file:line:col.

References
----------
Maas (2014), sec. 5.2 (joints, velocity formulations: eqs. (5.24)/(5.26) relative,
(5.32)/(5.34) independent) and sec. 4.3 (the three-body pendulum).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, StringConstraints, field_validator, model_validator
from pydantic_core import PydanticCustomError

from biooc.scenario._base import (
    GROUND,
    Name,
    Spec,
    Vec3,
    field_error,
    field_path,
)
from biooc.scenario.loads import ConstantLoad, HarmonicLoad, LoadSpec, TableLoad
from biooc.scenario.model import BodySpec, JointSpec, ModelSpec
from biooc.scenario.problem import ProblemSpec, SolverSpec
from biooc.scenario.references import check_scenario_references
from biooc.scenario.shapes import ConeShape, CuboidShape, CylinderShape, PyramidShape, ShapeSpec
from biooc.scenario.simulation import InitialSpec, SimulationSpec

__all__ = [
    "GROUND",
    "BodySpec",
    "ConeShape",
    "ConstantLoad",
    "CuboidShape",
    "CylinderShape",
    "HarmonicLoad",
    "InitialSpec",
    "JointSpec",
    "LoadSpec",
    "ModelSpec",
    "OutputSpec",
    "PyramidShape",
    "Scenario",
    "ShapeSpec",
    "SimulationSpec",
    "TableLoad",
    "Vec3",
    "field_path",
]


class OutputSpec(Spec):
    """Where results go."""

    file: Annotated[str, StringConstraints(min_length=1)] | None = Field(
        None,
        description="Result file (HDF5), relative to the working directory and inside it; "
        "the loader fills in results/<name>.h5.",
    )

    @field_validator("file")
    @classmethod
    def _check_file(cls, v: str | None) -> str | None:
        # a shared scenario must not write outside the directory biooc runs in
        if v is None:
            return v
        parts = v.replace("\\", "/").split("/")
        if v.startswith(("/", "\\", "~")) or ":" in parts[0] or ".." in parts:
            msg = (
                f"must be a relative path inside the working directory, without '..' "
                f"(got {v!r}); use -o to write elsewhere"
            )
            raise PydanticCustomError("biooc_output", msg)
        if not v.endswith(".h5"):
            raise PydanticCustomError("biooc_output", f"must end in .h5 (got {v!r})")
        return v


# --------------------------------------------------------------------------- scenario


class Scenario(Spec):
    """A scenario file, schema version 1."""

    biooc: Literal[1] = Field(description="Schema version (the integer 1).")
    name: Name = Field(description="Scenario name, letters, digits, '_' and '-'.")
    description: str = ""
    applied_variant: Name | None = Field(
        None, description="Variant applied to produce this resolved scenario; set by the loader."
    )
    model: ModelSpec
    simulation: SimulationSpec | None = None
    problem: ProblemSpec | None = None
    solver: SolverSpec = Field(default_factory=SolverSpec)
    output: OutputSpec = Field(default_factory=OutputSpec)
    criterion_overrides: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="Criterion name -> override mapping, deep-merged into the document by the "
        "loader when that criterion is selected (e.g. torque bounds for joint_reaction).",
    )
    variants: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="Variant name -> override mapping, deep-merged into the document by the "
        "loader (mappings merge, other values replace).",
    )

    @field_validator("biooc", mode="before")
    @classmethod
    def _check_version_type(cls, v: Any) -> Any:
        if isinstance(v, bool):
            msg = f"schema version must be the integer 1, found {v!r}"
            raise PydanticCustomError("biooc_version", msg)
        return v

    def with_steps(self, steps: int) -> Scenario:
        """This scenario with ``problem.steps`` = ``steps``, unvalidated: for an N that is
        already known to be valid (the N of a stored result). The user's N goes through the
        loader (:func:`biooc.scenario.load.load_scenario` ``steps``), which validates it."""
        return self.model_copy(update={"problem": self.problem.model_copy(update={"steps": steps})})

    @model_validator(mode="after")
    def _check_references(self) -> Scenario:
        check_scenario_references(
            self.model, self.problem, self.simulation, self.criterion_overrides
        )
        return self

    @model_validator(mode="after")
    def _check_continuation(self) -> Scenario:
        if self.solver.continuation == "activation_dynamics" and (
            self.model.activation_dynamics is None
        ):
            msg = "activation_dynamics needs model.activation_dynamics, which this model lacks"
            raise field_error(("solver", "continuation"), msg)
        return self

    @model_validator(mode="after")
    def _check_ranges(self) -> Scenario:
        from biooc.scenario.ranges import check_scenario

        check_scenario(self)
        return self
