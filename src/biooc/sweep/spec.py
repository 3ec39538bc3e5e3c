"""The sweep file: a versioned YAML document naming scenarios and a grid over criteria, node
counts, scenario fields (by path) and multi-start seeds.

Validated by :class:`SweepFile` (pydantic) and read by :func:`load_sweep`. Errors are one
:class:`~biooc.errors.ScenarioError` line ``file:line:col: field.path: message``, located in
the YAML like the scenario loader's.

===============  ==========================================================================
key              meaning
===============  ==========================================================================
``biooc_sweep``  schema version, the integer 1
``name``         letters, digits, ``_``, ``-``; default output ``results/sweeps/<name>``
``scenarios``    scenario files (relative to the sweep file)
``variant``      a variant applied to every scenario (default none)
``criteria``     criteria, one grid axis (default: the scenario's own objective)
``nodes``        N, an integer or a list, one grid axis (default: the scenario's steps)
``parameters``   field path -> list of values, one grid axis each (full product)
``seeds``        n (seeds 0..n-1) or a list of seeds; 0 is the unperturbed guess
``perturbation`` size of a seed's perturbation of the initial guess (fraction, 0.1)
``output``       result directory (relative to the working directory)
===============  ==========================================================================
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from biooc.errors import BioocError, InterruptError, ScenarioError
from biooc.scenario._base import field_error, refuse_booleans

__all__ = [
    "ClusterLostError",
    "SweepError",
    "SweepFile",
    "SweepInterruptedError",
    "SweepSpec",
    "load_sweep",
]


class SweepError(BioocError):
    """Raised when a sweep cannot run: the Dask scheduler cannot be reached, or the output
    directory cannot be created. (A failing task is not an error: it is a row of the
    summary.)"""

    exit_code = 2


class ClusterLostError(BioocError):
    """Raised after a sweep on a Dask cluster lost its scheduler or every worker for longer
    than the timeout (:func:`biooc.sweep.executors.dask_timeout_s`), once the results of the
    finished tasks and the summary (the others as not run) are written. Exit code 1."""

    exit_code = 1


class SweepInterruptedError(InterruptError):
    """Raised after Ctrl-C (or SIGTERM) stopped a sweep, once the results of the finished
    tasks and the summary are written (a rerun resumes). Exit code 130 (143 for SIGTERM)."""


Name = Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]+$", min_length=1)]


class SweepFile(BaseModel):
    """Schema of a sweep file (see the module docstring)."""

    model_config = ConfigDict(extra="forbid")

    biooc_sweep: Literal[1] = Field(description="schema version")
    name: Name
    description: str = ""
    scenarios: list[str] = Field(min_length=1, description="scenario files")
    variant: str | None = None
    criteria: list[str | None] | None = Field(
        default=None, description="criteria; null (or omitted) is the scenario's objective"
    )
    nodes: int | list[int] | None = Field(default=None, description="N, number of steps")
    parameters: dict[str, list[Any]] = Field(
        default_factory=dict, description="scenario field path -> values"
    )
    seeds: int | list[int] = Field(default=1, description="n or a list of seeds")
    perturbation: float = Field(default=0.1, gt=0.0, le=1.0, description="fraction, 1")
    output: str | None = None

    @model_validator(mode="before")
    @classmethod
    def _refuse_booleans(cls, data: Any) -> Any:
        return refuse_booleans(cls, data)

    @field_validator("criteria")
    @classmethod
    def _criteria(cls, value):
        if value is not None and not value:
            raise field_error((), "give at least one criterion, or leave 'criteria' out")
        for i, c in enumerate(value or []):
            if c in value[:i]:
                raise field_error((i,), f"criterion {c!r} is listed twice")
        return value

    @field_validator("nodes")
    @classmethod
    def _nodes(cls, value):
        if isinstance(value, list) and not value:
            raise field_error((), "give at least one N, or leave 'nodes' out")
        from biooc.scenario.limits import MAX_STEPS

        for i, n in enumerate([value] if isinstance(value, int) else value or []):
            if not 4 <= n <= MAX_STEPS:
                # held to the scenario's own step limit: nodes [10, 1000000] reached 18 GB
                msg = (
                    f"N must be at least 4, got {n}"
                    if n < 4
                    else f"N must be at most {MAX_STEPS}, got {n}"
                )
                raise field_error(() if isinstance(value, int) else (i,), msg)
        return value

    @field_validator("parameters")
    @classmethod
    def _parameters(cls, value):
        from biooc.scenario.overrides import override_parts

        for field, values in value.items():
            try:
                override_parts(field)
            except ValueError as exc:
                raise field_error((field,), str(exc)) from None
            if not values:
                raise field_error((field,), "give at least one value")
        return value

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, value):
        if isinstance(value, int):
            if value < 1:
                raise field_error((), f"the number of seeds must be at least 1, got {value}")
            return value
        if not value:
            raise field_error((), "give at least one seed")
        for i, seed in enumerate(value):
            if seed < 0:
                raise field_error((i,), f"seeds are non-negative integers, got {seed}")
            if seed in value[:i]:
                raise field_error((i,), f"seed {seed} is listed twice")
        return value


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file with its scenarios resolved.

    Attributes
    ----------
    file : the validated document. path : the sweep file.
    scenarios : (path, text) of each scenario, paths relative to the working directory when
        possible.
    """

    file: SweepFile
    path: Path
    scenarios: tuple[tuple[str, str], ...]

    @property
    def criteria(self) -> list[str | None]:
        return list(self.file.criteria) if self.file.criteria else [None]

    @property
    def nodes(self) -> list[int | None]:
        n = self.file.nodes
        return [n] if isinstance(n, int) or n is None else list(n)

    @property
    def n_tasks(self) -> int:
        """The number of tasks, counted without expanding the grid (a ``seeds: 100000000``
        must be refused before a list of that length exists)."""
        f = self.file
        n = len(self.scenarios) * len(self.criteria) * len(self.nodes)
        n *= f.seeds if isinstance(f.seeds, int) else len(f.seeds)
        for values in f.parameters.values():
            n *= len(values)
        return n

    @property
    def seeds(self) -> list[int]:
        s = self.file.seeds
        return list(range(s)) if isinstance(s, int) else list(s)

    def output_dir(self) -> Path:
        return Path(self.file.output or f"results/sweeps/{self.file.name}")


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file and read its scenario files.

    Raises
    ------
    ScenarioError
        The file is missing, not YAML, does not validate, or names a scenario file that
        cannot be read: one line naming file:line:col and the field.
    """
    from biooc.scenario.located import find_node, located_error
    from biooc.scenario.safe_yaml import node_where, parse_yaml, read_text

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError("sweep file not found", path=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read the sweep file: {exc}", path=str(path)) from None
    if not text.strip():
        raise ScenarioError("the file is empty; expected a sweep mapping", path=str(path))
    root, data = parse_yaml(path, text)
    try:
        spec = SweepFile.model_validate(data)
    except ValidationError as exc:
        raise located_error(path, root, data, exc, schema=SweepFile) from None
    scenarios = []
    for i, entry in enumerate(spec.scenarios):
        file = Path(entry) if Path(entry).is_absolute() else path.parent / entry
        file = Path(os.path.normpath(file))
        try:  # with the scenario loader's checks (size, encoding)
            scenarios.append((str(file), read_text(file)))
        except ScenarioError as exc:
            msg = f"cannot read scenario: {exc}"
            where = node_where(path, find_node(root, ("scenarios", i)))
            raise ScenarioError(msg, path=f"{where}: scenarios[{i}]") from None
    return SweepSpec(file=spec, path=path, scenarios=tuple(scenarios))
