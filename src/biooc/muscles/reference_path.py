"""Optimisation-based reference muscle path, Maas (2014) eq. (6.25): the shortest polyline
between two points outside cylinders and spheres, by Ipopt. Used to validate the
semi-analytical paths of :mod:`biooc.muscles.wrap` and :mod:`biooc.muscles.elbow_path`.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from biooc import interrupts
from biooc.muscles.wrap import Cylinder, Sphere, WrapResult, _vec3


def _element_fractions(n_nodes: int) -> np.ndarray:
    """Element lengths as fractions of the path length: cosine spacing, fine at both ends so
    the first and last elements resolve the end tangents, coarse in the middle."""
    t = (1 - np.cos(np.pi * np.arange(n_nodes + 2) / (n_nodes + 1))) / 2
    return np.diff(t)


def _obstacle_params(obstacles) -> tuple[tuple[str, ...], np.ndarray]:
    kinds, values = [], []
    for k, ob in enumerate(obstacles):
        if isinstance(ob, Cylinder):
            a = _vec3(ob.axis, f"obstacles[{k}].axis")
            kinds.append("cylinder")
            values += [_vec3(ob.center, f"obstacles[{k}].center"), a / np.linalg.norm(a)]
            values.append([float(ob.radius), float(ob.half_length)])
        elif isinstance(ob, Sphere):
            kinds.append("sphere")
            values += [_vec3(ob.center, f"obstacles[{k}].center"), [float(ob.radius)]]
        else:
            msg = f"obstacles[{k}] must be a Cylinder or a Sphere, got {type(ob).__name__}"
            raise TypeError(msg)
    return tuple(kinds), np.concatenate([np.ravel(v) for v in values])


def _closest_axis_point(x, c, a, half_length):
    """Table 6.1: the axis point nearest to x with the axis parameter clamped to the body."""
    lam = ca.fmin(ca.fmax(ca.dot(x - c, a), -half_length), half_length)
    return c + lam * a


@lru_cache(maxsize=16)
def _reference_solver(n_nodes: int, kinds: tuple[str, ...]):
    """One Ipopt solver per (n_nodes, obstacle kinds); end points and obstacle data are
    parameters, so a single build serves every configuration."""
    X = ca.SX.sym("nodes", 3, n_nodes)
    p1, p2 = ca.SX.sym("p1", 3), ca.SX.sym("p2", 3)
    par = [p1, p2]
    P = ca.horzcat(p1, X, p2)
    w = _element_fractions(n_nodes)
    d0 = p2 - p1
    # Discrete path energy sum(le_i^2 / w_i): minimal for the shortest path with element
    # lengths le_i = w_i l, smooth and with a regular Hessian, unlike sum(le_i).
    f = 0
    for i in range(n_nodes + 1):
        e = P[:, i + 1] - P[:, i]
        f += ca.dot(e, e) / w[i]
    f = f / ca.dot(d0, d0)
    g = []
    for kind in kinds:
        if kind == "cylinder":
            c, a, rl = ca.SX.sym("c", 3), ca.SX.sym("a", 3), ca.SX.sym("rl", 2)
            par += [c, a, rl]
            r = rl[0]
            for i in range(n_nodes):
                q = X[:, i] - _closest_axis_point(X[:, i], c, a, rl[1])
                g.append(ca.dot(q, q) / r**2 - 1)
        else:
            c, r = ca.SX.sym("c", 3), ca.SX.sym("r")
            par += [c, r]
            for i in range(n_nodes):
                q = X[:, i] - c
                g.append(ca.dot(q, q) / r**2 - 1)
    nlp = {"x": ca.vec(X), "p": ca.vertcat(*par), "f": f, "g": ca.vertcat(*g)}
    opts = {
        "print_time": False,
        "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 500, "mu_init": 1e-5},
    }
    return ca.nlpsol("reference_path", "ipopt", nlp, opts)


def _initial_nodes(p1, p2, obstacles, n_nodes: int) -> np.ndarray:
    """The straight line, its nodes inside an obstacle pushed out (to 1.001 r) radially, away
    from the line's closest approach to the axis or centre so all go round the same side."""
    t = np.cumsum(_element_fractions(n_nodes))[:-1]
    nodes = p1 + t[:, None] * (p2 - p1)
    u = (p2 - p1) / np.linalg.norm(p2 - p1)
    for ob in obstacles:
        r = 1.001 * float(ob.radius)
        if isinstance(ob, Cylinder):
            c, a = _vec3(ob.center, "center"), _vec3(ob.axis, "axis")
            a = a / np.linalg.norm(a)
            lam = np.clip((nodes - c) @ a, -ob.half_length, ob.half_length)
            base = c + lam[:, None] * a
            fallback = np.cross(a, u) if np.linalg.norm(np.cross(a, u)) > 1e-9 else _perp(a)
        else:
            a = None
            base = np.broadcast_to(_vec3(ob.center, "center"), nodes.shape)
            fallback = _perp(u)
        q = nodes - base
        dist = np.linalg.norm(q, axis=1)
        inside = dist < r
        q = q - np.outer(q @ u, u)
        if a is not None:
            q = q - np.outer(q @ a, a) * (np.abs(lam) < ob.half_length)[:, None]
        q[np.linalg.norm(q, axis=1) < 1e-9 * r] = fallback
        q = q / np.linalg.norm(q, axis=1)[:, None]
        nodes[inside] = base[inside] + r * q[inside]
    return nodes


def _perp(u: np.ndarray) -> np.ndarray:
    v = np.cross(u, np.eye(3)[np.argmin(np.abs(u))])
    return v / np.linalg.norm(v)


def reference_path(p1, p2, obstacles, n_nodes: int = 30) -> WrapResult:
    """Shortest polyline from p1 to p2 outside the obstacles by Ipopt, Maas (2014) (6.25).

    Parameters
    ----------
    p1, p2 : array_like, shape (3,)
        End points (m).
    obstacles : sequence of Cylinder and Sphere
        Bodies the nodes must stay out of: distance from each cylinder's clamped axis segment
        (Table 6.1) at least its radius, distance from each sphere's centre at least its
        radius.
    n_nodes : int
        Number of free nodes; the polyline has ``n_nodes + 1`` elements.

    Returns
    -------
    WrapResult
        Case ``"optimised"``: polyline length, the directions of the first and last element,
        the nodes, and whether Ipopt converged (non-convergence is a result, not an error).

    Notes
    -----
    Instead of ``sum(le_i)`` with bounds ``lemin < le_i < lemax`` the objective is the
    discrete path energy ``sum(le_i^2 / w_i)`` with cosine-spaced weights ``w_i``: its
    minimiser is the shortest path with element lengths ``le_i = w_i l``, which fixes the
    node distribution the bounds of (6.25) only constrain, removes the zero-curvature
    directions of the length along the path and makes the end elements short. Exact
    derivatives; the solver is built once per ``(n_nodes, obstacle kinds)`` and reused. Nodes
    on the surface cut the cylinders between them, so the length converges from below at
    second order in the element angle.
    """
    p1, p2 = _vec3(p1, "p1"), _vec3(p2, "p2")
    if not np.linalg.norm(p2 - p1) > 0:
        zero = np.zeros(3)
        return WrapResult(0.0, zero, zero, "optimised", nodes=np.vstack([p1, p2]))
    kinds, data = _obstacle_params(obstacles)
    solver = _reference_solver(int(n_nodes), kinds)
    x0 = _initial_nodes(p1, p2, obstacles, n_nodes)
    with interrupts.deferred():  # Ctrl-C raised inside Ipopt would print casadi's warning
        sol = solver(x0=x0.ravel(), p=np.concatenate([p1, p2, data]), lbg=0.0, ubg=np.inf)
    nodes = np.vstack([p1, np.asarray(sol["x"]).reshape(n_nodes, 3), p2])
    seg = np.diff(nodes, axis=0)
    le = np.linalg.norm(seg, axis=1)
    return WrapResult(
        float(le.sum()),
        seg[0] / le[0],
        -seg[-1] / le[-1],
        "optimised",
        nodes=nodes,
        converged=bool(solver.stats()["success"]),
    )
