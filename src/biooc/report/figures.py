"""Figures of one result (matplotlib, written as PNG and SVG), in the style of the thesis:
joint angles and torques, muscle forces, activations, f_l and f_v (Maas (2014) Fig. 9.13),
energies, joint constraint forces and torques (Fig. 9.23), the momentum balance residual per
step (Fig. 9.3), the end effector path with the logarithmic spiral (Fig. 8.2), muscle force
directions on the unit sphere (Fig. 9.10) and a snapshot strip of the motion (Table 8.2,
Fig. 9.14).

Figures are built on :class:`matplotlib.figure.Figure` directly (the Agg canvas, no pyplot
state), so nothing accumulates between figures and no display is needed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from biooc.report.data import (
    ResultData,
    circle_points,
    dof_labels,
    end_effector,
    log_spiral_curve,
    muscle_endpoints,
    plane_basis,
    targets,
)
from biooc.report.geometry import body_outline

PALETTE = [
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
    "#393b79",
    "#ad494a",
    "#637939",
    "#8c6d31",
    "#843c39",
    "#7b4173",
]
XYZ = ("x", "y", "z")
DPI = 90


def colour(i: int) -> str:
    """The i-th colour of the report's palette (muscles, criteria, joints)."""
    return PALETTE[i % len(PALETTE)]


def muscle_colours(data: ResultData) -> dict[str, str]:
    """One colour per muscle, by its position in the model, the same on every figure."""
    names = [m["name"] for m in data.resolved.get("model", {}).get("muscles") or []]
    names += [n for n in data.muscles if n not in names]
    return {n: colour(i) for i, n in enumerate(names)}


def _margins(
    fig: Figure,
    nrows: int = 1,
    ncols: int = 1,
    *,
    left: float = 0.8,
    right: float = 0.25,
    bottom: float = 0.55,
    top: float = 0.65,
    wgap: float = 0.85,
    hgap: float = 0.85,
) -> None:
    """Place the axes with fixed margins in inches (a constrained layout would double the
    cost of every figure)."""
    W, H = fig.get_size_inches()
    w = (W - left - right - (ncols - 1) * wgap) / ncols
    h = (H - bottom - top - (nrows - 1) * hgap) / nrows
    fig.subplots_adjust(
        left=left / W,
        right=1 - right / W,
        bottom=bottom / H,
        top=1 - top / H,
        wspace=wgap / w,
        hspace=hgap / h,
    )


def _grid(n: int, width: float = 4.2, height: float = 3.0, ncols_max: int = 3):
    ncols = min(n, ncols_max)
    nrows = -(-n // ncols)
    fig = Figure(figsize=(width * ncols, height * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    _margins(fig, nrows, ncols)
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def _step(ax, data: ResultData, values: np.ndarray, **kw) -> None:
    """Plot per-interval values as a piecewise constant curve over the nodes."""
    ax.stairs(values, data.time[: len(values) + 1], baseline=None, **kw)


def fig_joint_angles(data: ResultData) -> Figure:
    fig, axes = _grid(len(data.joints))
    for ax, j in zip(axes, data.joints, strict=True):
        a = np.degrees(data.angles[j.name])
        for i, label in enumerate(dof_labels(data, j)):
            ax.plot(data.time, a[:, i], color=colour(i), label=label)
        ax.set_title(f"{j.name} ({j.type})")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("angle (deg)")
        ax.legend(fontsize="small", loc="upper right")
    fig.suptitle("Joint angles")
    return fig


def _torque_labels(data: ResultData, j: dict, n: int) -> tuple[list[str], str]:
    if j.type == "free":
        return ["Fx (N)", "Fy (N)", "Fz (N)", "Tx (N m)", "Ty (N m)", "Tz (N m)"][:n], "N, N m"
    return dof_labels(data, j)[:n] + [f"{j.name} {i}" for i in range(3, n)], "N m"


def fig_joint_torques(data: ResultData) -> Figure | None:
    joints = [j for j in data.joints if j.name in data.torques]
    if not joints:
        return None
    fig, axes = _grid(len(joints))
    for ax, j in zip(axes, joints, strict=True):
        tau = data.torques[j.name]
        labels, unit = _torque_labels(data, j, tau.shape[1])
        for i, label in enumerate(labels):
            _step(ax, data, tau[:, i], color=colour(i), label=label)
        ax.set_title(j.name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"torque ({unit})")
        ax.legend(fontsize="small", loc="upper right")
    fig.suptitle("Joint torques (piecewise constant per step)")
    return fig


def fig_muscles(data: ResultData) -> Figure | None:
    if not data.muscles:
        return None
    colours = muscle_colours(data)
    fig, axes = _grid(4, width=5.0, height=3.2, ncols_max=2)
    panels = (
        ("force", "force (N)"),
        ("activation", "activation (1)"),
        ("fl", "f_l (1)"),
        ("fv", "f_v (1)"),
    )
    for ax, (key, ylabel) in zip(axes, panels, strict=True):
        for name, m in data.muscles.items():
            _step(ax, data, getattr(m, key), color=colours[name], label=name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
    axes[1].set_ylim(-0.02, 1.02)
    axes[0].legend(fontsize="small", ncols=2, loc="upper right")
    fig.suptitle("Muscles: forces, activations, force-length and force-velocity factors")
    return fig


def fig_excitations(data: ResultData) -> Figure | None:
    """Excitations (the controls, piecewise constant) and the activations they drive (states
    at the nodes), one panel per muscle; None without activation dynamics."""
    names = [n for n, m in data.muscles.items() if m.has_activation_dynamics]
    if not names:
        return None
    fig, axes = _grid(len(names), width=4.0, height=2.8)
    for ax, name in zip(axes, names, strict=True):
        m = data.muscles[name]
        _step(ax, data, m.excitation, color=colour(0), label="excitation e")
        ax.plot(data.time, m.activation_node, color=colour(1), marker=".", label="activation a")
        ax.set_title(name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("e, a (1)")
        ax.set_ylim(-0.02, 1.02)
    axes[0].legend(fontsize="small", loc="upper right")
    fig.suptitle("Activation dynamics: excitations (controls) and activations (states)")
    return fig


def fig_energy(data: ResultData) -> Figure:
    fig = Figure(figsize=(6.4, 3.6))
    ax = fig.add_subplot()
    _margins(fig)
    for i, key in enumerate(("kinetic", "potential", "total")):
        ax.plot(data.time, data.energy[key], color=colour(i), label=key)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("energy (J)")
    ax.legend(loc="upper right")
    ax.set_title("Kinetic, potential and total energy")
    return fig


def fig_reactions(data: ResultData) -> Figure | None:
    joints = [j for j in data.joints if j.name in data.reaction_force]
    if not joints:
        return None
    n = len(joints)
    fig = Figure(figsize=(4.2 * n, 5.6))
    axes = fig.subplots(2, n, squeeze=False)
    _margins(fig, 2, n)
    for c, j in enumerate(joints):
        for r, (values, unit, what) in enumerate(
            (
                (data.reaction_force[j.name], "N", "force"),
                (data.reaction_torque[j.name], "N m", "torque"),
            )
        ):
            ax = axes[r, c]
            for i in range(3):
                ax.plot(data.time, values[:, i], color=colour(i), label=XYZ[i])
            ax.plot(data.time, np.linalg.norm(values, axis=1), "k--", label="|.|")
            ax.set_title(f"{j.name}: constraint {what}")
            ax.set_xlabel("time (s)")
            ax.set_ylabel(f"{what} ({unit})")
            ax.legend(fontsize="small", loc="upper right")
    fig.suptitle("Joint constraint forces and torques (parent on child, global frame)")
    return fig


def fig_momentum_residual(data: ResultData) -> Figure:
    fig = Figure(figsize=(6.4, 3.6))
    ax = fig.add_subplot()
    _margins(fig)
    res = data.momentum_residual
    steps = np.arange(1, len(res) + 1)
    tiny = np.finfo(float).tiny
    for i in range(3):
        ax.semilogy(steps, np.abs(res[:, i]) + tiny, ".", color=colour(i), label=f"|{XYZ[i]}|")
    ax.semilogy(steps, np.linalg.norm(res, axis=1) + tiny, "k-", lw=1, label="norm")
    ax.set_xlabel("step n")
    ax.set_ylabel("momentum residual (kg m^2/s)")
    ax.set_title("Discrete momentum balance residual per step")
    ax.legend(fontsize="small", loc="upper right")
    return fig


def trajectory_plane(data: ResultData, path: np.ndarray):
    """Basis (e_a, e_b) of the plane the end effector path is drawn in: the log spiral's
    plane when the scenario has one, else the path's two principal directions."""
    spiral = data.problem.get("log_spiral")
    if spiral:
        e_a, e_b, _ = plane_basis(spiral["normal"])
        return e_a, e_b
    centred = path - path.mean(axis=0)
    if np.allclose(centred, 0):
        return np.eye(3)[0], np.eye(3)[1]
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    e_a = vt[0]
    e_b = vt[1] if len(vt) > 1 else np.cross([0, 0, 1.0], e_a)
    return e_a, e_b


def _axis_name(e: np.ndarray) -> str:
    k = int(np.argmax(np.abs(e)))
    if abs(e[k]) > 0.999:
        return f"{'-' if e[k] < 0 else ''}{XYZ[k]} (m)"
    return "(" + ", ".join(f"{v:.2f}" for v in e) + ") (m)"


def fig_trajectory(data: ResultData) -> Figure:
    label, path = end_effector(data)
    e_a, e_b = trajectory_plane(data, path)
    fig = Figure(figsize=(5.4, 4.6))
    ax = fig.add_subplot()
    _margins(fig)
    ax.plot(path @ e_a, path @ e_b, "o-", color=colour(0), ms=3, label=label)
    ax.plot(path[0] @ e_a, path[0] @ e_b, "s", color="k", label="start")
    spiral = data.problem.get("log_spiral")
    if spiral:
        curve = log_spiral_curve(path, spiral["center"], spiral["normal"])
        ax.plot(curve @ e_a, curve @ e_b, "--", color=colour(1), label="logarithmic spiral")
    circle = circle_points(data)
    if circle is not None:
        ax.plot(circle @ e_a, circle @ e_b, ":", color="0.4", label="circle constraint")
    for i, (name, x) in enumerate(targets(data)):
        ax.plot(x @ e_a, x @ e_b, "x", ms=9, mew=2, color=colour(2 + i), label=name)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(_axis_name(e_a))
    ax.set_ylabel(_axis_name(e_b))
    ax.set_title(f"Path of the {label}")
    ax.legend(fontsize="small", loc="upper right")
    return fig


def fig_muscle_directions(data: ResultData) -> Figure | None:
    if not data.muscles:
        return None
    colours = muscle_colours(data)
    fig = Figure(figsize=(9.6, 4.6))
    fig.subplots_adjust(left=0.0, right=0.86, bottom=0.02, top=0.88, wspace=0.05)
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
    for k, (key, title) in enumerate(
        (("direction_origin", "at the origin"), ("direction_insertion", "at the insertion"))
    ):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.plot_wireframe(
            np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v), color="0.85", lw=0.5
        )
        for name, m in data.muscles.items():
            d = getattr(m, key)
            ax.plot(d[:, 0], d[:, 1], d[:, 2], "-", color=colours[name], lw=1.5, label=name)
            ax.scatter(*d[-1], color=colours[name], s=12)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x (1)")
        ax.set_ylabel("y (1)")
        ax.set_zlabel("z (1)")
        ax.set_title(f"force directions {title}")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.suptitle("Muscle force directions on the unit sphere (dot: end of the motion)")
    return fig


def snapshot_nodes(n_nodes: int, count: int = 6) -> np.ndarray:
    """Indices of the nodes the snapshot strip shows (first and last included)."""
    return np.unique(np.linspace(0, n_nodes - 1, min(count, n_nodes)).round().astype(int))


def fig_snapshots(data: ResultData) -> Figure:
    nodes = snapshot_nodes(data.n_nodes)
    outlines = {b: body_outline(data, b) for b in data.bodies}
    muscles = muscle_endpoints(data)
    colours = muscle_colours(data)
    _, path = end_effector(data)
    every = np.concatenate(
        [seg.reshape(-1, 3) for segs in outlines.values() for seg in segs] + [path]
    )
    lo, hi = every.min(axis=0), every.max(axis=0)
    centre, half = (lo + hi) / 2, max((hi - lo).max() / 2, 1e-3)
    fig = Figure(figsize=(2.6 * len(nodes), 3.0))
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.86, wspace=0.0)
    circle = circle_points(data)
    for k, n in enumerate(nodes):
        ax = fig.add_subplot(1, len(nodes), k + 1, projection="3d")
        for segs in outlines.values():
            for seg in segs:
                ax.plot(seg[n, :, 0], seg[n, :, 1], seg[n, :, 2], color="0.25", lw=0.8)
        for name, (xo, xi) in muscles.items():
            ax.plot(*np.stack([xo[n], xi[n]]).T, color=colours[name], lw=1.2)
        ax.plot(*path[: n + 1].T, color=colour(0), lw=1)
        if circle is not None:
            ax.plot(*circle.T, ":", color="0.5", lw=0.8)
        for _, x in targets(data):
            ax.scatter(*x, marker="x", color=colour(2), s=20)
        for i, c in enumerate(centre):
            getattr(ax, f"set_{XYZ[i]}lim")(c - half, c + half)
        ax.set_box_aspect((1, 1, 1), zoom=1.6)
        ax.set_proj_type("ortho")
        ax.set_axis_off()
        ax.set_title(f"t = {data.time[n]:.3g} s", fontsize="small")
    fig.suptitle(f"{data.name}: snapshots")
    return fig


@dataclass(frozen=True)
class FigureSpec:
    """A figure of the result page: file stem, caption and the function that draws it
    (returning None when the result has nothing to show, e.g. no muscles)."""

    stem: str
    caption: str
    draw: Callable[[ResultData], Figure | None]


FIGURES = (
    FigureSpec(
        "angles", "Joint angles (minimal coordinates from the directors).", fig_joint_angles
    ),
    FigureSpec("torques", "Joint torques of the actuated joints.", fig_joint_torques),
    FigureSpec(
        "muscles", "Muscle forces, activations, f_l and f_v (thesis Fig. 9.13).", fig_muscles
    ),
    FigureSpec(
        "excitations",
        "Excitations (piecewise constant controls) and the activations they drive (states at "
        "the nodes, first-order dynamics).",
        fig_excitations,
    ),
    FigureSpec("energy", "Kinetic, potential and total energy.", fig_energy),
    FigureSpec(
        "reactions", "Joint constraint forces and torques (thesis Fig. 9.23).", fig_reactions
    ),
    FigureSpec(
        "momentum_residual",
        "Momentum balance residual per step (thesis Fig. 9.3).",
        fig_momentum_residual,
    ),
    FigureSpec(
        "trajectory",
        "End effector path; the logarithmic spiral for finger results (thesis Fig. 8.2).",
        fig_trajectory,
    ),
    FigureSpec(
        "muscle_directions",
        "Muscle force directions on the unit sphere (thesis Fig. 9.10).",
        fig_muscle_directions,
    ),
    FigureSpec(
        "snapshots", "Snapshot strip of the motion (thesis Table 8.2, Fig. 9.14).", fig_snapshots
    ),
)


def save(fig: Figure, directory: Path, stem: str, formats: tuple[str, ...] = ("png", "svg")):
    """Write ``fig`` as ``directory/stem.<format>`` for every format; returns the paths."""
    out = []
    for fmt in formats:
        path = directory / f"{stem}.{fmt}"
        fig.savefig(path, dpi=DPI, metadata={"Date": None} if fmt == "svg" else None)
        out.append(path)
    return out


def write_overlay_figures(group, directory: Path, overlays) -> list[tuple[str, str]]:
    """Draw each ``(stem, caption, draw)`` of ``overlays`` whose ``draw(group)`` returns a
    figure into ``directory``; returns (stem, caption) in order."""
    out = []
    for stem, caption, draw in overlays:
        fig = draw(group)
        if fig is not None:
            save(fig, directory, stem)
            out.append((stem, caption))
    return out


def write_figures(data: ResultData, directory: Path) -> list[tuple[FigureSpec, str]]:
    """Draw every figure that applies to ``data`` into ``directory`` (PNG and SVG).

    Returns (spec, stem) of the figures written, in page order.
    """
    written = []
    for spec in FIGURES:
        fig = spec.draw(data)
        if fig is None:
            continue
        save(fig, directory, spec.stem)
        written.append((spec, spec.stem))
    return written
