"""Result files of the three-component muscle examples E1 and E2 (``kind = "muscle_example"``,
layout in :mod:`biooc.results.example_result`) read into plain numpy arrays for the report,
and the scalar figures of merit of their energy and angular momentum balance.

The examples are a point mass (E1) or an arm (E2) lifted by the three-component Hill muscle
of Maas (2014) Section 6.2: there is no ``model/`` group, no ``q`` and no constraint or
momentum residual; what matters is the energy error Echec (6.14) per step, the relative error
Eerr (6.16) and, for E2, the angular momentum error Lchec (6.18).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

KIND = "muscle_example"
MUSCLE_KEYS = ("length", "cc_length", "force", "activation")
EXAMPLE_NAMES = {"point_mass": "E1, point mass", "arm_lift": "E2, arm lift"}


@dataclass
class ExampleData:
    """One muscle example result as the report sees it. Arrays in SI units.

    ``time`` (N+1,) s; ``coordinates`` (N+1, n) (E1: the height q of the mass, m; E2: the
    arm's 12 director coordinates, m for phi and 1 for the directors); ``muscle[key]`` (N+1,)
    for ``length`` l_m (m), ``cc_length`` dl_CC (m), ``force`` F_m (N), ``activation`` A (1);
    ``energy_total`` (N+1,) J; ``muscle_work``, ``echec``, ``echec_state`` (N,) J per step;
    ``eerr`` (N,) % (NaN where the work is 0); for E2 ``angular_momentum`` (N+1, 3) kg m^2/s
    about the shoulder and ``lchec`` (N, 3) N m s, else None.
    """

    path: Path
    name: str
    kind: str
    example: str
    integrator: str
    created: str
    description: str
    scenario_text: str
    resolved: dict
    time: np.ndarray
    coordinates: np.ndarray
    muscle: dict[str, np.ndarray]
    energy_total: np.ndarray
    muscle_work: np.ndarray
    echec: np.ndarray
    eerr: np.ndarray
    echec_state: np.ndarray
    angular_momentum: np.ndarray | None
    lchec: np.ndarray | None
    diagnostics: dict

    # the attributes the index and the comparison pages read from every result
    solver = None
    criterion = ""

    @property
    def n_nodes(self) -> int:
        return len(self.time)

    @property
    def n_steps(self) -> int:
        return len(self.time) - 1

    @property
    def dt(self) -> float:
        """The time step (s), from the stored time grid (an override of ``--dt`` included)."""
        return float(np.median(np.diff(self.time))) if self.n_steps else float("nan")

    @property
    def title(self) -> str:
        """``E1, point mass`` or ``E2, arm lift``."""
        return EXAMPLE_NAMES.get(self.example, self.example)

    @property
    def work_cumulative(self) -> np.ndarray:
        """The muscle work from t_0 to every node (N+1,) J: the sum of the steps' work."""
        return np.concatenate([[0.0], np.cumsum(self.muscle_work)])

    @property
    def max_abs_echec(self) -> float:
        """max_n |Echec_n| (J), (6.14)."""
        return float(np.max(np.abs(self.echec))) if self.echec.size else float("nan")

    @property
    def median_abs_eerr(self) -> float:
        """The median of |Eerr_n| (%) over the steps with non-zero work, (6.16)."""
        finite = self.eerr[np.isfinite(self.eerr)]
        return float(np.median(np.abs(finite))) if finite.size else float("nan")

    @property
    def max_abs_echec_state(self) -> float | None:
        """max |Echec| (J) against the work integrated as an ODE state; None when the
        integrator has no such state (the variational integrator)."""
        finite = self.echec_state[np.isfinite(self.echec_state)]
        return float(np.max(np.abs(finite))) if finite.size else None

    @property
    def max_abs_lchec(self) -> float | None:
        """max_n |Lchec_n| (N m s), the Euclidean norm per step (6.18); None for E1."""
        if self.lchec is None or not len(self.lchec):
            return None
        return float(np.max(np.linalg.norm(self.lchec, axis=1)))

    @property
    def wall_time_s(self) -> float | None:
        value = self.diagnostics.get("wall_time_s")
        return None if value is None else float(value)


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _get(group, key: str):
    """``group[key]``; a missing object raises KeyError naming its full path."""
    if key not in group:
        raise KeyError(f"missing {group.name.rstrip('/')}/{key}".replace(" /", " "))
    return group[key]


def _array(group, key: str, shape: tuple) -> np.ndarray:
    """A dataset as float array, checked against the expected leading shape."""
    a = np.asarray(_get(group, key), float)
    if a.shape[: len(shape)] != shape:
        msg = f"{group.name.rstrip('/')}/{key} has shape {a.shape}, expected {shape}".lstrip("/")
        raise ValueError(msg)
    return a


def read_example(path: Path, f) -> ExampleData:
    """Read an open muscle example result ``f`` (h5py file) at ``path``.

    Raises
    ------
    KeyError
        If a dataset or attribute is missing. ValueError: if shapes do not match the time
        grid or the stored resolved scenario is not a mapping.
    """
    scenario = _get(f, "scenario")
    resolved = yaml.safe_load(_text(scenario.attrs.get("resolved", ""))) or {}
    if not isinstance(resolved, dict):
        msg = "the stored resolved scenario is not a mapping"
        raise ValueError(msg)
    time = np.asarray(_get(f, "time"), float)
    nodes, steps = (len(time),), (len(time) - 1,)
    if time.ndim != 1 or len(time) < 2:
        msg = f"time has shape {time.shape}, expected at least two nodes"
        raise ValueError(msg)
    m, d = _get(f, "muscle"), _get(f, "diagnostics")
    coordinates = _array(f, "coordinates", nodes)
    L = _array(d, "angular_momentum", nodes) if "angular_momentum" in d else None
    lchec = _array(d, "angular_momentum_error", steps) if L is not None else None
    return ExampleData(
        path=path,
        name=_text(f.attrs.get("scenario_name", path.stem)),
        kind=_text(f.attrs["kind"]),
        example=_text(f.attrs["example"]),
        integrator=_text(f.attrs["integrator"]),
        created=_text(f.attrs.get("created", "")),
        description=str(resolved.get("description", "") or "").strip(),
        scenario_text=_text(scenario[()]),
        resolved=resolved,
        time=time,
        coordinates=coordinates.reshape(len(time), -1),
        muscle={k: _array(m, k, nodes) for k in MUSCLE_KEYS},
        energy_total=_array(d, "energy_total", nodes),
        muscle_work=_array(d, "muscle_work", steps),
        echec=_array(d, "energy_error", steps),
        eerr=_array(d, "energy_error_percent", steps),
        echec_state=_array(d, "energy_error_state", steps),
        angular_momentum=None if L is None else L.reshape(len(time), 3),
        lchec=None if lchec is None else lchec.reshape(len(time) - 1, 3),
        diagnostics=dict(d.attrs.items()),
    )
