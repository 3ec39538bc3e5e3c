"""The one "sound result" predicate: what every reader of a result file trusts.

:func:`unsound_reasons` lists why a result file cannot be trusted, before anything computes
with it: a dataset larger than the memory budget (an HDF5 file may declare a dataset of
terabytes that it does not store: a small file that asks for 268 GiB when read), a ``time``
that is not a finite, strictly increasing vector of at least two nodes, a ``q`` whose shape
does not fit ``time`` (12 coordinates per body), a dataset of the trajectory whose first
dimension is neither the number of nodes nor of steps, and NaN or Inf anywhere (datasets and
numeric attributes; only the datasets the caller names ``may_be_nan``, such as the energy
error of a muscle example, undefined where no muscle works, may be NaN), or a trajectory
value beyond :data:`MAX_MAGNITUDE`.

``biooc check`` reports each reason as a problem (exit 1); :func:`biooc.results.read.
read_result`, and with it ``report``, ``export``, ``solve --init`` and the sweep's resume,
refuses such a file in one line (exit 2; the sweep solves the task again).
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_DATASET_BYTES", "unsound_reasons"]

MAX_DATASET_BYTES = 1e9
"""Largest dataset read from a result file (bytes); the whole file is held to the memory
budget of :mod:`biooc.scenario.budget`."""

MAX_MAGNITUDE = 1e12
"""Largest magnitude of a trajectory or diagnostic value (SI units); Ipopt's own multipliers
(``solver/``) may be larger."""

_NOT_PER_NODE = ("model/", "solver/", "scenario", "sweep/", "time")
"""Datasets whose first dimension is not N + 1 (nodes) or N (steps): all others' is."""


def _nonfinite(a: np.ndarray) -> int:
    if a.dtype.kind not in "fc":
        return 0
    return int(a.size - np.count_nonzero(np.isfinite(a)))


def unsound_reasons(
    f, *, may_be_nan: frozenset[str] = frozenset(), max_total_bytes: float | None = None
) -> list[str]:
    """Why the open result file ``f`` (h5py) is not sound; empty when it is.

    Parameters
    ----------
    f
        An open h5py file (or group at the root of a result).
    may_be_nan
        Datasets whose NaN entries mean "undefined here" by design (of the file's kind).
    max_total_bytes
        Budget for all datasets together (default: the memory budget).

    Returns
    -------
    list of str
        One line each, naming the dataset or attribute and what is wrong.
    """
    import h5py

    if max_total_bytes is None:
        from biooc.scenario.budget import memory_budget_bytes

        max_total_bytes = memory_budget_bytes()
    datasets: dict[str, h5py.Dataset] = {}
    groups: dict[str, h5py.Group] = {"/": f}

    def collect(name, obj):
        if isinstance(obj, h5py.Dataset):
            datasets[name] = obj
        else:
            groups[name] = obj

    f.visititems(collect)
    reasons: list[str] = []
    total = 0.0
    readable = {}
    for name, ds in datasets.items():
        nbytes = float(np.prod(ds.shape, dtype=float)) * ds.dtype.itemsize if ds.shape else 8.0
        total += nbytes
        if nbytes > MAX_DATASET_BYTES:
            reasons.append(
                f"dataset {name} declares {ds.shape} values ({nbytes / 1e9:.3g} GB), beyond "
                f"the {MAX_DATASET_BYTES / 1e9:g} GB a result dataset may have"
            )
        else:
            readable[name] = ds
    if total > max_total_bytes:
        reasons.append(
            f"its datasets declare {total / 1e9:.3g} GB in all, beyond the memory budget of "
            f"{max_total_bytes / 1e9:.3g} GB"
        )
        return reasons
    values = {}  # only time is kept; the others are read one block at a time
    for name, ds in readable.items():
        try:
            bad, big = _scan(ds)
            if name == "time":
                values[name] = np.asarray(ds[()])
        except (OSError, TypeError, ValueError) as exc:
            reasons.append(f"dataset {name} cannot be read ({' '.join(str(exc).split())})")
            continue
        if bad and name not in may_be_nan:
            reasons.append(f"dataset {name} has {bad} NaN or Inf value{'s' * (bad > 1)}")
        elif big > MAX_MAGNITUDE and not name.startswith("solver/"):
            reasons.append(
                f"dataset {name} holds {big:.3g}, beyond any plausible value "
                f"(|x| <= {MAX_MAGNITUDE:g})"
            )
    for gname, g in groups.items():
        for key, value in g.attrs.items():
            try:
                arr = np.asarray(value)
            except (TypeError, ValueError):
                continue
            if arr.dtype.kind in "fc" and _nonfinite(arr):
                where = "/" if gname == "/" else f"/{gname}"
                shown = str(value.item() if arr.ndim == 0 else arr.tolist())
                reasons.append(f"attribute {key} of {where} is {shown}, not finite")
    reasons += _shape_reasons(values, datasets)
    return reasons


_BLOCK = 2**22  # values per read: 32 MB of float64


def _scan(ds) -> tuple[int, float]:
    """(non-finite values, largest finite magnitude) of a dataset, read in blocks along
    its first axis."""
    if ds.dtype.kind not in "fc":
        return 0, 0.0
    if not ds.shape:
        a = np.asarray(ds[()])
        return _nonfinite(a), float(np.nanmax(np.abs(a), initial=0.0)) if a.size else 0.0
    rows = max(1, _BLOCK // max(1, int(np.prod(ds.shape[1:], dtype=float))))
    bad, big = 0, 0.0
    for start in range(0, ds.shape[0], rows):
        a = np.asarray(ds[start : start + rows])
        bad += _nonfinite(a)
        finite = np.abs(a[np.isfinite(a)])
        if finite.size:
            big = max(big, float(finite.max()))
    return bad, big


def _shape_reasons(values: dict[str, np.ndarray], datasets: dict) -> list[str]:
    if "time" not in datasets:
        return []  # a missing dataset: the reader's "incomplete biooc result ('time')"
    if "time" not in values:
        return []  # already reported
    t = values["time"]
    if t.ndim != 1 or t.size < 2:
        return [f"dataset time has shape {t.shape}; expected (N + 1,) with N >= 1"]
    if t.dtype.kind not in "fiu" or not np.all(np.isfinite(t)):
        return []  # non-finite already reported
    if not np.all(np.diff(t) > 0):
        return ["dataset time is not strictly increasing (a zero or negative time step)"]
    n = t.size
    out = []
    q = datasets.get("q")
    if q is not None and (
        len(q.shape) != 2 or q.shape[0] != n or q.shape[1] % 12 or not q.shape[1]
    ):
        out.append(f"dataset q has shape {q.shape}; expected ({n}, 12 per body) like time")
    for name, ds in datasets.items():
        if name.startswith(_NOT_PER_NODE) or name == "q" or not ds.shape:
            continue
        if ds.shape[0] not in (n, n - 1):
            out.append(
                f"dataset {name} has {ds.shape[0]} rows; expected {n} (nodes) or {n - 1} (steps)"
            )
    return out
