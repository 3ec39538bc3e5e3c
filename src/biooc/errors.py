"""Exceptions of biooc. The CLI catches :class:`BioocError` and maps it to an exit code.

Exit codes: 0 success; 1 the computation did not succeed (Ipopt did not converge, Newton
failed, ``biooc check`` found a problem); 2 bad input or usage (scenario, options, missing,
corrupt or foreign result files); 130 interrupted (Ctrl-C, SIGINT), 143 terminated (SIGTERM).
"""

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

    exit_code = 1


class ResultError(BioocError):
    """Raised when a result file cannot be written or read: missing, truncated, corrupt, not
    HDF5, not a biooc result, or lacking a required dataset; or its directory does not exist."""

    exit_code = 2


class GuessError(BioocError):
    """Raised when no initial guess can be built: the inverse kinematics of a target fails,
    or a previous result (``--init``) does not fit the problem. Bad input: exit code 2."""

    exit_code = 2


class InterruptError(BioocError):
    """Raised when the user interrupts a computation (SIGINT, Ctrl-C, or SIGTERM); nothing
    was written except, on request, a clearly named partial result. Exit code 130 for
    SIGINT, 143 for SIGTERM (128 + the signal that arrived, :mod:`biooc.interrupts`)."""

    exit_code = 130

    def __init__(self, msg: str, *, path: str | None = None) -> None:
        super().__init__(msg, path=path)
        import sys

        interrupts = sys.modules.get("biooc.interrupts")
        if interrupts is not None and interrupts.last_signal() is not None:
            self.exit_code = interrupts.exit_code()


def with_file(exc: BioocError, file: object) -> BioocError:
    """``exc`` (a field-level error found while building, ``path`` like ``simulation.dt``)
    with the scenario file named in front of its path; unchanged when it names the file, and
    an interruption unchanged (it is not about the file: ``error: interrupted (SIGINT)``)."""
    if isinstance(exc, InterruptError):
        return exc
    if exc.path is not None and str(exc.path).startswith(str(file)):
        return exc
    detail = str(exc)[len(f"{exc.path}: ") :] if exc.path is not None else str(exc)
    where = f"{file}: {exc.path}" if exc.path is not None else str(file)
    return type(exc)(detail, path=where)
