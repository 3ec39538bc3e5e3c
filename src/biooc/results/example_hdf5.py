"""The HDF5 layout of the results of the three-component muscle examples E1 and E2 (kind
:attr:`~biooc.results.stored.Kind.MUSCLE_EXAMPLE`, ``"muscle_example"``), and its writer;
:mod:`biooc.results.read` is its reader. The examples themselves are
:mod:`biooc.examples`.

Layout
------
root attributes  biooc_version, scenario_name, kind ("muscle_example"), example ("point_mass"
                 | "arm_lift"), created (ISO 8601), integrator
scenario         the YAML text as loaded (attributes: resolved YAML, sha256, source)
time             (N+1,) s
coordinates      (N+1, n) the height q of the mass (m, E1) or the arm's director
                 configuration (12, m for phi and 1 for the directors, E2)
muscle/          length l_m (N+1,) m, cc_length dl_CC (N+1,) m, force F_m (N+1,) N,
                 activation A (N+1,) 1
diagnostics/     energy_total (N+1,) J; muscle_work (N,) J, the work of each step (6.15) by the
                 quadrature of :mod:`biooc.examples`; energy_error Echec (N,) J (6.14);
                 energy_error_percent Eerr (N,) % (6.16), NaN where the work is 0;
                 energy_error_state (N,) J against the work integrated as an ODE state (NaN for
                 the variational integrator); for E2 angular_momentum (N+1, 3) kg m^2/s about
                 the shoulder and angular_momentum_error Lchec (N, 3) N m s (6.18); attributes
                 max_abs_energy_error (J), wall_time_s (s)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from biooc.results.hdf5 import _dataset, write_hdf5, write_header
from biooc.results.stored import Kind


def write_example_result(path: str | Path, loaded, run) -> Path:
    """Write a muscle example run (:class:`~biooc.examples.integrators.MuscleRun`) atomically.

    Parameters
    ----------
    path : the result file. loaded : :class:`~biooc.examples.scenario.LoadedExample`.
    run : the simulated :class:`MuscleRun`.

    Raises
    ------
    ResultError
        If the directory does not exist or the file cannot be written.
    """

    def fill(f) -> None:
        write_header(f, loaded, Kind.MUSCLE_EXAMPLE.value, run.integrator)
        f.attrs["example"] = loaded.spec.example.kind
        _dataset(f, "time", run.time, "s")
        unit = "m" if loaded.spec.example.kind == "point_mass" else "m (phi), 1 (directors)"
        _dataset(f, "coordinates", np.atleast_2d(run.coordinates.T).T, unit)
        m = f.create_group("muscle")
        _dataset(m, "length", run.muscle_length, "m", "muscle-tendon length l_m")
        _dataset(m, "cc_length", run.cc_length, "m", "contractile element length dl_CC")
        _dataset(m, "force", run.force, "N", "muscle force F_m")
        _dataset(m, "activation", run.activation, "1", "activation A")
        d = f.create_group("diagnostics")
        _dataset(d, "energy_total", run.energy, "J")
        _dataset(d, "muscle_work", run.work, "J", "muscle work of each step, (6.15)")
        _dataset(d, "energy_error", run.echec, "J", "Echec, (6.14)")
        _dataset(d, "energy_error_percent", run.eerr, "%", "Eerr, (6.16); NaN where W = 0")
        _dataset(d, "energy_error_state", run.echec_state, "J", "against the work as a state")
        if run.angular_momentum is not None:
            _dataset(d, "angular_momentum", run.angular_momentum, "kg m^2/s", "about the shoulder")
            _dataset(d, "angular_momentum_error", run.lchec, "N m s", "Lchec, (6.18)")
        d.attrs["max_abs_energy_error"] = float(np.max(np.abs(run.echec)))
        d.attrs["wall_time_s"] = float(run.wall_time_s)

    return write_hdf5(path, fill)


_RUN_SERIES = {
    "coordinates": "coordinates",
    "muscle/length": "muscle_length",
    "muscle/cc_length": "cc_length",
    "muscle/force": "force",
    "muscle/activation": "activation",
    "diagnostics/energy_total": "energy",
    "diagnostics/muscle_work": "work",
}
"""The datasets :func:`write_example_result` fills from the run's attributes."""


def run_series(run) -> dict[str, np.ndarray]:
    """The series of a :class:`~biooc.examples.integrators.MuscleRun` by the dataset path it
    is written to (the names of :meth:`biooc.results.stored.StoredResult.example_series`)."""
    series = {k: np.asarray(getattr(run, a)) for k, a in _RUN_SERIES.items()}
    if run.angular_momentum is not None:
        series["diagnostics/angular_momentum"] = run.angular_momentum
    return series
