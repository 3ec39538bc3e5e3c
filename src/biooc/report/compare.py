"""Comparison of results of the same scenario (``biooc compare`` writes one per criterion):
overlay figures of joint angles, torques, the end effector path (with the logarithmic spiral
of the finger, Maas (2014) Fig. 8.2), energies and muscle activations, one colour per
criterion; and the table of every criterion evaluated on every result from the compare CSV.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from biooc.report.data import ResultData, dof_labels, end_effector, log_spiral_curve, targets
from biooc.report.figures import _axis_name, _grid, _margins, _step, colour, trajectory_plane

LINESTYLES = ("-", "--", ":", "-.")


def label(data: ResultData) -> str:
    """The legend label of a result: its criterion, else its file name."""
    return data.criterion or data.path.stem


def overlay_angles(group: list[ResultData]) -> Figure:
    joints = group[0].joints
    fig, axes = _grid(len(joints))
    for ax, j in zip(axes, joints, strict=True):
        for c, data in enumerate(group):
            a = np.degrees(data.angles[j.name])
            for i, dof in enumerate(dof_labels(data, j)):
                ax.plot(
                    data.time,
                    a[:, i],
                    LINESTYLES[i % 4],
                    color=colour(c),
                    label=f"{label(data)}: {dof}",
                )
        ax.set_title(j.name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("angle (deg)")
    axes[0].legend(fontsize="x-small", loc="upper right")
    fig.suptitle("Joint angles, one colour per criterion (line style: coordinate)")
    return fig


def overlay_torques(group: list[ResultData]) -> Figure | None:
    joints = [j for j in group[0].joints if all(j.name in d.torques for d in group)]
    if not joints:
        return None
    fig, axes = _grid(len(joints))
    for ax, j in zip(axes, joints, strict=True):
        for c, data in enumerate(group):
            tau = data.torques[j.name]
            for i in range(tau.shape[1]):
                _step(
                    ax,
                    data,
                    tau[:, i],
                    color=colour(c),
                    ls=LINESTYLES[i % 4],
                    label=f"{label(data)}: {i + 1}",
                )
        ax.set_title(j.name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("torque (N m)")
    axes[0].legend(fontsize="x-small", loc="upper right")
    fig.suptitle("Joint torques, one colour per criterion")
    return fig


def overlay_trajectory(group: list[ResultData]) -> Figure:
    first_label, first = end_effector(group[0])
    e_a, e_b = trajectory_plane(group[0], first)
    fig = Figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot()
    _margins(fig)
    spiral = group[0].problem.get("log_spiral")
    for c, data in enumerate(group):
        _, path = end_effector(data)
        ax.plot(path @ e_a, path @ e_b, "o-", ms=3, color=colour(c), label=label(data))
        if spiral:
            curve = log_spiral_curve(path, spiral["center"], spiral["normal"])
            ax.plot(curve @ e_a, curve @ e_b, ":", color=colour(c), lw=1)
    for name, x in targets(group[0]):
        ax.plot(x @ e_a, x @ e_b, "kx", ms=9, mew=2)
        ax.annotate(name, (x @ e_a, x @ e_b), fontsize="small")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(_axis_name(e_a))
    ax.set_ylabel(_axis_name(e_b))
    extra = " (dotted: logarithmic spiral through its ends)" if spiral else ""
    ax.set_title(f"Path of the {first_label}{extra}", fontsize="medium")
    ax.legend(fontsize="small", loc="upper right")
    return fig


def overlay_energy(group: list[ResultData]) -> Figure:
    fig = Figure(figsize=(10.0, 3.6))
    axes = fig.subplots(1, 2)
    _margins(fig, 1, 2)
    for k, key in enumerate(("kinetic", "total")):
        for c, data in enumerate(group):
            axes[k].plot(data.time, data.energy[key], color=colour(c), label=label(data))
        axes[k].set_xlabel("time (s)")
        axes[k].set_ylabel(f"{key} energy (J)")
    axes[0].legend(fontsize="small", loc="upper right")
    fig.suptitle("Kinetic and total energy, one colour per criterion")
    return fig


def overlay_activations(group: list[ResultData]) -> Figure | None:
    names = [n for n in group[0].muscles if all(n in d.muscles for d in group)]
    if not names:
        return None
    fig, axes = _grid(len(names), width=3.6, height=2.8, ncols_max=4)
    for ax, name in zip(axes, names, strict=True):
        for c, data in enumerate(group):
            _step(ax, data, data.muscles[name].activation, color=colour(c), label=label(data))
        ax.set_title(name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("activation (1)")
        ax.set_ylim(-0.02, 1.02)
    axes[0].legend(fontsize="x-small", loc="upper right")
    fig.suptitle("Muscle activations, one colour per criterion")
    return fig


OVERLAYS = (
    ("angles", "Joint angles of every criterion.", overlay_angles),
    ("torques", "Joint torques of every criterion.", overlay_torques),
    ("trajectory", "End effector paths (thesis Fig. 8.2 for the finger).", overlay_trajectory),
    ("energy", "Kinetic and total energy.", overlay_energy),
    ("activations", "Muscle activations of every criterion.", overlay_activations),
)


def write_overlays(group: list[ResultData], directory: Path) -> list[tuple[str, str]]:
    """Draw the overlays that apply into ``directory``; returns (stem, caption) in order."""
    from biooc.report.figures import write_overlay_figures

    return write_overlay_figures(group, directory, OVERLAYS)


def cross_table(group: list[ResultData]) -> tuple[list[str], list[list]] | None:
    """Every criterion evaluated on every result, from ``*-compare.csv`` files beside the
    results (``biooc compare`` writes one): (header, rows), or None when there is none."""
    files = {d.path.resolve().name for d in group}
    rows, columns = [], []
    for directory in sorted({d.path.resolve().parent for d in group}):
        for path in sorted(directory.glob("*-compare.csv")):
            try:
                with path.open(newline="") as fh:
                    for row in csv.DictReader(fh):
                        if Path(row.get("file", "")).name not in files:
                            continue
                        values = {
                            k.removeprefix("value:"): v
                            for k, v in row.items()
                            if k and (k.startswith("value:") or k == "log_spiral_rms_m")
                        }
                        columns += [k for k in values if k not in columns]
                        rows.append((row.get("criterion", ""), values))
            except (OSError, csv.Error, UnicodeDecodeError):
                continue  # a broken side file does not stop the report
    if not rows:
        return None
    return ["optimised for", *columns], [[c, *(v.get(k, "") for k in columns)] for c, v in rows]
