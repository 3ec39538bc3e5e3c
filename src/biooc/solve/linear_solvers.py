"""Whether Ipopt can use a linear solver here, asked before a solve starts.

Ipopt loads HSL (ma27, ma57, ...), Pardiso or SPRAL at run time; when the library is missing
it ends with ``Invalid_Option`` at iteration 0, which a caller could mistake for a result.
:func:`check_linear_solver` solves a one-variable NLP with the solver first (in a child
process, about a second, once per process and solver; never for the built-in MUMPS) and
refuses the scenario when Ipopt cannot use it.
"""

from __future__ import annotations

import subprocess
import sys
from functools import cache

from biooc.errors import ScenarioError

ALWAYS_AVAILABLE = ("mumps",)
"""Built into the Ipopt that CasADi ships."""

PROBE_TIMEOUT_S = 60.0


_PROBE = """
import sys
import casadi as ca
x = ca.SX.sym("x")
opts = {"ipopt.linear_solver": sys.argv[1], "ipopt.print_level": 0, "ipopt.sb": "yes",
        "print_time": False, "error_on_fail": False}
solver = ca.nlpsol("probe", "ipopt", {"x": x, "f": (x - 1) ** 2}, opts)
solver(x0=0)
sys.exit(0 if solver.stats().get("success") else 3)
"""


@cache
def linear_solver_available(name: str) -> bool:
    """Whether Ipopt solves a trivial NLP with linear solver ``name``.

    Asked in a child process: a solver library that loads but does not fit (ma97 here) can
    crash the process that loads it, and Ipopt prints the load error on the C-level stdout.
    """
    if name in ALWAYS_AVAILABLE:
        return True
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE, name],
            stdin=subprocess.DEVNULL,
            capture_output=True,
            timeout=PROBE_TIMEOUT_S,
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return proc.returncode == 0


def check_linear_solver(name: str, *, where: str | None = None) -> None:
    """Refuse a linear solver this Ipopt cannot use, before any file is touched.

    Raises
    ------
    ScenarioError
        Naming the solver, ``where`` (the scenario file and field) and the fix.
    """
    if not linear_solver_available(name):
        msg = (
            f"linear solver {name!r} is not available in this Ipopt (its library cannot be "
            f"loaded); use {ALWAYS_AVAILABLE[0]!r}, which is built in"
        )
        raise ScenarioError(msg, path=where)
