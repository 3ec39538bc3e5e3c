"""The ``solver/starts`` group of a result of ``biooc solve --starts K``: every start's seed,
status, iterations, objective and time, and the spread (best, median, within 1 %)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_starts(path: Path, rows: list[dict], best_seed: int, summary: str) -> None:
    """Add ``solver/starts`` to the result at ``path`` (in place: call it on a private copy):
    one entry per start of ``rows`` (seed, success, iterations, objective, wall_time_s,
    status), with units; the spread as attributes, ``summary`` its one-line text."""
    import h5py

    ok = sorted(r["objective"] for r in rows if r["success"])
    with h5py.File(path, "a") as f:
        if "sweep" in f:
            del f["sweep"]  # the task bookkeeping of the worker
        g = f["solver"].create_group("starts")
        columns = {
            "seed": ("1", np.array([r["seed"] for r in rows], np.int64)),
            "success": ("1", np.array([r["success"] for r in rows], bool)),
            "iterations": ("1", np.array([r["iterations"] for r in rows], np.int64)),
            "objective": ("the criterion's unit", np.array([r["objective"] for r in rows])),
            "wall_time_s": ("s", np.array([r["wall_time_s"] for r in rows])),
        }
        for key, (unit, data) in columns.items():
            ds = g.create_dataset(key, data=data)
            ds.attrs["unit"] = unit
        ds = g.create_dataset("status", data=np.array([r["status"] for r in rows], dtype="S"))
        ds.attrs["unit"] = "Ipopt's return status"
        g.attrs["best_seed"] = best_seed
        g.attrs["n_starts"] = len(rows)
        g.attrs["n_succeeded"] = len(ok)
        if ok:
            g.attrs["best"] = ok[0]
            g.attrs["median"] = float(np.median(ok))
            g.attrs["within_1_percent"] = int(sum(v <= ok[0] + 0.01 * abs(ok[0]) for v in ok))
        g.attrs["unit"] = "best, median: the criterion's unit; counts: 1"
        g.attrs["summary"] = summary
