"""``biooc muscles``: moment arms and lengths of a model's muscles over the elbow's range,
checked against Murray et al. (1995), with a sweep that flags jumps in length or moment arm
(a path flipping sides around a wrapping surface)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

# Approximate peak moment arms (m) of Murray, Delp & Buchanan (1995), J. Biomech. 28:513,
# read off their figures: elbow flexion (positive flexes) near 90 deg and pronation (positive
# pronates) near neutral. None: Murray report no meaningful arm; only the sign is checked
# where a value is given, and the magnitude within a factor of two.
MURRAY_1995 = {
    "BIC": {"flexion": 0.040, "pronation": -0.005},
    "BRD": {"flexion": 0.070, "pronation": None},
    "ECRL": {"flexion": 0.030, "pronation": None},
    "BRA": {"flexion": 0.020, "pronation": None},
    "PT": {"flexion": 0.015, "pronation": 0.008},
    "SUP": {"flexion": None, "pronation": -0.006},
    "TRI": {"flexion": -0.020, "pronation": None},
}


JUMP_FLOOR = 2e-3
"""A change (m) between neighbouring sweep points below this is never flagged as a jump: the
steep but continuous change where a path starts to touch a surface stays under it, a path
flipping sides jumps by centimetres."""


@dataclass
class MomentArmSweep:
    """Lengths (m) and moment arms (m) over a grid of the elbow's two angles (rad)."""

    names: list[str]
    flexion: np.ndarray
    pronation: np.ndarray
    length: np.ndarray  # (n_muscles, n_flexion, n_pronation)
    arm_flexion: np.ndarray
    arm_pronation: np.ndarray

    def jumps(self, factor: float = 8.0) -> list[str]:
        """Places where a length or moment arm changes much faster than elsewhere."""
        found = []
        for k, name in enumerate(self.names):
            for label, data in (
                ("length", self.length[k]),
                ("flexion arm", self.arm_flexion[k]),
                ("pronation arm", self.arm_pronation[k]),
            ):
                for axis, angles in ((0, self.flexion), (1, self.pronation)):
                    d = np.abs(np.diff(data, axis=axis))
                    typical = np.median(d) + 1e-6 * (np.abs(data).max() + 1e-12)
                    bad = np.argwhere(d > factor * typical + 1e-4)
                    if bad.size and d.max() > JUMP_FLOOR:
                        i = bad[0]
                        found.append(
                            f"{name}: {label} jumps by {d[tuple(i)]:.4f} m near "
                            f"{np.degrees(angles[i[axis]]):.0f} deg "
                            f"({'flexion' if axis == 0 else 'pronation'} sweep)"
                        )
        return found


def sweep_moment_arms(
    chain,
    muscles,
    joint: str = "elbow",
    flexion_deg=(0.0, 150.0),
    pronation_deg=(-90.0, 90.0),
    n: tuple[int, int] = (31, 19),
) -> MomentArmSweep:
    """Moment arms ``r = -dl/dangle`` (exact, AD) of every muscle over a cardan joint's range,
    the other joints at their reference angles."""
    th = ca.SX.sym("theta", chain.n_dof)
    q = chain.configuration(th)
    sl = chain.dof_slices[joint]
    lengths = ca.vertcat(*[m.geometry.length(chain, q) for m in muscles])
    arms = -ca.jacobian(lengths, th)[:, sl]
    fn = ca.Function("moment_arms", [th], [lengths, arms])
    flex = np.radians(np.linspace(*flexion_deg, n[0]))
    pron = np.radians(np.linspace(*pronation_deg, n[1]))
    nm = len(muscles)
    L = np.zeros((nm, n[0], n[1]))
    rf, rp = np.zeros_like(L), np.zeros_like(L)
    for i, a in enumerate(flex):
        for j, b in enumerate(pron):
            x = np.zeros(chain.n_dof)
            x[sl] = (a, b)
            lv, r = (np.asarray(v) for v in fn(x))
            L[:, i, j] = lv.ravel()
            rf[:, i, j], rp[:, i, j] = r[:, 0], r[:, 1]
    return MomentArmSweep([m.name for m in muscles], flex, pron, L, rf, rp)


def murray_check(sweep: MomentArmSweep) -> list[tuple[str, str, float, float | None, bool]]:
    """(muscle, axis, model arm at 90 deg flexion and neutral pronation, Murray, ok)."""
    i = int(np.argmin(np.abs(sweep.flexion - np.radians(90))))
    j = int(np.argmin(np.abs(sweep.pronation)))
    rows = []
    for k, name in enumerate(sweep.names):
        ref = MURRAY_1995.get(name, {})
        for axis, data in (("flexion", sweep.arm_flexion), ("pronation", sweep.arm_pronation)):
            value = float(data[k, i, j])
            r = ref.get(axis)
            ok = (
                True
                if r is None
                else (np.sign(value) == np.sign(r) and 0.5 <= abs(value) / abs(r) <= 2.0)
            )
            rows.append((name, axis, value, r, bool(ok)))
    return rows


def plot_sweep(sweep: MomentArmSweep, path) -> None:
    """Moment arms over flexion (neutral pronation) and over pronation (90 deg flexion)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    i90 = int(np.argmin(np.abs(sweep.flexion - np.radians(90))))
    j0 = int(np.argmin(np.abs(sweep.pronation)))
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for k, name in enumerate(sweep.names):
        axes[0].plot(np.degrees(sweep.flexion), 100 * sweep.arm_flexion[k, :, j0], label=name)
        axes[1].plot(np.degrees(sweep.pronation), 100 * sweep.arm_pronation[k, i90, :], label=name)
        axes[2].plot(np.degrees(sweep.flexion), sweep.length[k, :, j0], label=name)
    axes[0].set(
        xlabel="elbow flexion (deg)", ylabel="flexion moment arm (cm)", title="neutral pronation"
    )
    axes[1].set(
        xlabel="pronation (deg)", ylabel="pronation moment arm (cm)", title="90 deg flexion"
    )
    axes[2].set(xlabel="elbow flexion (deg)", ylabel="length (m)", title="muscle length")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
