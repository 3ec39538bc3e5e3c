"""The one reader of result files: a file of any kind read into a typed
:class:`~biooc.results.stored.StoredResult`.

:mod:`biooc.results.hdf5` (and :mod:`biooc.results.example_hdf5`) write the layout their
docstrings describe; this module is the only code that reads it, so the string keys of the
layout stay inside ``results/``. Every consumer (``check``, ``report``, ``export``, ``solve
--init``, the sweep's resume, the results table) works on the dataclasses of
:mod:`biooc.results.stored`.

:func:`read_result` validates before it reads: the file exists, starts with the HDF5
signature, opens, carries the root attribute ``kind`` (a
:class:`~biooc.results.stored.Kind`) and, with ``sound`` (the default), passes
:func:`biooc.results.sound.unsound_reasons`. Any failure, a missing dataset or attribute
while reading included, is one :class:`~biooc.errors.ResultError` whose message is one line
naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from biooc.errors import ResultError
from biooc.results.stored import (
    Kind,
    Provenance,
    StoredDiagnostics,
    StoredExampleMuscle,
    StoredJoint,
    StoredJointSpec,
    StoredModel,
    StoredMuscle,
    StoredResult,
    StoredScenario,
    StoredSolver,
    StoredSweep,
)

_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


# ------------------------------------------------------------------------------ opening


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _attrs(obj) -> dict[str, Any]:
    """The attributes of an HDF5 object, text decoded."""
    return {k: (_text(v) if isinstance(v, (str, bytes)) else v) for k, v in obj.attrs.items()}


def _column(ds) -> np.ndarray:
    """A dataset as array; text (bytes) as an object array of str."""
    a = np.asarray(ds)
    if a.dtype.kind in "SO":
        return np.array([_text(v) for v in a.ravel()], dtype=object).reshape(a.shape)
    return a


def _get(group, key: str):
    """``group[key]``; a missing object raises KeyError naming its full path."""
    if key not in group:
        raise KeyError(f"missing {group.name.rstrip('/')}/{key}".replace(" /", " "))
    return group[key]


def _attr(obj, key: str):
    if key not in obj.attrs:
        where = obj.name.strip("/")
        raise KeyError(f"missing attribute {key}" + (f" of {where}" if where else ""))
    return obj.attrs[key]


def _array(group, key: str, shape: tuple = ()) -> np.ndarray:
    """A dataset as float array, checked against the expected leading shape."""
    a = np.asarray(_get(group, key), float)
    if a.shape[: len(shape)] != shape:
        msg = f"{group.name.rstrip('/')}/{key} has shape {a.shape}, expected {shape}".lstrip("/")
        raise ValueError(msg)
    return a


def _open(path: Path):
    """The file opened read-only after the checks every reader needs; returns (h5py file,
    Kind). The caller closes the file."""
    import h5py

    if not path.exists():
        msg = f"{path}: no such result file"
        raise ResultError(msg)
    if not path.is_file():
        msg = f"{path}: not a file"
        raise ResultError(msg)
    try:
        with path.open("rb") as fh:
            head = fh.read(len(_HDF5_SIGNATURE))
    except OSError as exc:
        msg = f"{path}: cannot read ({exc.strerror or exc})"
        raise ResultError(msg) from exc
    if head != _HDF5_SIGNATURE:
        what = "empty file" if not head else "not an HDF5 file (no HDF5 signature)"
        msg = f"{path}: {what}; expected a biooc result (.h5)"
        raise ResultError(msg)
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        detail = " ".join(str(exc).split())
        msg = f"{path}: truncated or corrupt HDF5 file ({detail})"
        raise ResultError(msg) from exc
    try:
        kind = f.attrs.get("kind")
    except OSError as exc:
        f.close()
        msg = f"{path}: corrupt HDF5 file ({' '.join(str(exc).split())})"
        raise ResultError(msg) from exc
    if kind is None:
        f.close()
        msg = f"{path}: not a biooc result (root attribute 'kind' missing)"
        raise ResultError(msg)
    try:
        return f, Kind(_text(kind))
    except ValueError:
        f.close()
        known = ", ".join(k.value for k in Kind)
        msg = f"{path}: not a biooc result of a known kind ({_text(kind)!r}; known: {known})"
        raise ResultError(msg) from None


def _reasons(f, kind: Kind) -> list[str]:
    from biooc.results.sound import unsound_reasons

    may_be_nan = EXAMPLE_MAY_BE_NAN if kind is Kind.MUSCLE_EXAMPLE else frozenset()
    try:
        return unsound_reasons(f, may_be_nan=may_be_nan)
    except (OSError, KeyError) as exc:
        return [f"cannot be read ({' '.join(str(exc).split())})"]


def _damaged(path: Path, exc: BaseException) -> ResultError:
    detail = " ".join(str(exc.args[0] if exc.args else exc).split())
    if isinstance(exc, OSError):
        return ResultError(f"{path}: corrupt biooc result ({detail})")
    if isinstance(exc, KeyError):
        return ResultError(f"{path}: incomplete biooc result ({detail})")
    return ResultError(f"{path}: unreadable biooc result ({detail})")


def read_unsound_reasons(path: str | Path) -> list[str]:
    """Why the result file ``path`` is not sound (:func:`biooc.results.sound.
    unsound_reasons`); empty when it is. ``biooc check`` reports each as a problem.

    Raises
    ------
    ResultError
        If it is missing, not HDF5, truncated or corrupt, or not a biooc result.
    """
    path = Path(path)
    f, kind = _open(path)
    with f:
        return _reasons(f, kind)


def read_result(path: str | Path, *, sound: bool = True, arrays: bool = True) -> StoredResult:
    """Read a result file of any :class:`Kind`.

    With ``sound`` (the default) the file must pass :func:`biooc.results.sound.
    unsound_reasons` (finite, shapes consistent with ``time``, datasets within the budget).
    Without ``arrays`` only the attributes, the scenario and ``time`` are read (the
    trajectory fields stay empty): for a table of many files or the sweep's resume.

    Raises
    ------
    ResultError
        If it is missing, a directory, not HDF5 (judged by its first bytes), truncated or
        corrupt, not a result of biooc, (``sound``) not sound, or lacks a dataset or
        attribute of its layout. The message is one line naming the file.
    """
    path = Path(path)
    f, kind = _open(path)
    with f:
        if sound:
            reasons = _reasons(f, kind)
            if reasons:
                more = (
                    f" (and {len(reasons) - 1} more; biooc check lists them)"
                    if len(reasons) > 1
                    else ""
                )
                msg = f"{path}: unsound result: {reasons[0]}{more}"
                raise ResultError(msg)
        try:
            return _read(path, f, kind, arrays)
        except (OSError, KeyError, ValueError, TypeError) as exc:
            raise _damaged(path, exc) from exc


def _read(path: Path, f, kind: Kind, arrays: bool) -> StoredResult:
    d = _get(f, "diagnostics")
    diagnostics_attrs = _diagnostics_attrs(d)
    sc = _get(f, "scenario")
    scenario = StoredScenario(
        text=_text(sc[()]),
        resolved=_text(sc.attrs.get("resolved", "")),
        sha256=_text(sc.attrs.get("sha256", "")),
        variant=_text(sc.attrs.get("variant", "")),
        source=_text(sc.attrs.get("source", "")),
    )
    provenance = Provenance(
        biooc_version=_text(f.attrs.get("biooc_version", "")),
        scenario_name=_text(f.attrs.get("scenario_name", path.stem)),
        created=_text(f.attrs.get("created", "")),
        integrator=_text(f.attrs.get("integrator", "")),
        example=_text(_attr(f, "example")) if kind is Kind.MUSCLE_EXAMPLE else "",
    )
    time = np.asarray(_get(f, "time"), float)
    out = StoredResult(
        path=path,
        kind=kind,
        provenance=provenance,
        scenario=scenario,
        time=time,
        diagnostics=StoredDiagnostics(**diagnostics_attrs),
    )
    if "solver" in f:
        out.solver = StoredSolver(attrs=_attrs(f["solver"]))
    if "sweep" in f:
        out.sweep = _read_sweep(f["sweep"])
    if not arrays:
        return out
    if kind is Kind.MUSCLE_EXAMPLE:
        _read_example(f, out)
    else:
        _read_director(f, out)
    return out


_DIAGNOSTICS_NUMBERS = (
    "max_constraint_residual",
    "max_momentum_residual",
    "wall_time_s",
    "steps_per_second",
    "final_point_error",
    "final_momentum",
    "max_abs_energy_error",
)
"""The numeric attributes of the ``diagnostics`` group (each optional)."""

_DIRECTOR_DIAGNOSTICS = (
    "energy_kinetic",
    "energy_potential",
    "energy_total",
    "angular_momentum",
    "momentum_residual",
    "constraint_residual",
    "newton_iterations",
)
"""The datasets of the ``diagnostics`` group of a director result (each optional)."""


def _diagnostics_attrs(d) -> dict[str, Any]:
    """The attributes of the ``diagnostics`` group as :class:`StoredDiagnostics` fields."""
    out: dict[str, Any] = {k: float(d.attrs[k]) for k in _DIAGNOSTICS_NUMBERS if k in d.attrs}
    if "constraint_violation_by_block" in d.attrs:
        out["constraint_violation_by_block"] = _text(d.attrs["constraint_violation_by_block"])
    return out


def _read_sweep(g) -> StoredSweep:
    a = g.attrs
    return StoredSweep(
        task_key=_text(_attr(g, "task_key")),
        task=json.loads(_text(a.get("task", "{}"))),
        cell=_text(a.get("cell", "")),
        seed=int(a.get("seed", 0)),
        perturbation=float(a.get("perturbation", 0.0)),
        values=json.loads(_text(_attr(g, "values"))),
        metrics=json.loads(_text(_attr(g, "metrics"))),
        summary=_text(_attr(g, "summary")),
        worker=_text(_attr(g, "worker")),
    )


def _joint_spec(entry: dict) -> StoredJointSpec:
    """A ``model/joints`` entry as a :class:`StoredJointSpec`."""
    try:
        return StoredJointSpec(
            name=entry["name"],
            type=entry["type"],
            parent=entry["parent"],
            child=entry["child"],
            point_parent_m=entry["point_parent_m"],
            point_child_m=entry["point_child_m"],
            formulation=entry["formulation"],
            n_dof=int(entry["n_dof"]),
            axis=entry.get("axis"),
            axes=entry.get("axes"),
        )
    except (KeyError, TypeError) as exc:
        raise KeyError(f"missing {exc} of a model/joints entry") from None


def _read_director(f, out: StoredResult) -> None:
    d = f["diagnostics"]
    out.diagnostics = StoredDiagnostics(
        **{k: np.asarray(d[k]) for k in _DIRECTOR_DIAGNOSTICS if k in d},
        **_diagnostics_attrs(d),
    )
    m = _get(f, "model")
    joints = [_joint_spec(j) for j in json.loads(_text(_get(m, "joints")[()]))]
    out.model = StoredModel(
        bodies=[_text(b) for b in _get(m, "bodies")[()]],
        mass=np.asarray(_get(m, "mass"), float),
        inertia=np.asarray(_get(m, "inertia"), float),
        gravity=np.asarray(_get(m, "gravity"), float),
        reference_point=np.asarray(_get(m, "reference_point"), float),
        joints=joints,
    )
    out.q = np.asarray(_get(f, "q"), float)
    out.p = np.asarray(_get(f, "p"), float)
    out.multipliers = np.asarray(_get(f, "multipliers"), float)
    bodies = _get(f, "bodies")
    out.com = {name: np.asarray(_get(g, "com"), float) for name, g in bodies.items()}
    jg = _get(f, "joints")
    for j in joints:
        g = _get(jg, j.name)

        def optional(key: str, g=g) -> np.ndarray | None:
            return np.asarray(g[key], float) if key in g else None

        reaction = optional("reaction_force")
        out.joints[j.name] = StoredJoint(
            name=j.name,
            type=_text(g.attrs.get("type", j.type)),
            angle=np.asarray(_get(g, "angle"), float),
            torque=optional("torque"),
            reaction_force=reaction,
            reaction_torque=None
            if reaction is None
            else np.asarray(_get(g, "reaction_torque"), float),
        )
    if "controls" in f:
        c = f["controls"]
        out.controls = np.asarray(_get(c, "tau"), float)
        out.control_joints = json.loads(_text(c.attrs.get("joints", "{}")))
    if "time_step" in f:
        out.time_step = float(f["time_step"][()])
    if "muscles" in f:
        out.muscles = {name: _read_muscle(g) for name, g in f["muscles"].items()}
    if "solver" in f:
        s = f["solver"]

        def vector(key: str) -> np.ndarray | None:
            return np.asarray(s[key]) if key in s else None

        starts, starts_attrs = {}, {}
        if "starts" in s:
            starts = {k: _column(v) for k, v in s["starts"].items()}
            starts_attrs = _attrs(s["starts"])
        out.solver = StoredSolver(
            attrs=_attrs(s),
            x=vector("x"),
            lam_x=vector("lam_x"),
            lam_g=vector("lam_g"),
            starts=starts,
            starts_attrs=starts_attrs,
        )


_MUSCLE_SERIES = (
    "activation",
    "force",
    "velocity",
    "fl",
    "fv",
    "length",
    "direction_origin",
    "direction_insertion",
    "path_kind",
)
"""The datasets of ``muscles/<m>``, each required."""
_ACTIVATION_DYNAMICS_SERIES = ("excitation", "activation_node")


def _read_muscle(g) -> StoredMuscle:
    """``muscles/<m>``; the activation dynamics series only where stored."""
    series = {k: np.asarray(_get(g, k), float) for k in _MUSCLE_SERIES if k != "path_kind"}
    series["path_kind"] = np.asarray(_get(g, "path_kind"))
    series.update({k: np.asarray(g[k], float) for k in _ACTIVATION_DYNAMICS_SERIES if k in g})
    return StoredMuscle(**series)


EXAMPLE_MUSCLE_KEYS = ("length", "cc_length", "force", "activation")
"""The per-node series of the ``muscle`` group of a muscle example result."""

EXAMPLE_MAY_BE_NAN = frozenset(
    {"diagnostics/energy_error_state", "diagnostics/energy_error_percent"}
)
"""Datasets of a muscle example whose NaN entries mean "undefined here" by design: the
energy error against the work as a state (none for the variational integrator) and Eerr
(6.16), where the work is 0."""

_EXAMPLE_PER_STEP = ("muscle_work", "energy_error", "energy_error_percent", "energy_error_state")


def _read_example(f, out: StoredResult) -> None:
    time = out.time
    if time.ndim != 1 or len(time) < 2:
        msg = f"time has shape {time.shape}, expected at least two nodes"
        raise ValueError(msg)
    nodes, steps = (len(time),), (len(time) - 1,)
    coordinates = _array(f, "coordinates", nodes)
    out.coordinates = coordinates.reshape(len(time), -1)
    m = _get(f, "muscle")
    out.muscle = StoredExampleMuscle(**{k: _array(m, k, nodes) for k in EXAMPLE_MUSCLE_KEYS})
    d = f["diagnostics"]
    diag = {"energy_total": _array(d, "energy_total", nodes)}
    diag.update({k: _array(d, k, steps) for k in _EXAMPLE_PER_STEP})
    if "angular_momentum" in d:
        L = _array(d, "angular_momentum", nodes)
        diag["angular_momentum"] = L.reshape(len(time), 3)
        diag["angular_momentum_error"] = _array(d, "angular_momentum_error", steps).reshape(
            len(time) - 1, 3
        )
    out.diagnostics = StoredDiagnostics(**diag, **_diagnostics_attrs(d))
