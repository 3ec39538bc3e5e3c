"""Assertions on optima of non-convex NLPs that hold on every machine (house style, Tests):
the first-order conditions recomputed independently of Ipopt, and the objective bounded by a
best-known value plus a stated margin instead of compared with one run's local optimum."""

from __future__ import annotations

from biooc.solve.optimality import first_order_optimality

# Ipopt's defaults for a "Solved_To_Acceptable_Level" stop
ACCEPTABLE_TOL = 1e-6
ACCEPTABLE_CONSTR_VIOL_TOL = 1e-2


def assert_first_order_conditions(motion, label: str) -> None:
    """Stationarity, feasibility and complementarity, recomputed from the exact derivatives
    at Ipopt's answer (:func:`biooc.solve.optimality.first_order_optimality`), hold to the
    tolerances Ipopt stopped at: ``tol`` (``constr_viol_tol`` for feasibility), or the
    acceptable ones after a ``Solved_To_Acceptable_Level`` stop."""
    res = motion.result
    opts = res.options
    tol, feasibility_tol = opts["tol"], opts["constr_viol_tol"]
    if res.status == "Solved_To_Acceptable_Level":
        tol = opts.get("acceptable_tol", ACCEPTABLE_TOL)
        feasibility_tol = opts.get("acceptable_constr_viol_tol", ACCEPTABLE_CONSTR_VIOL_TOL)
    kkt = first_order_optimality(motion.transcription, res)
    assert kkt.holds(tol, feasibility_tol=feasibility_tol), (label, res.status, kkt)


def assert_no_worse_than_best_known(objective: float, best: float, margin: float, label: str):
    """A minimum ``objective`` is at most ``best + margin * |best|``."""
    bound = best + margin * abs(best)
    assert objective <= bound, (
        f"{label}: objective {objective!r} above the best known {best!r} + {margin:.0%} "
        f"({bound!r}): a worse local optimum than the margin admits (see where the best "
        "known comes from)"
    )
