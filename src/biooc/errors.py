"""Exceptions of biooc. The CLI catches :class:`BioocError` and maps it to an exit code."""

from __future__ import annotations


class BioocError(Exception):
    """Base class of every error biooc raises on purpose.

    ``exit_code`` is the process exit code the CLI uses for it.
    """

    exit_code = 1

    def __init__(self, msg: str, *, path: str | None = None) -> None:
        self.path = path
        super().__init__(f"{path}: {msg}" if path else msg)


class ScenarioError(BioocError):
    """Raised when a scenario file cannot be read, parsed or validated, or refers to unknown
    names. ``path`` names the file and, where known, line:column and the field path."""

    exit_code = 2


class ModelError(BioocError):
    """Raised when a model is inconsistent: a body without a joint, a cycle in the joint graph,
    joint axes that are not orthogonal, non-positive masses."""

    exit_code = 2


class SimulationError(BioocError):
    """Raised when forward simulation fails: Newton does not converge at a step, or a minimal
    coordinate baseline hits a singular chart."""

    exit_code = 3


class ResultError(BioocError):
    """Raised when a result file cannot be written or read, or lacks a required dataset."""

    exit_code = 4
