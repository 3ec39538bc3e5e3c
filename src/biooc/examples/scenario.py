"""Scenario files for the three-component muscle examples E1 and E2, Maas (2014) 6.1.1.5.

These examples are not director chains driven by Hill muscles but self-contained models
(:mod:`biooc.examples`): a point mass hanging on the rat muscle through a gearing (E1)
and an arm on a spherical joint lifted by it (E2). Their files have an ``example`` section
instead of ``model`` and are run by ``biooc simulate`` like any forward-dynamics scenario::

    biooc: 1
    name: e1a
    example: {kind: point_mass, mass: 0.05, gearing: 1.0}
    simulation: {integrator: variational, dt: 1.0e-3, duration: 0.25}

Errors are located as in :func:`biooc.scenario.load.load_scenario` (file:line:col and the
field path).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import Field, StringConstraints, ValidationError, model_validator

from biooc.mechanics.integrators import INTEGRATORS, Integrator
from biooc.scenario._base import Name, Positive, Spec

__all__ = [
    "ExampleScenario",
    "LoadedExample",
    "is_example_file",
    "load_example",
    "simulate_example",
    "with_simulation",
]


class PointMassExample(Spec):
    """E1: a point mass lifted by the rat muscle through a gearing factor (6.11)-(6.12)."""

    kind: Literal["point_mass"] = "point_mass"
    mass: Positive = Field(0.05, description="Point mass, in kg (thesis: 0.05 and 0.2).")
    gearing: Positive = Field(1.0, description="Gearing factor G (1), thesis: 1 and 0.5.")


class ArmLiftExample(Spec):
    """E2: an arm on a spherical shoulder lifted by the scaled rat muscle (6.18)."""

    kind: Literal["arm_lift"] = "arm_lift"
    stimulus: Literal["single", "square"] = Field(
        "single", description="One contraction (6.4), or a square wave of `period`."
    )
    period: Positive = Field(1.0, description="Period of the square-wave stimulus, in s.")


class ExampleSimulation(Spec):
    """How the example is integrated."""

    integrator: Literal[INTEGRATORS] = Integrator.VARIATIONAL.value
    dt: Positive = Field(description="Time step, in s (output step of the adaptive ones).")
    duration: Positive = Field(description="Simulated time, in s; a multiple of dt.")
    rtol: Positive = Field(1e-8, description="Relative tolerance of dop853 and radau.")
    atol: Positive = Field(1e-12, description="Absolute tolerance of dop853 and radau.")

    @model_validator(mode="after")
    def _whole_steps(self) -> ExampleSimulation:
        n = self.duration / self.dt
        if abs(n - round(n)) > 1e-9 * max(n, 1.0) or round(n) < 1:
            msg = f"duration {self.duration:g} s is not a whole number of steps of {self.dt:g} s"
            raise ValueError(msg)
        if round(n) > 2_000_000:
            msg = f"{round(n)} steps exceed the limit of 2000000; use a larger dt"
            raise ValueError(msg)
        return self

    @property
    def n_steps(self) -> int:
        return round(self.duration / self.dt)


class ExampleOutput(Spec):
    file: Annotated[str, StringConstraints(min_length=1)] | None = Field(
        None, description="Result file; default results/<name>.h5."
    )


class ExampleScenario(Spec):
    """A muscle example file: ``biooc``, ``name``, ``description``, ``example``,
    ``simulation``, ``output``."""

    biooc: Literal[1] = Field(description="Schema version (the integer 1).")
    name: Name
    description: str = ""
    example: PointMassExample | ArmLiftExample = Field(discriminator="kind")
    simulation: ExampleSimulation
    output: ExampleOutput = Field(default_factory=ExampleOutput)

    @model_validator(mode="after")
    def _check_ranges(self) -> ExampleScenario:
        check_ranges(self)
        return self


def check_ranges(example_scenario: ExampleScenario) -> None:
    """The ranges of a muscle example file (:mod:`biooc.scenario.ranges`): the point mass,
    the gearing, the stimulus period and every other number.

    Raises
    ------
    pydantic_core.PydanticCustomError
        ``biooc_field`` with the location and the range.
    """
    from biooc.scenario.ranges import GEARING, MASS_KG, PERIOD_S, _every_number, _range

    ex = example_scenario.example
    if getattr(ex, "mass", None) is not None:
        _range(("example", "mass"), "point mass", ex.mass, *MASS_KG, "kg")
    if getattr(ex, "gearing", None) is not None:
        _range(("example", "gearing"), "gearing", ex.gearing, *GEARING, "")
    if getattr(ex, "period", None) is not None:
        _range(("example", "period"), "stimulus period", ex.period, *PERIOD_S, "s")
    _every_number(example_scenario, ())


@dataclass(frozen=True)
class LoadedExample:
    """A validated example file (the fields result files store, as for scenarios)."""

    spec: ExampleScenario
    path: Path
    text: str
    resolved_yaml: str
    sha256: str
    variant: str | None = None


def is_example_file(path: str | Path) -> bool:
    """Whether ``path`` is a readable YAML mapping with a top-level ``example`` key.

    Anything else (unreadable, invalid YAML) is left to the scenario loader to report.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return False
    if not isinstance(node, yaml.MappingNode):
        return False
    return any(isinstance(k, yaml.ScalarNode) and k.value == "example" for k, _ in node.value)


def load_example(path: str | Path) -> LoadedExample:
    """Read and validate a muscle example file.

    Raises
    ------
    ScenarioError
        Unreadable, invalid YAML, or not valid against :class:`ExampleScenario`; one line
        with file:line:col and the field path.
    """
    from biooc.scenario.located import located_error
    from biooc.scenario.safe_yaml import parse_yaml, read_text

    path = Path(path)
    text = read_text(path)
    root, data = parse_yaml(path, text)
    try:
        spec = ExampleScenario.model_validate(data)
    except ValidationError as exc:
        raise located_error(path, root, data, exc, ExampleScenario) from None
    if spec.output.file is None:
        spec = spec.model_copy(update={"output": ExampleOutput(file=f"results/{spec.name}.h5")})
    return _resolved(spec, path, text)


def _resolved(spec: ExampleScenario, path: Path, text: str) -> LoadedExample:
    resolved = yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False)
    return LoadedExample(
        spec=spec,
        path=path,
        text=text,
        resolved_yaml=resolved,
        sha256=hashlib.sha256(resolved.encode("utf-8")).hexdigest(),
    )


def with_simulation(loaded: LoadedExample, **changes) -> LoadedExample:
    """``loaded`` with simulation settings changed (command-line overrides), validated, so that
    the resolved scenario a result stores is the one that ran.

    Raises
    ------
    ScenarioError
        If the changed settings are invalid (e.g. the duration is not a whole number of steps).
    """
    from biooc.errors import ScenarioError

    changes = {k: v for k, v in changes.items() if v is not None}
    if not changes:
        return loaded
    try:
        sim = ExampleSimulation.model_validate({**loaded.spec.simulation.model_dump(), **changes})
    except ValidationError as exc:
        reason = exc.errors(include_url=False)[0]["msg"].removeprefix("Value error, ")
        raise ScenarioError(reason, path=f"{loaded.path}: simulation") from None
    spec = loaded.spec.model_copy(update={"simulation": sim})
    return _resolved(spec, loaded.path, loaded.text)


def simulate_example(spec: ExampleScenario):
    """Simulate the example ``spec`` describes with its simulation settings; returns the
    :class:`~biooc.examples.integrators.MuscleRun`.

    Raises
    ------
    SimulationError
        If a step of the integrator fails (Newton does not converge, RK4 diverges).
    """
    sim, ex = spec.simulation, spec.example
    if ex.kind == "point_mass":
        from biooc.examples.point_mass import simulate_point_mass

        return simulate_point_mass(
            ex.mass, ex.gearing, sim.dt, sim.duration, sim.integrator, rtol=sim.rtol, atol=sim.atol
        )
    from biooc.examples.arm import simulate_arm_lift

    return simulate_arm_lift(
        sim.dt,
        sim.duration,
        sim.integrator,
        stimulus=ex.stimulus,
        period=ex.period,
        rtol=sim.rtol,
        atol=sim.atol,
    )
