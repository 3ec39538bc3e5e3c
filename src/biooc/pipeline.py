"""load -> build -> solve -> write, once: the path every command takes to an optimal motion.

``biooc solve``, the tasks of ``biooc compare`` and ``biooc sweep`` and the benchmarks all go
through :class:`Pipeline`. It owns the reuse of built NLPs within a process: a transcription
(and the Ipopt solvers built on it, one per set of Ipopt options) is kept under the key of its
*structure*, i.e. everything but the numbers that are NLP parameters
(:class:`~biooc.transcription.dmocc.ParameterLayout`: criterion weights, final-point
targets, the fixed time step, the objective and momentum scales). So:

- the feasibility-first solve and the main solve share one build;
- every seed of a multi-start or a sweep on one worker shares one build;
- the criteria of ``biooc compare`` that share their constraint set are transcribed together,
  each task weighting its own criterion 1 and the others 0, so that a worker builds each
  distinct structure once;
- a sweep axis over targets or a fixed duration reuses the build as well.

Across processes, the node functions' derivatives come from the on-disk cache
(:mod:`biooc.transcription.cache`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "Pipeline",
    "Solved",
    "pipeline",
    "provenance",
    "read_previous_solve",
    "structure_key",
    "summary_line",
    "write_motion",
]


def _canonical(value) -> object:
    """A JSON-able, exact form of problem data (floats as hex: no rounding)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return [type(value).__name__] + [
            [f.name, _canonical(getattr(value, f.name))] for f in dataclasses.fields(value)
        ]
    if isinstance(value, dict):
        return [["dict"]] + [[str(k), _canonical(v)] for k, v in sorted(value.items(), key=str)]
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value, dtype=float)
        return ["array", list(a.shape), hashlib.sha256(a.tobytes()).hexdigest()]
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    if isinstance(value, (float, np.floating)):
        return float(value).hex()
    if isinstance(value, np.integer):
        return int(value)
    return [type(value).__name__, repr(value)]


def _model_hash(nodes) -> str:
    """SHA-256 of the node functions that carry the chain and the muscles."""
    h = hashlib.sha256()
    fns = [nodes.reparam, nodes.del_reduced, nodes.momentum_start, nodes.momentum_end]
    fns += [nodes.del_full] if nodes.del_full is not None else []
    fns += [nodes.angles[k] for k in sorted(nodes.angles)]
    fns += [nodes.point[k] for k in sorted(nodes.point)]
    for fn in fns:
        h.update(fn.serialize().encode())
    return h.hexdigest()


def structure_key(problem, nodes, model: str | None = None) -> str:
    """The key under which a transcription of ``problem`` is reused: the model (through its
    node functions ``nodes``, or their hash ``model``) and every problem field except the NLP
    parameters' values."""
    blob = _fields_repr(problem, skip=()) + (model or _model_hash(nodes))
    return hashlib.sha256(blob.encode()).hexdigest()


def _fields_repr(problem, skip: tuple[str, ...]) -> str:
    """The problem's fields but the model (in the node functions), ``skip`` and the NLP
    parameters' values (criterion weights, final-point targets, a fixed dt's value, the
    activation time constants)."""
    data = {}
    for f in dataclasses.fields(problem):
        if f.name in ("chain", "muscles", *skip):
            continue
        value = getattr(problem, f.name)
        if f.name == "criteria":
            value = [(c.name, _canonical(c.options)) for c in value]
        elif f.name == "final_points":
            from biooc.transcription.dmocc import circle_implied_at_end

            # the targets are parameters, but whether one lies on a circle is structure
            on_circle = [circle_implied_at_end(problem, c) for c in problem.circles]
            value = [(fp.body, _canonical(fp.point)) for fp in value] + on_circle
        elif f.name == "dt":
            value = value is not None
        elif f.name == "activation_dynamics" and value is not None:
            value = value.initial  # the time constants are NLP parameters
        data[f.name] = _canonical(value)
    return repr(sorted(data.items()))


KEPT_SETUPS = 16  # setups and node-function lookups a pipeline keeps (the latest)


def _keep(kept: dict, key, value) -> None:
    """Keep ``value`` under ``key`` in ``kept``, dropping the oldest beyond ``KEPT_SETUPS``:
    a worker running a long sweep over many resolved scenarios does not hold them all."""
    kept[key] = value
    while len(kept) > KEPT_SETUPS:
        del kept[next(iter(kept))]


@dataclass
class Solved:
    """One solve through the pipeline: the loaded scenario, its problem setup (with the
    criteria the task asked for) and the optimal motion; ``built`` says whether this solve
    constructed its transcription or reused one."""

    loaded: object
    setup: object
    motion: object
    built: bool


@dataclass
class Pipeline:
    """load -> build -> solve -> write, keeping built transcriptions by structure (see the
    module docstring). ``builds`` counts constructions per structure key."""

    transcriptions: dict = field(default_factory=dict)
    builds: dict = field(default_factory=dict)
    _nodes: dict = field(default_factory=dict)
    # problem setups by the resolved scenario's SHA-256 (build_problem reads nothing else),
    # node functions by the objects they are built from, and their model hashes: a worker's
    # next start, sweep task or criterion of the same model builds none of them again
    _setups: dict = field(default_factory=dict)
    _node_sets: dict = field(default_factory=dict)

    # -- load and build ------------------------------------------------------------------------
    def load(self, scenario: Path | str, **kw):
        """The scenario (``variant``, ``criterion``, ``overrides``, ``text``, ``steps`` as
        :func:`biooc.scenario.load.load_scenario`); errors name the file and the field."""
        from biooc.scenario.load import load_scenario

        return load_scenario(scenario, **kw)

    def build(self, loaded):
        """The problem setup of a loaded scenario; field errors found while building name
        the file too."""
        from biooc.errors import ScenarioError
        from biooc.scenario.build import build_problem

        setup = self._setups.get(loaded.sha256)
        if setup is not None:
            return setup
        try:
            setup = build_problem(loaded.spec)
        except ScenarioError as exc:
            if exc.path is None or str(exc.path).startswith(str(loaded.path)):
                raise
            msg = str(exc)[len(f"{exc.path}: ") :]
            raise ScenarioError(msg, path=f"{loaded.path}: {exc.path}") from None
        _keep(self._setups, loaded.sha256, setup)
        return setup

    # -- transcriptions ------------------------------------------------------------------------
    def transcription(self, problem):
        """The transcription of ``problem``: a kept one of the same structure, or a new one.
        Returns (transcription, built)."""
        from biooc.transcription.criteria import CRITERIA
        from biooc.transcription.dmocc import transcribe
        from biooc.transcription.nodes import NodeFunctions

        with_lam = any(CRITERIA[c.name].needs_multipliers for c in problem.criteria
                       if c.name in CRITERIA)  # fmt: skip
        nodes, model = self._node_functions(problem, with_lam, NodeFunctions)
        key = structure_key(problem, nodes, model)
        if key in self.transcriptions:
            # a view with this problem's parameter values; the NLP and its solvers are shared
            tr = self.transcriptions[key]
            view = dataclasses.replace(tr, problem=problem, p_value=tr.params.values(problem))
            return view, False
        tr = transcribe(problem, nodes=nodes)
        self.transcriptions[key] = tr
        self.builds[key] = self.builds.get(key, 0) + 1
        return tr, True

    def _node_functions(self, problem, with_lam: bool, make) -> tuple[object, str]:
        """The node functions of ``problem``'s model and their model hash: kept ones where
        the problem has the same chain and muscle objects (setups of one scenario, and
        problems replaced from them, share those) and the same control matrix, else built;
        one set per model hash."""
        control = np.asarray(problem.control_matrix(), float) if problem.n_controls else None
        matrix = None if control is None else (control.shape, control.tobytes())
        ident = (id(problem.chain), id(problem.muscles), matrix, with_lam)
        kept = self._node_sets.get(ident)
        if kept is not None and kept[0] is problem.chain and kept[1] is problem.muscles:
            return kept[2], kept[3]
        nodes = make(problem, with_lam)
        model = _model_hash(nodes)
        nodes = self._nodes.setdefault(model, nodes)  # one set of node functions per model
        # the chain and muscles are held, so that their ids are not reused by other objects
        _keep(self._node_sets, ident, (problem.chain, problem.muscles, nodes, model))
        return nodes, model

    # -- solve -----------------------------------------------------------------------------------
    def solve(
        self,
        loaded,
        setup,
        *,
        init: Path | None = None,
        seed: int | None = None,
        perturbation: float = 0.1,
        report: Callable[[int, float, float], None] | None = None,
        together: list | None = None,
    ) -> Solved:
        """Solve a built problem with the scenario's solver settings. ``together`` lists
        further criteria (``Criterion``) to transcribe alongside the problem's own at weight
        0, so that the tasks of one ``compare`` share a build."""
        from biooc.solve.driver import solve_problem, solver_options

        problem = setup.problem
        solve_setup = setup
        if together:
            own = {c.name for c in problem.criteria}
            extra = [dataclasses.replace(c, weight=0.0) for c in together if c.name not in own]
            # in one order for every task of the group, so that their structure keys agree
            union = sorted([*problem.criteria, *extra], key=lambda c: c.name)
            both = dataclasses.replace(problem, criteria=union)
            solve_setup = dataclasses.replace(setup, problem=both)
        spec, options = loaded.spec.solver, solver_options(loaded.spec)

        def run(this_setup, start, start_seed):
            from biooc.transcription.cache import COMPILE_SECONDS

            began, compiling_before = time.perf_counter(), COMPILE_SECONDS[0]
            tr, built = self.transcription(this_setup.problem)
            transcribed = time.perf_counter() - began
            motion = solve_problem(
                this_setup,
                options,
                guess=spec.initial_guess,
                init=start,
                feasibility_first=spec.feasibility_first,
                report=report,
                perturb_seed=start_seed,
                perturbation=perturbation,
                transcription=tr,
            )
            res = motion.result
            res.compilation_time_s = COMPILE_SECONDS[0] - compiling_before
            res.construction_time_s = transcribed + res.build_time_s - res.compilation_time_s
            return motion, built

        previous = None if init is None else read_previous_solve(init)
        first = None
        if (
            previous is None
            and spec.continuation == "activation_dynamics"
            and problem.has_activation_dynamics
        ):
            # continuation: the start solves the problem without the dynamics first, and the
            # problem with them starts from that optimum (README "Activation dynamics"); the
            # perturbation goes into the first solve
            relaxed = without_activation_dynamics(solve_setup.problem)
            first, built_first = run(dataclasses.replace(solve_setup, problem=relaxed), None, seed)
            previous, seed = _previous_from_motion(first), None
        motion, built = run(solve_setup, previous, seed)
        if first is not None:
            r = first.result
            motion.guess = (
                f"{first.guess}; solved without activation dynamics ({r.status}, "
                f"{r.iterations} iterations, {r.wall_time_s:.1f} s, objective "
                f"{r.objective:.6g}), then with them from that optimum"
            )
            # the continuation's cost is both solves': iterations and times add up
            motion.result.iterations += r.iterations
            motion.result.wall_time_s += r.wall_time_s
            motion.result.nlp_function_time_s += r.nlp_function_time_s
            motion.result.construction_time_s += r.construction_time_s
            motion.result.compilation_time_s += r.compilation_time_s
            motion.trajectory.wall_time_s = motion.result.wall_time_s
            built = built or built_first
        if solve_setup is not setup:
            motion.problem = problem
            motion.result.terms = {
                k: v for k, v in motion.result.terms.items()
                if any(k == c or k.startswith(f"{c}_") for c in own)
            }  # fmt: skip
        return Solved(loaded, setup, motion, built)

    def together(self, loaded_for, criteria: list[str], own: str | None):
        """The criteria of ``criteria`` whose problems share ``own``'s structure but for the
        objective (each built with its own overrides, as ``loaded_for(name)`` loads it)."""
        if own is None:
            return []
        base = self.build(loaded_for(own))
        base_key = _without_criteria_key(base.problem)
        out = []
        for name in criteria:
            if name == own:
                continue
            other = self.build(loaded_for(name)).problem
            if _without_criteria_key(other) == base_key:
                out.extend(other.criteria)
        return out

    # -- write -----------------------------------------------------------------------------------
    def write(self, out: Path, solved: Solved, provenance: dict | None = None) -> Path:
        """Write the result atomically (see :func:`biooc.results.hdf5.write_result`)."""
        from biooc.results.hdf5 import optimal_control_writer, write_result
        from biooc.results.stored import Kind

        setup, motion, loaded = solved.setup, solved.motion, solved.loaded
        return write_result(
            out,
            loaded=loaded,
            chain=setup.problem.chain,
            traj=motion.trajectory,
            diag=motion.diagnostics,
            kind=Kind.OPTIMAL_CONTROL,
            actuated=set(setup.problem.actuated),
            extra=optimal_control_writer(motion, provenance or {}),
        )


EXCITATION_CRITERIA = {"excitation": "activation", "excitation_change": "activation_change"}
"""The criterion on activations that each criterion on excitations becomes without the
activation dynamics, where excitations and activations are one control."""


def without_activation_dynamics(problem):
    """``problem`` with the activations as controls: its activation dynamics dropped and its
    criteria on excitations acting on the activations (same weights and options; equal
    criteria merged, their weights added)."""
    merged: dict = {}
    for c in problem.criteria:
        c = dataclasses.replace(c, name=EXCITATION_CRITERIA.get(c.name, c.name))
        key = (c.name, repr(sorted(c.options.items())))
        if key in merged:
            c = dataclasses.replace(c, weight=merged[key].weight + c.weight)
        merged[key] = c
    return dataclasses.replace(problem, activation_dynamics=None, criteria=list(merged.values()))


def _previous_from_motion(motion):
    """A solved motion as the start of the next solve of a continuation (its configurations,
    times, joint controls and interval activations; no NLP point: the NLPs differ)."""
    from biooc.solve.driver import PreviousSolve

    muscles = motion.muscles or {}
    return PreviousSolve(
        path=Path("the solve without activation dynamics"),
        q=motion.trajectory.q,
        time=motion.trajectory.time,
        controls=motion.controls,
        activations={name: np.asarray(m["activation"]) for name, m in muscles.items()},
    )


def _without_criteria_key(problem) -> str:
    """The problem's fields but its criteria (whether they lift the multipliers counts):
    criteria with equal keys can be transcribed together."""
    from biooc.transcription.criteria import CRITERIA

    lam = any(CRITERIA[c.name].needs_multipliers for c in problem.criteria if c.name in CRITERIA)
    blob = _fields_repr(problem, skip=("criteria",)) + str(lam)
    return hashlib.sha256(blob.encode()).hexdigest()


_PIPELINE: Pipeline | None = None


def pipeline() -> Pipeline:
    """This process's pipeline (a sweep worker keeps it from task to task)."""
    global _PIPELINE
    if _PIPELINE is None:
        _PIPELINE = Pipeline()
    return _PIPELINE


def provenance(loaded, setup) -> dict:
    import casadi

    from biooc import __version__
    from biooc.solve.ipopt import ipopt_version

    return {
        "biooc_version": __version__,
        "casadi_version": casadi.__version__,
        "ipopt_version": ipopt_version(),
        "linear_solver": loaded.spec.solver.linear_solver,
        "scenario_sha256": loaded.sha256,
        "numpy_version": np.__version__,
        "package_versions": _package_versions(),
        "python_version": platform.python_version(),
        "platform": platform.platform(),
        "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE", ""),
    }


@functools.cache
def _package_versions() -> str:
    """JSON {distribution: version} of biooc's runtime dependencies as installed: the
    versions that actually ran (compare constraints.txt); read once per process."""
    import json
    import re
    from importlib import metadata

    names = ["biooc"]
    for req in metadata.requires("biooc") or []:
        if "extra ==" not in req:
            names.append(re.split(r"[ <>=!~;\[]", req, maxsplit=1)[0])
    versions = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return json.dumps(versions, sort_keys=True)


def read_previous_solve(path: Path):
    """A previous result file as the start of a solve (``--init``): a
    :class:`~biooc.solve.driver.PreviousSolve`.

    Raises
    ------
    ResultError
        If the file cannot be read (:func:`biooc.results.read.read_result`) or is not a
        result of the director chain (a muscle example).
    """
    from biooc.errors import ResultError
    from biooc.results.read import read_result
    from biooc.solve.driver import PreviousSolve

    stored = read_result(path)
    if not stored.is_director:
        msg = f"{path}: a {stored.kind} result has no director trajectory to start from"
        raise ResultError(msg)
    solver = stored.solver
    return PreviousSolve(
        path=path,
        q=stored.q,
        time=stored.time,
        controls=stored.controls,
        x=None if solver is None else solver.x,
        lam_x=None if solver is None else solver.lam_x,
        lam_g=None if solver is None else solver.lam_g,
        activations=stored.activations,
        excitations=stored.excitations,
    )


def write_motion(out: Path, loaded, setup, motion) -> Path:
    """Write an optimal control result atomically."""
    solved = Solved(loaded, setup, motion, built=False)
    return pipeline().write(out, solved, provenance(loaded, setup))


def summary_line(name: str, motion) -> str:
    res, d = motion.result, motion.diagnostics
    L = max(np.abs(d.angular_momentum).max(), 1e-300)
    return (
        f"{name}: {res.status} after {res.iterations} iterations in {res.wall_time_s:.2f} s; "
        f"objective {res.objective:.6g}; constraint violation {res.constraint_violation:.1e}; "
        f"final point error {motion.final_point_error:.1e} m, final momentum "
        f"{motion.final_momentum:.1e} N s; max |g| {d.max_constraint_residual:.1e}, momentum "
        f"residual {d.max_momentum_residual / L:.1e} rel.; constraints on the stored "
        f"trajectory: " + ", ".join(f"{k} {v:.1e}" for k, v in motion.recovered_violations.items())
    )
