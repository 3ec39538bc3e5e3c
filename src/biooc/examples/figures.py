"""Figures of the muscle examples E1 and E2 (matplotlib, PNG and SVG), in the style of
Maas (2014) Section 6.2 (Figs. 6.5-6.14): the motion, muscle length l_m, contractile length
dl_CC, force F_m and activation A over time; total energy and muscle work; the energy error
Echec (6.14) per step and the relative error Eerr (6.16) with the y axis clipped to
[-1.5, 2] % as in the thesis; for E2 the angular momentum about the shoulder and its error
Lchec (6.18). The overlays compare the integrators of one example (Fig. 6.7).

There is no 3D view of an example: the model is a single mass or a single arm.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from biooc.examples.data import ExampleData
from biooc.report.figures import XYZ, _margins, colour, save, write_overlay_figures

EERR_YLIM = (-1.5, 2.0)  # % (the thesis' axis of Eerr)
MUSCLE_PANELS = (  # (attribute of StoredExampleMuscle, axis label, title)
    ("length", "l_m (m)", "muscle-tendon length"),
    ("cc_length", "dl_CC (m)", "contractile element length"),
    ("force", "F_m (N)", "muscle force"),
    ("activation", "A (1)", "activation"),
)


def _positive(values: np.ndarray) -> np.ndarray:
    """|values| with zeros as NaN, for a log axis (an exact zero has no place on it)."""
    a = np.abs(np.asarray(values, float))
    return np.where(a > 0, a, np.nan)


def _panels(nrows: int, ncols: int, width: float, height: float):
    """A figure of nrows x ncols axes with room for long tick labels (small SI values)."""
    fig = Figure(figsize=(width * ncols, height * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    _margins(fig, nrows, ncols, left=1.0, wgap=1.15)
    return fig, axes


def outside(eerr: np.ndarray, ylim: tuple[float, float] = EERR_YLIM) -> int:
    """How many finite Eerr values (%) fall outside the clipped axis."""
    finite = eerr[np.isfinite(eerr)]
    return int(np.count_nonzero((finite < ylim[0]) | (finite > ylim[1])))


def _eerr_axis(ax, n_out: int, n: int) -> None:
    ax.set_ylim(*EERR_YLIM)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("Eerr (%)")
    note = f"; {n_out} of {n} steps off the axis" if n_out else ""
    ax.set_title(f"relative energy error, axis clipped to [-1.5, 2] %{note}", fontsize="small")


def fig_motion(data: ExampleData) -> Figure:
    fig = Figure(figsize=(6.4, 3.6))
    ax = fig.add_subplot()
    _margins(fig)
    if data.example == "point_mass":
        ax.plot(data.time, data.coordinates[:, 0], color=colour(0), label="q")
        ax.set_ylabel("height q (m)")
        ax.set_title("Height of the mass")
    else:
        for i in range(3):
            ax.plot(data.time, data.coordinates[:, i], color=colour(i), label=f"phi_{XYZ[i]}")
        ax.set_ylabel("centre of mass (m)")
        ax.set_title("Centre of mass of the arm")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize="small", loc="best")
    return fig


def fig_muscle(data: ExampleData) -> Figure:
    fig, axes = _panels(2, 2, 5.0, 3.2)
    for ax, (key, ylabel, title) in zip(axes, MUSCLE_PANELS, strict=True):
        ax.plot(data.time, getattr(data.muscle, key), color=colour(0))
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize="small")
    axes[3].set_ylim(-0.02, 1.02)
    fig.suptitle("Three-component muscle: length, contractile element, force, activation")
    return fig


def fig_energy(data: ExampleData) -> Figure:
    fig, axes = _panels(1, 2, 5.0, 3.6)
    axes[0].plot(data.time, data.energy_total, color=colour(0))
    axes[0].set_ylabel("total energy E (J)")
    axes[0].set_title("total energy", fontsize="small")
    axes[1].plot(data.time, data.work_cumulative, color=colour(1), label="muscle work W")
    axes[1].plot(
        data.time,
        data.energy_total - data.energy_total[0],
        "--",
        color=colour(0),
        label="E - E(0)",
    )
    axes[1].set_ylabel("energy (J)")
    axes[1].set_title("muscle work since t = 0 and energy gained", fontsize="small")
    axes[1].legend(fontsize="small", loc="best")
    for ax in axes:
        ax.set_xlabel("time (s)")
    fig.suptitle("Total energy and muscle work (6.15)")
    return fig


def fig_energy_error(data: ExampleData) -> Figure:
    fig, axes = _panels(1, 2, 5.0, 3.6)
    t = data.time[1:]
    axes[0].plot(t, data.echec, color=colour(0), lw=1, label="Echec")
    if data.max_abs_echec_state is not None:
        axes[0].plot(t, data.echec_state, ":", color=colour(1), lw=1, label="against W as a state")
        axes[0].legend(fontsize="small", loc="best")
    axes[0].set_xlabel("time (s)")
    axes[0].set_ylabel("Echec (J)")
    axes[0].set_title("absolute energy error per step (6.14)", fontsize="small")
    axes[1].plot(t, data.eerr, color=colour(0), lw=1)
    _eerr_axis(axes[1], outside(data.eerr), len(data.eerr))
    fig.suptitle(f"Energy error of the {data.integrator} integrator")
    return fig


def fig_angular_momentum(data: ExampleData) -> Figure | None:
    if data.angular_momentum is None or data.lchec is None:
        return None
    fig, axes = _panels(1, 2, 5.0, 3.6)
    for i in range(3):
        axes[0].plot(data.time, data.angular_momentum[:, i], color=colour(i), label=XYZ[i])
        axes[1].plot(data.time[1:], data.lchec[:, i], color=colour(i), lw=1, label=XYZ[i])
    axes[0].set_ylabel("angular momentum L (kg m^2/s)")
    axes[0].set_title("about the shoulder", fontsize="small")
    axes[1].set_ylabel("Lchec (N m s)")
    axes[1].set_title("angular momentum error per step (6.18)", fontsize="small")
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.legend(fontsize="small", loc="best")
    fig.suptitle("Angular momentum and its balance error")
    return fig


@dataclass(frozen=True)
class ExampleFigure:
    """A figure of an example page: file stem, caption and what draws it (None: n/a)."""

    stem: str
    caption: str
    draw: Callable[[ExampleData], Figure | None]


FIGURES = (
    ExampleFigure(
        "motion", "Motion: the height of the mass (E1), the arm's centre of mass (E2).", fig_motion
    ),
    ExampleFigure(
        "muscle", "Muscle length, CC length, force and activation over time.", fig_muscle
    ),
    ExampleFigure("energy", "Total energy and the muscle work (6.15).", fig_energy),
    ExampleFigure(
        "energy_error",
        "Absolute energy error Echec per step (6.14) and relative error Eerr (6.16), the Eerr "
        "axis clipped to [-1.5, 2] % as in the thesis.",
        fig_energy_error,
    ),
    ExampleFigure(
        "angular_momentum",
        "Angular momentum about the shoulder and its error Lchec per step (6.18).",
        fig_angular_momentum,
    ),
)


def write_figures(data: ExampleData, directory: Path) -> list[tuple[str, str]]:
    """Draw the figures of an example into ``directory``; returns (stem, caption) in order."""
    out = []
    for spec in FIGURES:
        fig = spec.draw(data)
        if fig is not None:
            save(fig, directory, spec.stem)
            out.append((spec.stem, spec.caption))
    return out


# ----------------------------------------------------------------------------- overlays


def labels(group: Sequence[ExampleData]) -> list[str]:
    """Legend labels: the integrator, with the file name when two share one."""
    count = Counter(d.integrator for d in group)
    return [
        d.integrator if count[d.integrator] == 1 else f"{d.integrator} ({d.path.name})"
        for d in group
    ]


def overlay_energy_error(group: Sequence[ExampleData]) -> Figure:
    fig, axes = _panels(1, 3, 4.8, 3.8)
    n_out = 0
    for c, (data, lab) in enumerate(zip(group, labels(group), strict=True)):
        t = data.time[1:]
        axes[0].plot(t, data.echec, color=colour(c), lw=1, label=lab)
        axes[1].semilogy(t, _positive(data.echec), color=colour(c), lw=1, label=lab)
        axes[2].plot(t, data.eerr, color=colour(c), lw=1, label=lab)
        n_out += outside(data.eerr)
    axes[0].set_ylabel("Echec (J)")
    axes[0].set_title("absolute energy error per step (6.14)", fontsize="small")
    axes[1].set_ylabel("|Echec| (J)")
    axes[1].set_title("the same, logarithmic", fontsize="small")
    _eerr_axis(axes[2], n_out, sum(len(d.eerr) for d in group))
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.legend(fontsize="small", loc="best")
    fig.suptitle("Energy error, one colour per integrator")
    return fig


def overlay_muscle(group: Sequence[ExampleData]) -> Figure:
    fig, axes = _panels(2, 2, 5.0, 3.2)
    for c, (data, lab) in enumerate(zip(group, labels(group), strict=True)):
        for ax, (key, _, _) in zip(axes, MUSCLE_PANELS, strict=True):
            ax.plot(
                data.time,
                getattr(data.muscle, key),
                color=colour(c),
                lw=1,
                ls="-" if c == 0 else "--",
                label=lab,
            )
    for ax, (_, ylabel, title) in zip(axes, MUSCLE_PANELS, strict=True):
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize="small")
    axes[0].legend(fontsize="small", loc="best")
    fig.suptitle("Muscle length, CC length, force and activation, one colour per integrator")
    return fig


def overlay_angular_momentum(group: Sequence[ExampleData]) -> Figure | None:
    if any(d.lchec is None for d in group):
        return None
    fig = Figure(figsize=(6.4, 3.6))
    ax = fig.add_subplot()
    _margins(fig)
    for c, (data, lab) in enumerate(zip(group, labels(group), strict=True)):
        ax.semilogy(
            data.time[1:],
            _positive(np.linalg.norm(data.lchec, axis=1)),
            color=colour(c),
            lw=1,
            label=lab,
        )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("|Lchec| (N m s)")
    ax.set_title(
        "Angular momentum error per step (6.18), one colour per integrator", fontsize="medium"
    )
    ax.legend(fontsize="small", loc="best")
    return fig


OVERLAYS = (
    (
        "energy_error",
        "Echec and Eerr of every integrator (thesis Fig. 6.7); the Eerr axis is "
        "clipped to [-1.5, 2] %.",
        overlay_energy_error,
    ),
    (
        "muscle",
        "Muscle length, CC length, force and activation of every integrator.",
        overlay_muscle,
    ),
    ("angular_momentum", "|Lchec| per step of every integrator (6.18).", overlay_angular_momentum),
)


def write_overlays(group: Sequence[ExampleData], directory: Path) -> list[tuple[str, str]]:
    """Draw the overlays that apply into ``directory``; returns (stem, caption) in order."""
    return write_overlay_figures(group, directory, OVERLAYS)
