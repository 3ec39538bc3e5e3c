"""The forward integrators, by name: the one definition the simulation, the scenario schema,
the thesis examples and the CLI share. Imports nothing (the CLI and the schema stay fast)."""

from __future__ import annotations

from enum import Enum


class Integrator(str, Enum):
    """A forward integrator: the variational one, Maas (2014) 4.1 (Newton on the reduced
    discrete Euler-Lagrange equations (4.14)), or a minimal-coordinate baseline: classical
    RK4 (fixed step), scipy's adaptive DOP853 or Radau (the thesis' ode8 and ode14x)."""

    VARIATIONAL = "variational"
    RK4 = "rk4"
    DOP853 = "dop853"
    RADAU = "radau"


INTEGRATORS: tuple[str, ...] = tuple(i.value for i in Integrator)
"""The integrator names, variational first: the choices of a scenario's ``integrator``."""

MINIMAL_INTEGRATORS: tuple[str, ...] = INTEGRATORS[1:]
"""The minimal-coordinate baselines."""
