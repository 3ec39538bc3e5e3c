"""Sweep tasks: one solve as plain data, and the worker function that runs it.

CasADi objects do not pickle, so a :class:`Task` carries only what a worker on another
machine needs to rebuild the problem (the scenario's text, overrides, criterion, N, seed),
and :func:`run_task` returns a :class:`TaskOutcome` of plain data: status, objective,
iterations, times, the error message of a failed task and the bytes of the result file,
which the client writes (see :mod:`biooc.sweep.runner`).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import socket
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Task", "TaskOutcome", "expand_sweep", "run_task"]


@dataclass(frozen=True)
class Task:
    """One solve of a sweep.

    Attributes
    ----------
    scenario_path : the scenario file (names it in messages and in the result).
    scenario_text : its YAML text (workers need no shared file system).
    variant, criterion : applied as ``biooc solve --variant/--criterion`` (None: none).
    nodes : N (None: the scenario's ``problem.steps``).
    overrides : (field path, value) pairs set before validation.
    seed : multi-start seed; 0 is the unperturbed initial guess.
    perturbation : size of the seeded perturbation (fraction of the joint ranges, bounds).
    cell : the grid cell (everything but the seed); the best result per cell is kept.
    filename : the result file, relative to the sweep's output directory.
    evaluate : criteria to evaluate on the result (``biooc compare``).
    """

    scenario_path: str
    scenario_text: str
    variant: str | None = None
    criterion: str | None = None
    nodes: int | None = None
    overrides: tuple[tuple[str, Any], ...] = ()
    seed: int = 0
    perturbation: float = 0.1
    cell: str = ""
    filename: str = ""
    evaluate: tuple[str, ...] = ()

    def inputs(self) -> dict[str, Any]:
        """Everything that determines the result file (not where it goes, nor the directory
        the scenario was given from: a rerun from elsewhere still resumes)."""
        return {
            "scenario": Path(self.scenario_path).name,
            "scenario_sha256": hashlib.sha256(self.scenario_text.encode()).hexdigest(),
            "variant": self.variant,
            "criterion": self.criterion,
            "nodes": self.nodes,
            "overrides": [list(kv) for kv in self.overrides],
            "seed": self.seed,
            "perturbation": self.perturbation,
        }

    @property
    def key(self) -> str:
        """SHA-256 of :meth:`inputs`: a result file belongs to this task when it stores it."""
        blob = json.dumps(self.inputs(), sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(blob.encode()).hexdigest()

    @property
    def name(self) -> str:
        """Short name for progress lines and the summary."""
        return Path(self.filename).stem


@dataclass
class TaskOutcome:
    """What a worker returns: plain data only.

    Attributes
    ----------
    key, name : the task's. status : Ipopt's return status, or ``error`` when no solve
    finished (the message is in ``error``). success : Ipopt succeeded. objective : the
    optimum (unit of the criterion). iterations : Ipopt's. wall_time_s : Ipopt's wall time,
    s. task_time_s : the whole task on the worker (load, build, solve, write), s.
    result : bytes of the HDF5 result (None once the client has written it).
    values : criteria evaluated on the result. metrics : further numbers (log spiral RMS, m).
    summary : one line as ``biooc solve`` prints it. worker : host:pid. resumed : read
    from an existing result instead of solved. built : this task constructed its NLP (False:
    it reused the build of an earlier task of the same structure on its worker).
    """

    key: str
    name: str
    status: str = "error"
    success: bool = False
    objective: float | None = None
    iterations: int | None = None
    wall_time_s: float | None = None
    task_time_s: float | None = None
    error: str = ""
    result: bytes | None = None
    values: dict[str, float] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)
    summary: str = ""
    worker: str = ""
    resumed: bool = False
    built: bool = False


def _grid_label(task_parts: dict[str, Any]) -> str:
    blob = json.dumps(task_parts, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:8]


def expand_sweep(spec) -> list[Task]:
    """All tasks of a :class:`~biooc.sweep.spec.SweepSpec`: scenarios x criteria x nodes x
    parameter values x seeds, in that order (the last varies fastest)."""
    f = spec.file
    fields = list(f.parameters)
    combos = list(itertools.product(*(f.parameters[k] for k in fields)))
    tasks = []
    for (scenario, text), criterion, nodes, combo in itertools.product(
        spec.scenarios, spec.criteria, spec.nodes, combos
    ):
        overrides = tuple(zip(fields, combo, strict=True))
        label = "-".join(
            str(x)
            for x in (Path(scenario).stem, f.variant, criterion, f"n{nodes}" if nodes else None)
            if x
        )
        if overrides:
            label += "-p" + _grid_label({"overrides": overrides})
        for seed in spec.seeds:
            tasks.append(
                Task(
                    scenario_path=scenario,
                    scenario_text=text,
                    variant=f.variant,
                    criterion=criterion,
                    nodes=nodes,
                    overrides=overrides,
                    seed=seed,
                    perturbation=f.perturbation,
                    cell=label,
                    filename=f"tasks/{label}-s{seed}.h5",
                )
            )
    return tasks


def run_task(task: Task) -> TaskOutcome:
    """Load, build, solve and write one task on a worker; never raises for a failing task.

    Returns
    -------
    TaskOutcome
        With ``result`` the HDF5 file's bytes (written by
        :func:`biooc.results.hdf5.write_result` into a private temporary directory, with a
        ``sweep`` group storing the task's key and inputs), or ``status == "error"`` and the
        message when the scenario is invalid or the solve raised.
    """
    start = time.perf_counter()
    out = TaskOutcome(key=task.key, name=task.name, worker=f"{socket.gethostname()}:{os.getpid()}")
    try:
        _solve_into(task, out)
    except Exception as exc:  # a failing task is data, whatever failed
        from biooc.errors import BioocError

        out.status, out.success = "error", False
        out.error = str(exc) if isinstance(exc, BioocError) else f"{type(exc).__name__}: {exc}"
        if task.overrides:
            given = ", ".join(f"{k} = {json.dumps(v)}" for k, v in task.overrides)
            out.error += f" (the sweep sets {given})"
        out.error = " ".join(out.error.split())
    out.task_time_s = time.perf_counter() - start
    return out


def _solve_into(task: Task, out: TaskOutcome) -> None:
    import tempfile

    import numpy as np

    from biooc.pipeline import pipeline, summary_line, write_motion
    from biooc.results.hdf5 import add_sweep_group
    from biooc.scenario.load import load_scenario

    pipe = pipeline()  # kept by the worker from task to task: builds are reused

    def load(criterion):
        return pipe.load(
            task.scenario_path,
            variant=task.variant,
            criterion=criterion,
            overrides=dict(task.overrides) or None,
            text=task.scenario_text,
            steps=task.nodes,
        )

    loaded = load(task.criterion)
    if loaded.spec.problem is None:
        from biooc.errors import ScenarioError

        msg = "the scenario has no 'problem' section to solve"
        raise ScenarioError(msg, path=task.scenario_path)
    setup = pipe.build(loaded)
    # compare: the evaluated criteria that share this one's constraint set are transcribed
    # with it (at weight 0), so that one build serves them all on this worker
    together = pipe.together(load, list(task.evaluate), task.criterion)
    solved = pipe.solve(
        loaded, setup, seed=task.seed, perturbation=task.perturbation, together=together
    )
    motion = solved.motion
    out.built = solved.built
    res = motion.result
    out.status, out.success = res.status, bool(res.success)
    out.objective, out.iterations, out.wall_time_s = res.objective, res.iterations, res.wall_time_s
    if task.evaluate:
        from biooc.solve.evaluate import criteria_values
        from biooc.transcription.problem import Criterion

        # options as the scenario itself sets them, not as one criterion's override does
        base = load_scenario(
            task.scenario_path,
            variant=task.variant,
            overrides=dict(task.overrides) or None,
            text=task.scenario_text,
        ).spec.problem
        evaluated = [Criterion(c, 1.0, base.options_for(c)) for c in task.evaluate]
        out.values = criteria_values(motion, evaluated)
    spiral = loaded.spec.problem.log_spiral
    if spiral is not None:
        from biooc.solve.evaluate import log_spiral_rms

        pts = setup.problem.chain.body_point_numeric(motion.trajectory.q, spiral.body, spiral.point)
        out.metrics["log_spiral_rms_m"] = log_spiral_rms(
            pts, np.asarray(spiral.center), np.asarray(spiral.normal)
        )
    out.summary = summary_line(task.name, motion)
    with tempfile.TemporaryDirectory(prefix="biooc-task-") as tmp:
        path = Path(tmp) / "result.h5"
        write_motion(path, loaded, setup, motion)
        add_sweep_group(
            path,
            task_key=task.key,
            task=task.inputs(),
            cell=task.cell,
            seed=task.seed,
            perturbation=task.perturbation,
            values=out.values,
            metrics=out.metrics,
            summary=out.summary,
            worker=out.worker,
        )
        out.result = path.read_bytes()


def outcome_from_file(task: Task, path: Path) -> TaskOutcome | None:
    """The outcome stored in an existing result of ``task``, or None when the file is
    missing, unreadable, unsound, incomplete or belongs to another task (then the task
    runs)."""
    from biooc.errors import ResultError
    from biooc.results.read import read_result

    if not path.is_file():
        return None
    try:
        stored = read_result(path)  # NaN in q, a broken shape: unsound, solve it again
    except ResultError:
        return None
    g, solver = stored.sweep, stored.solver
    if g is None or solver is None or stored.q is None or g.task_key != task.key:
        return None
    try:
        return TaskOutcome(
            key=task.key,
            name=task.name,
            status=solver.status,
            success=solver.success,
            objective=solver.objective,
            iterations=solver.iterations,
            wall_time_s=solver.wall_time_s,
            values=g.values,
            metrics=g.metrics,
            summary=g.summary,
            worker=g.worker,
            resumed=True,
        )
    except (KeyError, ValueError):
        return None


def outcome_dict(out: TaskOutcome) -> dict[str, Any]:
    """The outcome without the result bytes."""
    d = asdict(out)
    d.pop("result")
    return d
