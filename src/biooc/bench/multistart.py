"""Multi-start of the coarse test problems: the best-known objectives behind the tests'
bounds (``python -m biooc.bench --multistart SEEDS``, results/multistart.json).
"""

from __future__ import annotations

import json
import platform
from pathlib import Path

from rich.console import Console

from biooc.bench import solve_scenario, table
from biooc.results.atomic import write_atomically

# The coarse problems whose best-known objectives the tests use as bounds
# (tests/solve/test_solve.py, tests/integration/test_muscle_oc.py,
# tests/integration/test_throw_shape.py): name -> keyword arguments of solve_scenario.
COARSE_PROBLEMS = {
    "reach": {"name": "reach", "steps": 10},
    "reach_mintime": {"name": "reach_mintime", "steps": 10},
    "finger_grasp": {"name": "finger_grasp", "steps": 8},
    "steering": {"name": "steering", "steps": 10},
    "arm_lift-line": {"name": "arm_lift", "steps": 10, "muscle_path": "line"},
    "weight_lift-line": {"name": "weight_lift", "steps": 10, "muscle_path": "line"},
    "weight_lift-mass_10-line": {
        "name": "weight_lift",
        "variant": "mass_10",
        "steps": 20,
        "muscle_path": "line",
    },
    # the variant, for its solver options (the adaptive barrier update with straight paths)
    "shelf-line": {"name": "shelf", "steps": 10, "variant": "line"},
    "throw-line": {"name": "throw", "steps": 10, "muscle_path": "line"},
    "shotput-line": {"name": "shotput", "steps": 12, "muscle_path": "line"},
    "throw": {"name": "throw", "steps": 15},
    "shotput": {"name": "shotput", "steps": 15},
    "shotput-unbounded": {
        "name": "shotput",
        "steps": 15,
        "overrides": {"problem.max_increment_deg": None},
    },
}


def multistart(problem: str, seeds=range(13), perturbation: float = 0.1, measure=None) -> dict:
    """Best-known objective of one of :data:`COARSE_PROBLEMS` by multi-start.

    The problem is solved from the scenario's own guess (seed 0) and from seeded
    perturbations of it (:func:`biooc.solve.driver.perturb_guess`; a seed gives the same
    guess on every machine), each with its first-order conditions recomputed
    (:func:`biooc.solve.optimality.first_order_optimality`). Size 0.1 explores other local
    optima; a size near round-off (1e-9) instead samples where the unperturbed start can end
    on other machines, whose BLAS kernels change Ipopt's path by round-off. Starts perturbed
    by less than 1e-6 keep the objective scaling of the unperturbed one
    (``obj_scaling_factor`` = 1 / |f(x0)|): an objective that vanishes at the guess (the
    throws' final speed from rest) would otherwise be scaled by 1e8 and more, a different
    path for another reason than round-off.

    Parameters
    ----------
    problem
        A key of :data:`COARSE_PROBLEMS`.
    seeds
        The starts; 0 is the unperturbed guess.
    perturbation
        Size of the perturbations (fraction of the ranges, see ``perturb_guess``).
    measure
        Optional ``measure(motion) -> dict`` whose items are added to each start's row.

    Returns
    -------
    dict
        ``starts``: one row per seed (status, iterations, objective, stationarity,
        complementarity, primal infeasibility, wall time); ``best`` and ``best_seed``: the
        lowest objective of the starts that end in ``Solve_Succeeded``; ``spread``: the lowest
        and highest of those.
    """
    from biooc.solve.optimality import first_order_optimality

    ipopt = None
    if perturbation < 1e-6:
        # the scaling solve_nlp derives from the unperturbed guess, found without iterating
        _, _, guess, _ = solve_scenario(**COARSE_PROBLEMS[problem], ipopt={"max_iter": 0})
        ipopt = {"obj_scaling_factor": guess.result.options["obj_scaling_factor"]}
    rows = []
    for seed in seeds:
        _, _, motion, total = solve_scenario(
            **COARSE_PROBLEMS[problem],
            perturb_seed=seed,
            perturbation=perturbation,
            ipopt=ipopt if seed else None,
        )
        res = motion.result
        kkt = first_order_optimality(motion.transcription, res)
        rows.append(
            {
                "seed": seed,
                "status": res.status,
                "iterations": res.iterations,
                "objective": res.objective,
                "stationarity": kkt.stationarity,
                "complementarity": kkt.complementarity,
                "primal_infeasibility": kkt.primal_infeasibility,
                "total_wall_time_s": total,
                **(measure(motion) if measure else {}),
            }
        )
    ok = [r for r in rows if r["status"] == "Solve_Succeeded"]
    best = min(ok, key=lambda r: r["objective"], default=None)
    objectives = [r["objective"] for r in ok]
    return {
        "problem": problem,
        "seeds": list(seeds),
        "perturbation": perturbation,
        "starts": rows,
        "best": best["objective"] if best else float("nan"),
        "best_seed": best["seed"] if best else None,
        "spread": [min(objectives), max(objectives)] if ok else [],
    }


def multistart_main(
    console: Console, seeds: int, problems: str | None, perturbation: float, out: Path
) -> None:
    names = problems.split(",") if problems else list(COARSE_PROBLEMS)
    unknown = sorted(set(names) - set(COARSE_PROBLEMS))
    if unknown:
        raise SystemExit(f"unknown problems {unknown}; known: {', '.join(COARSE_PROBLEMS)}")
    rows = []
    for name in names:
        console.print(f"multi-start {name} ...")
        r = multistart(name, range(seeds), perturbation)
        starts = [s for s in r["starts"] if s["status"] == "Solve_Succeeded"]
        plain = r["starts"][0]
        rows.append(
            {
                "problem": name,
                "succeeded": f"{len(starts)}/{len(r['starts'])}",
                "best": r["best"],
                "best_seed": r["best_seed"],
                "worst": r["spread"][1] if r["spread"] else float("nan"),
                "seed_0": plain["objective"],
                "seed_0_status": plain["status"],
                "max_stationarity": max((s["stationarity"] for s in starts), default=0.0),
                "detail": r,
            }
        )
    cols = ("problem", "succeeded", "best", "best_seed", "worst", "seed_0", "seed_0_status",
            "max_stationarity")  # fmt: skip
    title = f"multi-start, seeds 0-{seeds - 1}, perturbation {perturbation:g}"
    console.print(table(title, rows, cols))
    from biooc import __version__

    meta = {
        "biooc": __version__,
        "python": platform.python_version(),
        "seeds": seeds,
        "perturbation": perturbation,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = json.dumps({"machine": meta, "problems": rows}, indent=2)
    write_atomically(out, lambda tmp: tmp.write_text(payload))
    console.print(f"wrote {out}")
