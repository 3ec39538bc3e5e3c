"""The summary of a sweep: one row per task, the best task per grid cell, written as CSV and,
when pyarrow is importable, as Parquet (both atomically)."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path
from typing import Any

from biooc.results.atomic import write_atomically
from biooc.sweep.tasks import Task, TaskOutcome

__all__ = ["SUMMARY_COLUMNS", "best_per_cell", "summary_rows", "write_summary"]

SUMMARY_COLUMNS = {
    "task": "task name (its result file without .h5)",
    "cell": "grid cell: scenario, variant, criterion, N and parameter values (not the seed)",
    "scenario": "scenario file",
    "variant": "applied variant",
    "criterion": "criterion replacing the objective (empty: the scenario's objective)",
    "nodes": "N, number of time steps (empty: the scenario's)",
    "seed": "multi-start seed (0: the unperturbed initial guess)",
    "status": "Ipopt's return status, 'error' when the task failed before a solve finished",
    "success": "Ipopt succeeded",
    "objective": "optimal objective (the criterion's unit)",
    "iterations": "Ipopt iterations",
    "wall_time_s": "Ipopt wall time (s)",
    "task_time_s": "the whole task on its worker: load, build, solve, write (s)",
    "best": "the best successful task of its cell (lowest objective)",
    "resumed": "read from an existing result instead of solved again",
    "file": "result file",
    "worker": "host:pid that solved it",
    "error": "why the task failed",
}


def _cell_value(value: Any) -> Any:
    """Scalars as they are, anything else as JSON (a list-valued parameter)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return json.dumps(value)


def best_per_cell(tasks: list[Task], outcomes: list[TaskOutcome | None]) -> dict[str, int]:
    """cell -> index of its successful task with the lowest objective (cells without a
    successful task are left out)."""
    best: dict[str, int] = {}
    for i, (task, out) in enumerate(zip(tasks, outcomes, strict=True)):
        if out is None or not out.success or out.objective is None:
            continue
        if not math.isfinite(out.objective):
            continue
        j = best.get(task.cell)
        if j is None or out.objective < outcomes[j].objective:
            best[task.cell] = i
    return best


def summary_rows(
    tasks: list[Task],
    outcomes: list[TaskOutcome | None],
    out_dir: Path,
    best: dict[str, int] | None = None,
) -> list[dict[str, Any]]:
    """One row per task (a task that never ran, e.g. after Ctrl-C, has status 'not run')."""
    best_index = set((best or {}).values())
    params = sorted({k for t in tasks for k, _ in t.overrides})
    evaluated = sorted({k for o in outcomes if o for k in o.values})
    metrics = sorted({k for o in outcomes if o for k in o.metrics})
    rows = []
    for i, (task, out) in enumerate(zip(tasks, outcomes, strict=True)):
        out = out or TaskOutcome(key=task.key, name=task.name, status="not run")
        overrides = dict(task.overrides)
        row: dict[str, Any] = {
            "task": task.name,
            "cell": task.cell,
            "scenario": task.scenario_path,
            "variant": task.variant,
            "criterion": task.criterion,
            "nodes": task.nodes,
            "seed": task.seed,
        }
        row.update({f"param:{k}": _cell_value(overrides.get(k)) for k in params})
        row.update(
            {
                "status": out.status,
                "success": out.success,
                "objective": out.objective,
                "iterations": out.iterations,
                "wall_time_s": out.wall_time_s,
                "task_time_s": out.task_time_s,
                "best": i in best_index,
                "resumed": out.resumed,
                "file": str(out_dir / task.filename) if out.status not in _NO_FILE else None,
                "worker": out.worker,
                "built": out.built,
                "error": out.error,
            }
        )
        row.update({f"value:{k}": out.values.get(k) for k in evaluated})
        row.update({k: out.metrics.get(k) for k in metrics})
        rows.append(row)
    return rows


_NO_FILE = ("error", "not run")


def write_bytes_atomic(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same directory."""
    return write_atomically(path, lambda tmp: tmp.write_bytes(data))


def copy_atomic(source: Path, path: Path) -> Path:
    """Copy a file to ``path`` through a temporary file in the same directory."""
    return write_atomically(path, lambda tmp: shutil.copyfile(source, tmp))


def write_csv(path: Path, rows: list[dict[str, Any]]) -> Path:
    """Rows as CSV (empty cells for None), atomically."""

    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else [])
            writer.writeheader()
            writer.writerows(rows)

    return write_atomically(path, write)


def write_parquet(path: Path, rows: list[dict[str, Any]]) -> Path | None:
    """Rows as Parquet when pyarrow is importable (None otherwise), atomically."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    columns = list(rows[0]) if rows else []
    arrays = {}
    for c in columns:
        values = [r[c] for r in rows]
        try:
            arrays[c] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed types: text
            arrays[c] = pa.array([None if v is None else str(v) for v in values])
    table = pa.table(arrays)
    table = table.replace_schema_metadata(
        {"description": json.dumps({c: SUMMARY_COLUMNS.get(c, "") for c in columns})}
    )
    return write_atomically(path, lambda tmp: pq.write_table(table, tmp))


def write_summary(out_dir: Path, rows: list[dict[str, Any]]) -> list[Path]:
    """``summary.csv`` and, with pyarrow, ``summary.parquet`` in ``out_dir``."""
    written = [write_csv(out_dir / "summary.csv", rows)]
    parquet = write_parquet(out_dir / "summary.parquet", rows)
    if parquet is not None:
        written.append(parquet)
    return written
