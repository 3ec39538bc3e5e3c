"""The preflight resource budget: what a command may ask of the machine, checked before any
work starts (before a grid is expanded, an array allocated or a transcription built).

=====================  ================================  ==========================================
budget                 default                           how to raise it
=====================  ================================  ==========================================
tasks of a sweep       :data:`DEFAULT_MAX_TASKS`         ``biooc sweep --max-tasks N``
nodes of a sweep       :data:`NODES_PER_TASK` x tasks    ``--max-tasks`` (scales with it)
simulation steps       :data:`~biooc.scenario.limits.    fixed (a smaller ``duration`` or larger
                       MAX_SIMULATION_STEPS`             ``dt``)
estimated memory       :data:`DEFAULT_MEMORY_GB` GB      environment ``BIOOC_MAX_MEMORY_GB``
=====================  ================================  ==========================================

The memory estimates are deliberately simple upper bounds calibrated on the shipped
scenarios (``reach``: 127 MB at N = 26, 385 MB at N = 400; ``pendulum3``: about 31 kB per
simulated step, most of it the constraint Jacobian of every step that the diagnostics use).
Both grow with the square of the coordinates per node, 12 per body.
"""

from __future__ import annotations

import math
import os

from biooc.errors import BioocError
from biooc.scenario.limits import MAX_SIMULATION_STEPS

__all__ = [
    "DEFAULT_MAX_TASKS",
    "DEFAULT_MEMORY_GB",
    "NODES_PER_TASK",
    "BudgetError",
    "check_nlp_budget",
    "check_simulation_budget",
    "check_sweep_budget",
    "memory_budget_bytes",
    "nlp_bytes",
    "simulation_bytes",
]

DEFAULT_MAX_TASKS = 1000
"""Most solves of one ``biooc sweep`` unless ``--max-tasks`` says otherwise."""

NODES_PER_TASK = 500
"""Nodes budget of a sweep per allowed task: the sum of N over its tasks is at most
``NODES_PER_TASK * max_tasks``."""

DEFAULT_MEMORY_GB = 2.0
"""Estimated memory (GB, 10^9 bytes) one solve or simulation may need; the environment
variable ``BIOOC_MAX_MEMORY_GB`` replaces it."""

MEMORY_ENV = "BIOOC_MAX_MEMORY_GB"

_BASE_BYTES = 150e6  # the interpreter, numpy, CasADi, h5py
_NLP_BYTES_PER_COORD2 = 600.0  # per node and per (coordinate per node)^2
_SIM_BYTES_PER_COORD2 = 24.0  # per step and per (coordinate per step)^2
_SIM_BYTES_PER_COORD = 200.0  # per step and coordinate: q, p, lam, diagnostics


class BudgetError(BioocError):
    """Raised before any work when a command would exceed the resource budget (too many
    tasks or nodes in a sweep, too many simulation steps, too much estimated memory); the
    message names the budget and how to raise it. Bad input: exit code 2."""

    exit_code = 2


def memory_budget_bytes() -> float:
    """The memory budget in bytes: ``BIOOC_MAX_MEMORY_GB`` or :data:`DEFAULT_MEMORY_GB`.

    Raises
    ------
    BudgetError
        If the environment variable is set but not a positive number.
    """
    raw = os.environ.get(MEMORY_ENV)
    if raw is None or not raw.strip():
        return DEFAULT_MEMORY_GB * 1e9
    try:
        gb = float(raw)
    except ValueError:
        gb = math.nan
    if not (math.isfinite(gb) and gb > 0):
        msg = f"environment variable {MEMORY_ENV}={raw!r} must be a positive number of GB"
        raise BudgetError(msg)
    return gb * 1e9


def nlp_bytes(n_bodies: int, n_steps: int, n_muscles: int = 0) -> float:
    """Estimated peak memory (bytes) of building and solving an optimal control problem with
    ``n_steps`` steps: the transcription, the Jacobian and Hessian and MUMPS' factors."""
    coords = 12 * n_bodies + n_muscles
    return _BASE_BYTES + (n_steps + 1) * _NLP_BYTES_PER_COORD2 * coords**2


def simulation_bytes(n_bodies: int, n_steps: float) -> float:
    """Estimated peak memory (bytes) of a forward simulation of ``n_steps`` steps with its
    diagnostics."""
    coords = 12 * n_bodies
    per_step = _SIM_BYTES_PER_COORD2 * coords**2 + _SIM_BYTES_PER_COORD * coords
    return _BASE_BYTES + (n_steps + 1) * per_step


def _count(n: int) -> str:
    return str(n) if n < 10**12 else "more than 10^12"


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def _check_memory(need: float, what: str, where: str | None) -> None:
    budget = memory_budget_bytes()
    if need > budget:
        msg = (
            f"{what} needs an estimated {_gb(need)} of memory, over the budget of {_gb(budget)}; "
            f"use fewer steps, or raise the budget with {MEMORY_ENV}"
        )
        raise BudgetError(msg, path=where)


def check_simulation_budget(
    n_bodies: int, dt: float, duration: float, *, where: str | None = None
) -> int:
    """The number of steps ``duration / dt`` when it is within the budget.

    Raises
    ------
    BudgetError
        If dt or the duration is not a finite positive number, if the steps exceed
        :data:`~biooc.scenario.limits.MAX_SIMULATION_STEPS`, or the estimated memory exceeds
        the budget.
    """
    for name, value in (("dt", dt), ("duration", duration)):
        if not (math.isfinite(value) and value > 0):
            msg = f"{name} must be a finite positive number of seconds, got {value}"
            raise BudgetError(msg, path=where)
    ratio = duration / dt
    if not ratio <= MAX_SIMULATION_STEPS:  # also inf and nan
        msg = (
            f"duration / dt = {ratio:.3g} steps; at most {MAX_SIMULATION_STEPS} are supported "
            "(a shorter duration or a larger dt)"
        )
        raise BudgetError(msg, path=where)
    n_steps = max(round(ratio), 1)
    _check_memory(simulation_bytes(n_bodies, n_steps), f"a simulation of {n_steps} steps", where)
    return n_steps


def check_nlp_budget(
    n_bodies: int, n_steps: int, n_muscles: int = 0, *, where: str | None = None
) -> None:
    """Refuse an optimal control problem whose estimated memory exceeds the budget.

    Raises
    ------
    BudgetError
        With the estimate, the budget and how to raise it.
    """
    need = nlp_bytes(n_bodies, n_steps, n_muscles)
    what = f"the problem with N = {n_steps} steps and {n_bodies} bodies"
    _check_memory(need, what, where)


def check_sweep_budget(
    n_tasks: int, total_nodes: int | None, max_tasks: int, *, where: str | None = None
) -> None:
    """Refuse a sweep of more than ``max_tasks`` tasks or more than ``NODES_PER_TASK *
    max_tasks`` nodes in all (``total_nodes``: the sum of N over the tasks, None when
    unknown).

    Raises
    ------
    BudgetError
        With the count, the budget and ``--max-tasks``.
    """
    if n_tasks > max_tasks:
        msg = (
            f"the sweep has {_count(n_tasks)} tasks, over the budget of {max_tasks}; raise it with "
            "--max-tasks"
        )
        raise BudgetError(msg, path=where)
    nodes_budget = NODES_PER_TASK * max_tasks
    if total_nodes is not None and total_nodes > nodes_budget:
        msg = (
            f"the sweep's tasks have {total_nodes} nodes in all, over the budget of "
            f"{nodes_budget} ({NODES_PER_TASK} per task of --max-tasks {max_tasks}); raise it "
            "with --max-tasks"
        )
        raise BudgetError(msg, path=where)
