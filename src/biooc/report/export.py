"""``biooc export FILE --format csv|sto``: joint angles, joint torques, muscle activations and
muscle forces of a result as CSV or as an OpenSim Storage file (.sto), one row per node.

Angles live on the nodes. Torques, activations and forces are piecewise constant on the
intervals [t_n, t_n+1); row n carries the value of the interval that starts at t_n and the
last row repeats the last interval (a zero-order hold), so every column has a value at every
time.

OpenSim Storage (version 1): a header of ``key=value`` lines (``version=1``, ``nRows``,
``nColumns`` counting the time column, ``inDegrees``) ended by ``endheader``, then a
tab-separated row of column labels with ``time`` first and the data rows. biooc writes SI
units: angles in radians (``inDegrees=no``), torques in N m, forces in N.

Imported OpenSim models (joints with ``coordinates``, :mod:`biooc.scenario.osim`) name the
angle columns by the OpenSim coordinates, with the coordinate values ``q = (theta - offset) /
scale`` (rad, ``inDegrees=no``), and their torques ``<coordinate>_moment`` (the generalised
force on q, N m), so that the file plays back in OpenSim as a motion of the original model.
A spherical joint (an OpenSim BallJoint) exports its OpenSim coordinates, body-fixed X-Y-Z
angles about OpenSim's axes, converted from biooc's X-Y-Z angles about its own.

With activation dynamics (``model.activation_dynamics``) a muscle also exports its
excitation ``<muscle>_excitation`` (1, the control, held on each interval like the
activation) and its activation state ``<muscle>_activation_state`` (1, the node value a_n,
not held); ``<muscle>_activation`` stays the interval activation that drives the force.

A muscle example result (E1, E2; :mod:`biooc.examples.data`) exports its node values:
``muscle_length`` l_m (m), ``muscle_cc_length`` dl_CC (m), ``muscle_force`` F_m (N) and
``muscle_activation`` A (1), and for E1 the height ``q`` of the mass (m).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biooc.errors import ResultError
from biooc.examples.data import ExampleData
from biooc.report.data import ResultData, load_result
from biooc.results.atomic import write_atomically

FORMATS = ("csv", "sto")


@dataclass
class Table:
    """Columns of an export: ``labels`` (without time), ``units`` and ``values``
    (n_nodes, n_columns); ``time`` (n_nodes,) s; ``units_note`` the .sto ``units=`` line."""

    time: np.ndarray
    labels: list[str]
    units: list[str]
    values: np.ndarray
    units_note: str = "SI: s, rad, N m, N; activations 1"


def _hold(values: np.ndarray, n_nodes: int) -> np.ndarray:
    """Per-interval values (N, ...) on the N+1 nodes: interval n at node n, the last repeated."""
    values = np.asarray(values, float)
    if len(values) == 0:
        return np.zeros((n_nodes, *values.shape[1:]))
    return np.concatenate([values, values[-1:]])[:n_nodes]


def example_table(data: ExampleData) -> Table:
    """The exported columns of a muscle example: ``q`` (E1 only, m), ``muscle_length``,
    ``muscle_cc_length`` (m), ``muscle_force`` (N), ``muscle_activation`` (1), per node."""
    labels, units, cols = [], [], []
    if data.example == "point_mass":
        labels, units, cols = ["q"], ["m"], [data.coordinates[:, 0]]
    for key, unit in (("length", "m"), ("cc_length", "m"), ("force", "N"), ("activation", "1")):
        labels.append(f"muscle_{key}")
        units.append(unit)
        cols.append(getattr(data.muscle, key))
    return Table(data.time, labels, units, np.column_stack(cols), "SI: s, m, N; activation 1")


def export_table(data: ResultData | ExampleData) -> Table:
    """The exported columns of a result: ``<joint>_<k>`` angles (rad), ``<joint>_<k>_moment``
    torques (N m; a free joint's first three are forces ``_force`` in N),
    ``<muscle>_activation`` (1) and ``<muscle>_force`` (N), with activation dynamics also
    ``<muscle>_excitation`` and ``<muscle>_activation_state`` (1); for a muscle example the
    columns of :func:`example_table`."""
    if isinstance(data, ExampleData):
        return example_table(data)
    n = data.n_nodes
    labels, units, cols = [], [], []
    coords = _coordinates(data)
    for j in data.joints:
        a = data.angles[j.name]
        if j.name in coords and j.type == "spherical":  # an OpenSim BallJoint
            from biooc.scenario.osim_base import ball_coordinates

            values = np.array([ball_coordinates(row) for row in a])
            for k, c in enumerate(coords[j.name]):
                labels.append(c["name"])
                units.append("rad")
                cols.append(values[:, k])
            continue
        for k in range(a.shape[1]):
            c = coords.get(j.name)
            if c is not None:
                labels.append(c[k]["name"])
                cols.append((a[:, k] - c[k].get("offset", 0.0)) / c[k].get("scale", 1.0))
            else:
                labels.append(f"{j.name}_{k + 1}")
                cols.append(a[:, k])
            units.append("rad")
    for j in data.joints:
        if j.name not in data.torques:
            continue
        tau = _hold(data.torques[j.name], n)
        for k in range(tau.shape[1]):
            c = coords.get(j.name)
            if c is not None and j.type != "spherical":
                labels.append(f"{c[k]['name']}_moment")
                units.append("N m")
                cols.append(tau[:, k] * c[k].get("scale", 1.0))  # d theta / d q
                continue
            force = j.type == "free" and k < 3
            labels.append(f"{j.name}_{k + 1}_{'force' if force else 'moment'}")
            units.append("N" if force else "N m")
            cols.append(tau[:, k])
    for name, m in data.muscles.items():
        labels += [f"{name}_activation", f"{name}_force"]
        units += ["1", "N"]
        cols += [_hold(m.activation, n), _hold(m.force, n)]
        if m.has_activation_dynamics:
            labels += [f"{name}_excitation", f"{name}_activation_state"]
            units += ["1", "1"]
            cols += [_hold(m.excitation, n), np.asarray(m.activation_node, float)]
    values = np.column_stack(cols) if cols else np.zeros((n, 0))
    if any(m.has_activation_dynamics for m in data.muscles.values()):
        note = "SI: s, rad, N m, N; activations and excitations 1"
        return Table(data.time, labels, units, values, note)
    return Table(data.time, labels, units, values)


def _coordinates(data: ResultData) -> dict[str, list[dict]]:
    """Joint name -> its OpenSim coordinates (from the stored resolved scenario)."""
    joints = (data.resolved.get("model") or {}).get("joints") or []
    return {j["name"]: j["coordinates"] for j in joints if j.get("coordinates")}


def _csv_text(table: Table) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(
        ["time (s)", *(f"{lab} ({u})" for lab, u in zip(table.labels, table.units, strict=True))]
    )
    for t, row in zip(table.time, table.values, strict=True):
        writer.writerow([repr(float(t)), *(repr(float(v)) for v in row)])
    return out.getvalue()


def _sto_text(table: Table, name: str) -> str:
    lines = [
        name,
        "version=1",
        f"nRows={len(table.time)}",
        f"nColumns={len(table.labels) + 1}",
        "inDegrees=no",
        f"units={table.units_note}",
        "endheader",
        "\t".join(["time", *table.labels]),
    ]
    for t, row in zip(table.time, table.values, strict=True):
        lines.append("\t".join([repr(float(t)), *(repr(float(v)) for v in row)]))
    return "\n".join(lines) + "\n"


def read_sto(path: str | Path) -> tuple[dict[str, str], list[str], np.ndarray]:
    """Read an OpenSim Storage file: (header key=value pairs plus ``name``, column labels
    with ``time`` first, data (nRows, nColumns)).

    Raises
    ------
    ResultError
        If the header lacks ``endheader`` or the table does not match nRows/nColumns.
    """
    path = Path(path)
    lines = path.read_text().splitlines()
    try:
        end = lines.index("endheader")
    except ValueError as exc:
        msg = f"{path}: not an OpenSim Storage file (no 'endheader' line)"
        raise ResultError(msg) from exc
    header = {"name": lines[0]} if lines and "=" not in lines[0] else {}
    for line in lines[:end]:
        if "=" in line:
            key, value = line.split("=", 1)
            header[key.strip()] = value.strip()
    labels = lines[end + 1].split("\t")
    rows = [[float(x) for x in line.split("\t")] for line in lines[end + 2 :] if line.strip()]
    values = np.array(rows, float).reshape(len(rows), len(labels))
    if int(header.get("nRows", -1)) != len(rows) or int(header.get("nColumns", -1)) != len(labels):
        msg = f"{path}: nRows/nColumns do not match the table ({len(rows)} x {len(labels)})"
        raise ResultError(msg)
    return header, labels, values


def export_result(path: str | Path, fmt: str, output: str | Path | None = None) -> Path:
    """Export a result file as ``fmt`` (csv or sto) to ``output`` (default: the result's
    path with the format's suffix); returns the written path.

    Raises
    ------
    ResultError
        If the result cannot be read, or the output cannot be written.
    """
    if fmt not in FORMATS:
        msg = f"unknown export format {fmt!r}; known formats: {', '.join(FORMATS)}"
        raise ResultError(msg)
    data = load_result(path)
    out = Path(output) if output else Path(path).with_suffix(f".{fmt}")
    table = export_table(data)
    text = (
        _csv_text(table) if fmt == "csv" else _sto_text(table, f"{data.name} ({Path(path).name})")
    )
    write_atomically(out, lambda tmp: tmp.write_text(text, encoding="utf-8", newline=""))
    return out
