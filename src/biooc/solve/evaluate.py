"""Evaluate criteria and path metrics on a solved motion (for ``biooc compare``)."""

from __future__ import annotations

import numpy as np

from biooc.solve.driver import OptimalMotion, trajectory_vector
from biooc.transcription.dmocc import evaluate, transcribe
from biooc.transcription.guess import interior_multipliers
from biooc.transcription.problem import Criterion


def criteria_values(motion: OptimalMotion, criteria: list[Criterion]) -> dict[str, float]:
    """Each criterion's value on the motion's trajectory (its own problem, other objective)."""
    from dataclasses import replace

    problem = replace(motion.problem, criteria=list(criteria))
    tr = transcribe(problem, nodes=motion.transcription.nodes)  # the same model's node functions
    traj, lay = motion.trajectory, tr.layout
    lam = None
    if lay.has_multipliers:
        lam = interior_multipliers(problem, traj.q, motion.controls, traj.dt)
    x = trajectory_vector(lay, traj, motion.controls, lam=lam)
    out = evaluate(tr, x)
    return {c.name: float(out[f"term:{c.name}"]) for c in criteria}


def log_spiral_rms(
    path: np.ndarray, center: np.ndarray, normal: np.ndarray, samples: int = 4001
) -> float:
    """RMS distance (m) of a planar path (n, 3) from the logarithmic spiral about ``center``
    (in the plane normal to ``normal``) through the path's first and last points
    (Kamper et al. 2003): r(phi) = r0 exp(b (phi - phi0)), b = ln(r1/r0)/(phi1 - phi0)."""
    n = normal / np.linalg.norm(normal)
    e_a = np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0])
    e_a /= np.linalg.norm(e_a)
    e_b = np.cross(n, e_a)
    rel = path - center
    xy = np.column_stack([rel @ e_a, rel @ e_b])
    r = np.hypot(xy[:, 0], xy[:, 1])
    phi = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    r0, r1, p0, p1 = r[0], r[-1], phi[0], phi[-1]
    if abs(p1 - p0) < 1e-12:
        return float("nan")
    b = np.log(r1 / r0) / (p1 - p0)
    ps = np.linspace(p0, p1, samples)
    rs = r0 * np.exp(b * (ps - p0))
    curve = np.column_stack([rs * np.cos(ps), rs * np.sin(ps)])
    d = np.sqrt(((xy[:, None, :] - curve[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    d = np.hypot(d, rel @ n)  # out-of-plane part counts too
    return float(np.sqrt(np.mean(d**2)))
