"""Surfaces and outlines of the scenario's body shapes (cylinder, cuboid, cone, pyramid) in
each body's director frame, moved along the stored motion for the 3D view and the snapshots.

A body given by mass and inertia (no shape) is drawn as the cuboid of the same mass and
principal moments. Cones and pyramids have their centre of mass a quarter of their height
above the base, as in :mod:`biooc.scenario.shapes`.
"""

from __future__ import annotations

import numpy as np

from biooc.report.data import ResultData

SEGMENTS = 18


def _axis_frame(axis: int) -> np.ndarray:
    """Columns: the two transverse directors then the shape's axis director (1-3)."""
    k = int(axis) - 1
    others = [i for i in range(3) if i != k]
    return np.eye(3)[:, [*others, k]]


def _box(size) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    a, b, c = (np.asarray(size, float) / 2).tolist()
    v = np.array([[x, y, z] for x in (-a, a) for y in (-b, b) for z in (-c, c)])
    faces = [
        (0, 1, 3),
        (0, 3, 2),
        (4, 6, 7),
        (4, 7, 5),
        (0, 4, 5),
        (0, 5, 1),
        (2, 3, 7),
        (2, 7, 6),
        (0, 2, 6),
        (0, 6, 4),
        (1, 5, 7),
        (1, 7, 3),
    ]
    loops = [v[[0, 1, 3, 2, 0]], v[[4, 5, 7, 6, 4]]] + [v[[i, i + 4]] for i in range(4)]
    return v, np.array(faces), loops


def _prism(r_bottom: float, r_top: float, z0: float, z1: float, n: int):
    """A cylinder or cone (r_top 0) about local z from z0 to z1 with n sides."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([np.cos(t), np.sin(t), np.zeros(n)])
    bottom = ring * [r_bottom, r_bottom, 0] + [0, 0, z0]
    top = ring * [r_top, r_top, 0] + [0, 0, z1]
    v = np.vstack([bottom, top, [[0, 0, z0], [0, 0, z1]]])
    cb, ct = 2 * n, 2 * n + 1
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, n + j), (i, n + j, n + i), (cb, j, i), (ct, n + i, n + j)]
    closed = np.r_[np.arange(n), 0]
    loops = [bottom[closed]]
    if r_top > 0:
        loops.append(top[closed])
    loops += [np.stack([bottom[i], top[i]]) for i in range(0, n, max(n // 4, 1))]
    return v, np.array(faces), loops


def _equivalent_box(mass: float, inertia) -> list[float]:
    J1, J2, J3 = (float(x) for x in inertia)
    m = max(float(mass), 1e-12)
    sq = [6 * (J2 + J3 - J1) / m, 6 * (J1 + J3 - J2) / m, 6 * (J1 + J2 - J3) / m]
    return [float(np.sqrt(max(s, 1e-8))) for s in sq]


def local_shape(data: ResultData, body: str):
    """Vertices (nv, 3) m in the body's directors from its centre of mass, triangles
    (nt, 3) and outline polylines of ``body``."""
    shape = data.body_shape(body)
    if shape is None:
        k = data.body_index(body)
        mass, inertia = float(data.mass[k]), np.asarray(data.inertia[k], float)
        return _box(_equivalent_box(mass, inertia))
    kind = shape.get("kind")
    if kind == "cuboid":
        return _box(shape["size"])
    if kind == "cylinder":
        L, r = float(shape["length"]), float(shape["radius"])
        v, f, loops = _prism(r, r, -L / 2, L / 2, SEGMENTS)
    elif kind == "cone":
        L, r = float(shape["length"]), float(shape["radius"])
        v, f, loops = _prism(r, 0.0, -L / 4, 3 * L / 4, SEGMENTS)
    elif kind == "pyramid":
        h, a = float(shape["height"]), float(shape["base"])
        # a square pyramid is a four-sided cone with its corners on the diagonals
        v, f, loops = _prism(a / np.sqrt(2), 0.0, -h / 4, 3 * h / 4, 4)
        c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        v, loops = v @ rot.T, [lp @ rot.T for lp in loops]
    else:
        return _box([0.02, 0.02, 0.02])
    B = _axis_frame(shape.get("axis", 3))
    return v @ B.T, f, [lp @ B.T for lp in loops]


def move(data: ResultData, body: str, local: np.ndarray) -> np.ndarray:
    """Global positions (n_nodes, n_points, 3) m of body-fixed local points (n_points, 3)."""
    phi, R = data.frame(body)
    return phi[:, None, :] + np.einsum("nij,pj->npi", R, local)


def body_mesh(data: ResultData, body: str) -> tuple[np.ndarray, np.ndarray]:
    """Moving vertices (n_nodes, nv, 3) m and triangles (nt, 3) of a body's surface."""
    v, faces, _ = local_shape(data, body)
    return move(data, body, v), faces


def body_outline(data: ResultData, body: str) -> list[np.ndarray]:
    """A body's outline as polylines, each (n_nodes, n_points, 3) m."""
    _, _, loops = local_shape(data, body)
    return [move(data, body, lp) for lp in loops]
