"""Result files of the three-component muscle examples E1 and E2 (kind
:attr:`~biooc.results.stored.Kind.MUSCLE_EXAMPLE`, layout in :mod:`biooc.results.example_hdf5`), as
read by :func:`biooc.results.read.read_result`, seen by the report, and the scalar figures of
merit of their energy and angular momentum balance.

The examples are a point mass (E1) or an arm (E2) lifted by the three-component Hill muscle
of Maas (2014) Section 6.2: there is no ``model/`` group, no ``q`` and no constraint or
momentum residual; what matters is the energy error Echec (6.14) per step, the relative error
Eerr (6.16) and, for E2, the angular momentum error Lchec (6.18).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biooc.results.stored import StoredDiagnostics, StoredExampleMuscle, StoredResult

EXAMPLE_NAMES = {"point_mass": "E1, point mass", "arm_lift": "E2, arm lift"}


@dataclass
class ExampleData:
    """One muscle example result as the report sees it. Arrays in SI units.

    ``time`` (N+1,) s; ``coordinates`` (N+1, n) (E1: the height q of the mass, m; E2: the
    arm's 12 director coordinates, m for phi and 1 for the directors); ``muscle`` (N+1,) each:
    ``length`` l_m (m), ``cc_length`` dl_CC (m), ``force`` F_m (N), ``activation`` A (1);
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
    muscle: StoredExampleMuscle
    energy_total: np.ndarray
    muscle_work: np.ndarray
    echec: np.ndarray
    eerr: np.ndarray
    echec_state: np.ndarray
    angular_momentum: np.ndarray | None
    lchec: np.ndarray | None
    diagnostics: StoredDiagnostics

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
        return self.diagnostics.wall_time_s


def example_data(stored: StoredResult) -> ExampleData:
    """The report's view of a read muscle example result.

    Raises
    ------
    ResultError
        If the stored resolved scenario does not parse or is not a mapping.
    """
    d = stored.diagnostics
    return ExampleData(
        **stored.header_fields(),
        example=stored.provenance.example,
        coordinates=stored.coordinates,
        muscle=stored.muscle,
        energy_total=d.energy_total,
        muscle_work=d.muscle_work,
        echec=d.energy_error,
        eerr=d.energy_error_percent,
        echec_state=d.energy_error_state,
        angular_momentum=d.angular_momentum,
        lchec=d.angular_momentum_error,
        diagnostics=d,
    )
