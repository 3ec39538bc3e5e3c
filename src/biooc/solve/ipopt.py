"""Solve a DMOCC transcription with Ipopt (casadi.nlpsol), exact Hessian, MUMPS.

Non-convergence is a result, not an exception: :class:`SolverResult` carries Ipopt's return
status and whether it counts as success.

Ctrl-C: inside :func:`stop_on_interrupt` SIGINT only sets a flag; the iteration callback that
every solve installs returns "stop" when the flag is set, so Ipopt ends cleanly at its next
iteration (status ``interrupted``) instead of being torn down mid-factorisation, and every
later solve in the block stops at its first iteration.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import signal
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from biooc.errors import InterruptError
from biooc.transcription.dmocc import Transcription

SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
INTERRUPTED = "interrupted"
"""Status of a solve stopped by SIGINT (Ctrl-C)."""


@dataclass
class InterruptState:
    """Whether SIGINT arrived while :func:`stop_on_interrupt` was active, and whether Ipopt
    is running (then SIGINT waits for the iteration callback; otherwise it raises)."""

    requested: bool = False
    solving: bool = False


_interrupt = InterruptState()  # the state the iteration callbacks look at


@contextlib.contextmanager
def stop_on_interrupt():
    """Within the block, SIGINT (or SIGTERM) during an Ipopt solve sets ``requested``
    instead of raising, and every :func:`solve_nlp` stops Ipopt at its next iteration
    (status ``interrupted``); outside Ipopt (building the transcription) it raises
    :class:`InterruptError` at once, and :mod:`biooc.interrupts` ends the process within a
    second if that exception is lost in a CasADi call.

    Yields the block's :class:`InterruptState` (it keeps its value after the block); the
    previous SIGINT handler is restored on exit. Outside the main thread, where Python
    cannot install signal handlers, SIGINT keeps its previous behaviour.
    """
    global _interrupt
    state = InterruptState()
    _interrupt = state
    previous = None
    if threading.current_thread() is threading.main_thread():
        from biooc import interrupts

        def handler(signum, frame) -> None:
            interrupts.note(signum)
            state.requested = True
            if state.solving:  # the iteration callback stops Ipopt: in hand
                interrupts.acknowledge()
                return
            if interrupts.deferring():  # raised at the end of the deferred block
                return
            msg = "interrupted before Ipopt started; nothing was written"
            raise InterruptError(msg)

        previous = {s: signal.signal(s, handler) for s in interrupts.SIGNALS}
    try:
        yield state
    finally:
        for s, h in (previous or {}).items():
            signal.signal(s, h)
        _interrupt = InterruptState()


@dataclass
class SolverOptions:
    """Ipopt settings; ``extra`` passes any further Ipopt option verbatim."""

    tol: float = 1e-8
    max_iter: int = 3000
    hessian: str = "exact"  # or "limited-memory"
    linear_solver: str = "mumps"
    print_level: int = 0
    extra: dict = field(default_factory=dict)

    def ipopt_options(self) -> dict:
        opts = {
            "tol": self.tol,
            "max_iter": self.max_iter,
            "hessian_approximation": self.hessian,
            "linear_solver": self.linear_solver,
            "print_level": self.print_level,
            "sb": "yes",
            "mu_strategy": "adaptive",
            # the equations of motion are scaled to order one (momentum_scale); hold them
            # 1000x tighter than the optimality tolerance so that the discrete momentum
            # balance of every optimum holds to ~1e-10 relative
            "constr_viol_tol": 1e-3 * self.tol,
            # inequalities (joint limits, torque bounds) hold exactly, not relaxed by 1e-8,
            # which would stop the tight constraint tolerance above from being met
            "bound_relax_factor": 0.0,
        }
        opts.update(self.extra)
        return opts


@dataclass
class SolverResult:
    """Outcome of one NLP solve.

    Attributes
    ----------
    status : Ipopt's return status. success : status in SUCCESS_STATUSES.
    x : the final decision vector. objective : its objective value.
    terms : criterion name -> value at x. constraint_violation : max bound violation of g.
    iterations, wall_time_s, nlp_function_time_s : from CasADi's stats.
    options : every Ipopt option used.
    """

    status: str
    success: bool
    x: np.ndarray
    objective: float
    terms: dict[str, float]
    constraint_violation: float
    block_violations: dict[str, float]
    iterations: int
    wall_time_s: float
    nlp_function_time_s: float
    options: dict
    g: np.ndarray
    lam_x: np.ndarray | None = None  # Ipopt's bound multipliers at x
    lam_g: np.ndarray | None = None  # Ipopt's constraint multipliers (scaled g)
    build_time_s: float = 0.0  # building the Ipopt solver and its derivatives (0 when reused)
    construction_time_s: float = 0.0  # the transcription and build_time_s, without compiling
    compilation_time_s: float = 0.0  # compiling cache entries before the solve


class _IterationCallback(ca.Callback):
    """Reports (iteration, objective, infeasibility) after each Ipopt iteration, and asks
    Ipopt to stop (returns 1) once SIGINT was received inside :func:`stop_on_interrupt`."""

    def __init__(self, nx: int, ng: int, report: Callable[[int, float, float], None] | None):
        ca.Callback.__init__(self)
        self.nx, self.ng = nx, ng
        self.lbg, self.ubg = np.zeros(ng), np.zeros(ng)
        self.report = report
        self.iteration = 0
        self.construct("biooc_iterations", {})

    def start(self, lbg, ubg, report, objective_scale: float = 1.0) -> None:
        """Reset for a new solve of the same built solver (the objective is reported
        unscaled)."""
        self.lbg, self.ubg = np.asarray(lbg), np.asarray(ubg)
        self.report = report
        self.iteration = 0
        self.objective_scale = objective_scale

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.dense(1, 1)
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx, 1)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng, 1)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        g = np.asarray(arg[ca.nlpsol_out().index("g")]).ravel()
        f = float(arg[ca.nlpsol_out().index("f")]) / getattr(self, "objective_scale", 1.0)
        inf = float(np.max(np.maximum(0, np.maximum(self.lbg - g, g - self.ubg)), initial=0.0))
        if self.report is not None:
            self.report(self.iteration, f, inf)
        self.iteration += 1
        return [1 if _interrupt.requested else 0]


def build_solver(tr: Transcription, ipopt_opts: dict) -> tuple[ca.Function, _IterationCallback]:
    """The Ipopt solver of a transcription for the given Ipopt options, built once and kept on
    the transcription: every solve with the same options (the feasibility solve and the main
    solve, every start of a multi-start, every value of the parameters) reuses it. Its
    derivatives are the per-node ones of :class:`~biooc.transcription.separable.SeparableNLP`.
    """
    key = repr(sorted(ipopt_opts.items()))
    # kept on the NLP, which every view of the transcription (other parameter values) shares
    cache = tr.nlp.__dict__.setdefault("_solvers", {})
    if key not in cache:
        callback = _IterationCallback(tr.x.shape[0], tr.g.shape[0], None)
        # no nlp_grad (the multipliers of p, which no result uses): f and g are of compiled
        # node functions where the cache has them, which CasADi cannot differentiate
        opts: dict = {"ipopt": ipopt_opts, "print_time": False, "iteration_callback": callback,
                      "calc_lam_p": False, "no_nlp_grad": True}  # fmt: skip
        opts.update(tr.nlp.functions())
        f, g = tr.nlp.ipopt_values
        nlp = {"x": tr.x, "p": tr.p, "f": f, "g": g}
        cache[key] = (ca.nlpsol("dmocc", "ipopt", nlp, opts), callback)
    return cache[key]


def _evaluator(tr: Transcription, name: str, outputs: Callable[[], list]) -> ca.Function:
    """A Function of (x, p) built once per NLP (shared by every view of the transcription)."""
    cache = tr.nlp.__dict__.setdefault("_evaluators", {})
    if name not in cache:
        cache[name] = tr.function(name, outputs())
    return cache[name]


def solve_nlp(
    tr: Transcription,
    x0: np.ndarray,
    options: SolverOptions | None = None,
    *,
    feasibility: bool = False,
    report: Callable[[int, float, float], None] | None = None,
    duals: tuple[np.ndarray, np.ndarray] | None = None,
    p: np.ndarray | None = None,
) -> SolverResult:
    """Solve the transcription from ``x0`` with parameters ``p`` (default the problem's own,
    :class:`~biooc.transcription.dmocc.ParameterLayout`); ``feasibility`` sets every
    criterion weight to zero (a feasibility solve, the same built solver); ``duals`` =
    (lam_x, lam_g) of a previous solve of the same NLP warm-starts Ipopt. The multipliers
    returned belong to the NLP with the unscaled objective and g / g_scale."""
    options = options or SolverOptions()
    pl = tr.params
    p = np.array(tr.p_value if p is None else p, float)
    if feasibility:
        p[pl.slice("weights")] = 0.0
    ipopt_opts = options.ipopt_options()
    scale = np.asarray(tr.g_scale, float)
    objective_scale = 1.0
    if "obj_scaling_factor" not in options.extra and not feasibility:
        # objective of order one at the guess (criteria range from 1e-6 to 1e2 across models)
        p[pl.slice("objective_scale")] = 1.0
        f0 = float(_evaluator(tr, "f0", lambda: [tr.f])(x0, p))
        objective_scale = 1.0 / abs(f0) if 1e-12 < abs(f0) < 1e12 else 1.0
    p[pl.slice("objective_scale")] = objective_scale
    if duals is not None:
        ipopt_opts.update(
            {
                "warm_start_init_point": "yes",
                "mu_init": 1e-9,
                "warm_start_bound_push": 1e-12,
                "warm_start_mult_bound_push": 1e-12,
                "warm_start_slack_bound_push": 1e-12,
            }
        )
    built = time.perf_counter()
    solver, callback = build_solver(tr, ipopt_opts)
    build_time = time.perf_counter() - built
    lbg, ubg = tr.lbg / scale, tr.ubg / scale
    callback.start(lbg, ubg, report, objective_scale)
    start = time.perf_counter()
    start_args = {}
    if duals is not None:
        start_args = {"lam_x0": duals[0] * objective_scale, "lam_g0": duals[1] * objective_scale}
    _interrupt.solving = True
    try:
        sol = solver(x0=x0, p=p, lbx=tr.lbx, ubx=tr.ubx, lbg=lbg, ubg=ubg, **start_args)
    finally:
        _interrupt.solving = False
    wall = time.perf_counter() - start
    stats = solver.stats()
    x = np.asarray(sol["x"]).ravel()
    g = np.asarray(sol["g"]).ravel() * scale
    names = list(tr.terms)
    values = _evaluator(tr, "terms", lambda: [tr.f, *[tr.terms[n] for n in names]])(x, p)
    values = values if isinstance(values, (list, tuple)) else [values]
    terms = {n: float(v) for n, v in zip(names, values[1:], strict=True)}
    nlp_time = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))
    status = str(stats.get("return_status", "unknown"))
    if status == "Invalid_Option":
        # Ipopt never ran (an option it refused, a linear solver it could not load): not a
        # result to be written over an earlier one
        from biooc.errors import ScenarioError

        msg = "Ipopt refused its options (Invalid_Option) and did not start; see solver"
        raise ScenarioError(msg)
    if _interrupt.requested:
        status = INTERRUPTED
    used = dict(ipopt_opts)
    if "obj_scaling_factor" not in used:
        used["obj_scaling_factor"] = objective_scale  # applied through p, as Ipopt would
    return SolverResult(
        status=status,
        success=status in SUCCESS_STATUSES,
        x=x,
        objective=float(values[0]) if not feasibility else 0.0,
        terms=terms,
        constraint_violation=float(tr.violation(g).max(initial=0.0)),
        block_violations=tr.block_violations(g),
        iterations=int(stats.get("iter_count", 0)),
        wall_time_s=wall,
        nlp_function_time_s=float(nlp_time),
        build_time_s=build_time,
        options=used,
        g=g,
        lam_x=np.asarray(sol["lam_x"]).ravel() / objective_scale,
        lam_g=np.asarray(sol["lam_g"]).ravel() / objective_scale,
    )


def _flush_c_stdout() -> None:
    """fflush(NULL): C's stdio buffers written out (no-op where libc cannot be loaded)."""
    import ctypes

    with contextlib.suppress(Exception):
        ctypes.CDLL(None).fflush(None)


@lru_cache(maxsize=1)
def ipopt_version() -> str:
    """Ipopt's version and its linear solver's, read from its banner on a tiny problem."""
    x = ca.SX.sym("x")
    solver = ca.nlpsol(
        "version_probe",
        "ipopt",
        {"x": x, "f": x**2},
        {"print_time": False, "ipopt": {"print_level": 5, "max_iter": 1}},
    )
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        fd = os.dup(1)
        try:
            _flush_c_stdout()  # what others wrote stays theirs
            os.dup2(tmp.fileno(), 1)
            # CasADi writes Ipopt's output to Python's sys.stdout where that is not fd 1's
            # file (pytest's capture, a redirected sys.stdout), else through C's stdio, which
            # buffers fully when fd 1 is not a terminal: both are caught here
            python_out = io.StringIO()
            with contextlib.redirect_stdout(python_out), contextlib.suppress(Exception):
                solver(x0=1.0)
            _flush_c_stdout()
        finally:
            os.dup2(fd, 1)
            os.close(fd)
        tmp.seek(0)
        text = tmp.read().decode(errors="replace") + python_out.getvalue()
    match = re.search(r"Ipopt version ([0-9.]+)(?:, running with linear solver (.+?)\.\s)?", text)
    if not match:
        return "unknown"
    return match.group(1) + (f" ({match.group(2)})" if match.group(2) else "")
