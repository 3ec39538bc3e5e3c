"""Newton's method on the reduced discrete Euler-Lagrange equations (4.14), step after step:
the step solvers of every variational time loop.

One algorithm, two implementations:

* :func:`newton`, a plain Python loop for one step: the reference, used for the first step
  (A.12) and for every step the chunks hand back, and by the muscle-driven replay
  (:mod:`biooc.results.muscle_replay`, with its own tolerances and damping);
* :class:`NewtonChunks`, the same iterations as CasADi functions, ``mapaccum`` over a chunk of
  steps and called through a ``casadi.FunctionBuffer`` that reads and writes the trajectory's
  numpy arrays in place. From Python every CasADi call costs 10-30 us and every DM conversion
  75 ns per element, more than the residual itself; a chunk costs one call.

Inside a chunk, the parts of the residual that do not depend on the unknown ``u_n+1`` (the
null space P(q_n), D2 L_d(q_n-1, q_n), the forces) are evaluated once per step
(``casadi.extract_parametric``). The iterations are nested ``Function.conditional`` calls,
so that a converged step skips the rest, and solve with LAPACK's LU (:func:`lu_solve` in the
Python loop): the chunks reproduce the Python loop bit for bit. A step that needs damping,
more than :data:`UNROLLED_ITERATIONS` iterations, or fails is handed back to :func:`newton`,
which damps, iterates further or raises the error.

The thesis' muscle examples E1/E2 (:mod:`biooc.examples`) step a few unknowns many thousand
times: :func:`rootfinder_step` builds their step as one CasADi Newton rootfinder call.

Ctrl-C: Python handles SIGINT between CasADi calls only, so a chunk is sized to take about
:data:`CHUNK_SECONDS` from the measured time of the previous one, and every function is
built before the loop starts (:meth:`NewtonChunks.prepare`).
"""

from __future__ import annotations

import time
import weakref
from collections.abc import Callable
from typing import ClassVar

import casadi as ca
import numpy as np

from biooc.errors import SimulationError
from biooc.mechanics.chain import Chain
from biooc.mechanics.discrete import DiscreteMechanics

UNROLLED_ITERATIONS = 8
"""Newton iterations of one step inside a chunk; a step needing more goes to :func:`newton`."""
CHUNK_SECONDS = 0.02
"""Target wall time of one chunk (s): SIGINT waits at most about this long."""
CHUNK_SIZES = (1, 4, 16, 64, 256)
"""Steps in one chunk: few sizes, since every size is a function to build."""
FIRST_CHUNK = 4
"""Steps of the first chunk, which measures the time per step."""

RUNNING, CONVERGED, HAND_BACK = 0, 1, 2
"""Status of a step inside a chunk: iterating, converged, or for :func:`newton` to redo."""

_EPS = np.finfo(float).eps

Compile = Callable[[ca.Function], ca.Function]


def residual_levels(chain: Chain, dt, tol, scale, tau_level, q_level):
    """The convergence threshold and the round-off floor of a step's momentum residual (N s).

    Parameters
    ----------
    dt : s. tol : relative tolerance. scale : the momentum of the step (N s). tau_level :
        the largest torque on it (N m). q_level : the largest ``|q_n|``. Numbers, or CasADi
        SX expressions for the chunks (the same operations in the same order).

    Returns
    -------
    threshold, floor : N s.
    """
    gravity_level = chain.total_mass * np.abs(chain.gravity).max()
    mass_level = np.abs(np.diag(chain.mass_matrix)).max()
    # the residual is a momentum (N s): compare it with the momentum and the impulses
    # of one step, so that the tolerance is relative whatever the units and size
    levels = (scale, dt * gravity_level, dt * tau_level, 1e-300)
    if isinstance(scale, ca.SX):
        largest = ca.fmax(ca.fmax(levels[0], levels[1]), ca.fmax(levels[2], levels[3]))
    else:
        largest = max(levels)
    threshold = tol * largest
    # round-off level of the residual: the differences q_n+1 - q_n are known to eps |q|
    floor = _EPS * mass_level * (q_level + 1.0) / dt
    return threshold, floor


_LU_SOLVERS: dict[int, ca.Function] = {}


def lu_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x = A^-1 b by the LAPACK LU (getrf, getrs) that CasADi links, as in the chunks.

    ``numpy.linalg.solve`` runs the same algorithm on another OpenBLAS build, whose rounding
    can differ (it does for the 8 unknowns of the pyramids): sharing the solver keeps
    :func:`newton` and :class:`NewtonChunks` equal bit for bit, so that a difference between
    them is a bug, not round-off grown over hundreds of steps.
    """
    n = b.shape[0]
    if n not in _LU_SOLVERS:
        A_s, b_s = ca.MX.sym("A", n, n), ca.MX.sym("b", n)
        x = ca.solve(A_s, b_s, "lapacklu")
        _LU_SOLVERS[n] = ca.Function("lu_solve", [A_s, b_s], [x], ["A", "b"], ["x"])
    return np.asarray(_LU_SOLVERS[n](A, b)).ravel()


def newton(
    eval_at,
    x,
    threshold,
    floor,
    max_iter,
    step,
    t_next=None,
    *,
    solve: Callable[[np.ndarray, np.ndarray], np.ndarray] = lu_solve,
    max_halvings: int = 8,
    hint: str = "try a smaller dt",
):
    """Newton's method on ``eval_at(x) -> (R, J, *outputs)`` from the guess x: the one Newton
    step solver of the variational step, for the forward simulation and the replays.

    Converged when ``|R|_inf <= threshold``, or when Newton stalls within 1e3 ``floor``;
    damped far from the solution (the step halved up to ``max_halvings`` times while the
    residual grows; ``floor = 0`` damps everywhere and never stops at a stall).

    Parameters
    ----------
    step, t_next : the step's number (from 1) and end time (s, or None), for the message.
    solve : ``solve(J, b)``, the linear solver (default :func:`lu_solve`, as the chunks).
    hint : the advice that ends the error message.

    Returns
    -------
    x : (n_dof,) the solution; then every further output of ``eval_at`` at it, raveled;
    then k, the iterations.

    Raises
    ------
    SimulationError
        After ``max_iter`` iterations, at a non-finite residual or a singular Jacobian.
    """
    R, J, *outs = eval_at(x)
    R = np.asarray(R).ravel()
    norm = np.abs(R).max()
    k = 0
    while not norm <= threshold:
        where = f"at step {step}" if t_next is None else f"at step {step} (t = {t_next:.6g} s)"
        if k >= max_iter or not np.isfinite(norm):
            msg = (
                f"Newton did not converge {where}: residual {norm:.3e} > {threshold:.3e} "
                f"after {k} iterations; {hint}"
            )
            raise SimulationError(msg)
        try:
            delta = solve(np.asarray(J), -R)
        except np.linalg.LinAlgError as exc:
            msg = f"Newton did not converge {where}: singular Jacobian after {k} iterations"
            raise SimulationError(msg) from exc
        R_try, J_try, *outs_try = eval_at(x + delta)
        R_try = np.asarray(R_try).ravel()
        norm_try = np.abs(R_try).max()
        # damped Newton far from the solution: halve the step while the residual grows
        halvings = 0
        while not norm_try < norm and norm > 1e3 * floor and halvings < max_halvings:
            delta *= 0.5
            R_try, J_try, *outs_try = eval_at(x + delta)
            R_try = np.asarray(R_try).ravel()
            norm_try = np.abs(R_try).max()
            halvings += 1
        x = x + delta
        R, J, outs = R_try, J_try, outs_try
        stalled = norm_try > 0.5 * norm and norm_try <= 1e3 * floor
        norm = norm_try
        k += 1
        if stalled:  # converged to round-off: no further digits to gain
            break
    return (x, *(np.asarray(o).ravel() for o in outs), k)


def rootfinder_step(
    name: str,
    z,
    params: list,
    names: list,
    R,
    outputs: dict,
    *,
    tol: float,
    step_tol: float = 1e-17,
    max_iter: int = 40,
) -> ca.Function:
    """A named Function ``(z_guess, *params, scale) -> (z, residual, *outputs)`` that solves
    ``R(z, params) = 0`` by CasADi's Newton rootfinder (exact Jacobian) in one call.

    The residual is divided componentwise by ``scale``; Newton stops at a scaled residual of
    ``tol`` or when the step falls below ``step_tol`` (round-off), after at most ``max_iter``
    iterations. ``residual`` is the scaled residual at the returned z, for the caller to
    check. For the time loops of many small steps (the muscle examples E1/E2), where a
    Python iteration (:func:`newton`) would cost more than the step itself.
    """
    scale = ca.SX.sym("scale", R.shape[0])
    par = ca.vertcat(*params, scale)
    G = ca.Function(f"{name}_residual", [z, par], [R / scale], ["z", "par"], ["residual"])
    rf = ca.rootfinder(
        f"{name}_newton",
        "newton",
        G,
        {"abstol": tol, "abstolStep": step_tol, "max_iter": max_iter, "error_on_fail": False},
    )
    z0 = ca.MX.sym("z_guess", z.shape[0])
    par_mx = [ca.MX.sym(n, *p.shape) for n, p in zip(names, params, strict=True)]
    scale_mx = ca.MX.sym("scale", R.shape[0])
    par_all = ca.vertcat(*par_mx, scale_mx)
    z_sol = rf(z0, par_all)
    post = ca.Function(
        f"{name}_outputs",
        [z, par],
        [G(z, par), *outputs.values()],
        ["z", "par"],
        ["residual", *outputs.keys()],
    )
    outs = post(z_sol, par_all)
    return ca.Function(
        name,
        [z0, *par_mx, scale_mx],
        [z_sol, *outs],
        ["z_guess", *names, "scale"],
        ["z", "residual", *outputs.keys()],
    )


class PackedStep:
    """One-vector form of a step solver for the time loop: ``(z_guess, par) -> all outputs
    stacked``, which saves the per-argument conversion cost of a CasADi call."""

    def __init__(self, fn: ca.Function) -> None:
        zg = ca.MX.sym("z_guess", fn.sparsity_in(0))
        sizes = [fn.numel_in(i) for i in range(1, fn.n_in())]
        par = ca.MX.sym("par", sum(sizes))
        pieces = ca.vertsplit(par, np.cumsum([0, *sizes]).tolist())
        outs = fn(zg, *pieces)
        self.fn = ca.Function(f"{fn.name()}_packed", [zg, par], [ca.vertcat(*outs)])
        ends = np.cumsum([fn.numel_out(i) for i in range(fn.n_out())])
        self.slices = [slice(a, b) for a, b in zip([0, *ends[:-1]], ends, strict=True)]

    def __call__(self, z_guess, *params) -> list[np.ndarray]:
        par = np.concatenate([np.ravel(x) for x in params])
        out = np.asarray(self.fn(z_guess, par)).ravel()
        return [out[s] for s in self.slices]


def _parametric_split(exprs: list[ca.SX], params: list[ca.SX]):
    """(exprs in w, w, w as expressions of params): what does not depend on the unknown."""
    if not hasattr(ca, "extract_parametric"):  # an older CasADi: no split
        w = ca.vertcat(*params)
        return exprs, w, w
    out, symbols, values = ca.extract_parametric(exprs, params, {"extract_trivial": True})
    return out, ca.vertcat(*symbols), ca.vertcat(*values)


class NewtonChunks:
    """The steps n >= 1 of :func:`biooc.mechanics.simulate.simulate_variational` in chunks.

    Built once per :class:`DiscreteMechanics` (:meth:`of`); see the module docstring.
    """

    _cache: ClassVar[weakref.WeakKeyDictionary] = weakref.WeakKeyDictionary()

    @classmethod
    def of(cls, dm: DiscreteMechanics, compile: Compile | None = None) -> NewtonChunks:
        """The chunks of ``dm`` with ``compile``, built on first use."""
        built = cls._cache.setdefault(dm, {})
        if compile not in built:
            built[compile] = cls(dm, compile)
        return built[compile]

    def __init__(self, dm: DiscreteMechanics, compile: Compile | None = None) -> None:
        """``compile`` maps an SX function to an equivalent one, e.g. compiled C; it is
        applied to the two functions that do the arithmetic, ``newton_start`` and
        ``newton_trial`` (the rest calls LAPACK, which CasADi cannot generate code for)."""
        self.chain = dm.chain
        self.step = self._build_step(dm, compile or (lambda fn: fn))
        self._chunks: dict[int, ca.Function] = {}

    def _build_step(self, dm: DiscreteMechanics, compile: Compile) -> ca.Function:
        """One step: (q_prev, q_now, u_prev, tau_prev, tau_now, settings) -> (q_now, q_next,
        u_next, iterations, status), settings = (dt, tol, max_iter)."""
        chain = dm.chain
        n_u = chain.n_dof
        step = dm.function("step")
        u, qp, qn, tp, tn, dt = step.sx_in()
        R, J, q_next = step.call([u, qp, qn, tp, tn, dt])
        (R_w, J_w), w, w_value = _parametric_split([R, J], [qp, qn, tp, tn, dt])

        # the first evaluation, at u = u_prev, the parametric part w and the tolerances
        tol = ca.SX.sym("tol")
        M = ca.sparsify(ca.DM(chain.mass_matrix))
        scale = ca.norm_inf(M @ (qn - qp)) / dt
        tau_level = ca.fmax(ca.norm_inf(tp), ca.norm_inf(tn))
        threshold, floor = residual_levels(chain, dt, tol, scale, tau_level, ca.norm_inf(qn))
        norm = ca.norm_inf(R)
        start = ca.Function(
            "newton_start",
            [u, qp, qn, tp, tn, dt, tol],
            [
                w_value,
                threshold,
                floor,
                R,
                J,
                norm,
                ca.if_else(norm <= threshold, CONVERGED, RUNNING),
            ],
            ["u_guess", "q_prev", "q_now", "tau_prev", "tau_now", "dt", "tol"],
            ["w", "threshold", "floor", "residual", "jacobian", "norm", "status"],
        )
        start = compile(start)

        # the evaluation at a trial point u and the tests of newton()
        norm_prev, k = ca.SX.sym("norm_prev"), ca.SX.sym("k")
        thr, flo, max_iter = ca.SX.sym("threshold"), ca.SX.sym("floor"), ca.SX.sym("max_iter")
        norm = ca.norm_inf(R_w)
        failed = ca.logic_or(k >= max_iter, ca.logic_not(norm_prev < ca.inf))
        damp = ca.logic_and(ca.logic_not(norm < norm_prev), norm_prev > 1e3 * flo)
        stalled = ca.logic_and(norm > 0.5 * norm_prev, norm <= 1e3 * flo)
        status = ca.if_else(
            ca.logic_or(failed, damp),
            HAND_BACK,
            ca.if_else(ca.logic_or(norm <= thr, stalled), CONVERGED, RUNNING),
        )
        trial = ca.Function(
            "newton_trial",
            [u, w, norm_prev, k, thr, flo, max_iter],
            [R_w, J_w, norm, k + 1, status],
            ["u", "w", "norm_prev", "k", "threshold", "floor", "max_iter"],
            ["residual", "jacobian", "norm", "k_next", "status"],
        )
        trial = compile(trial)

        # iterations as nested conditionals: iteration i runs iteration i+1 only while RUNNING
        names = ["u", "residual", "jacobian", "norm", "k", "status"]
        state = [
            ca.MX.sym("u", n_u),
            ca.MX.sym("residual", n_u),
            ca.MX.sym("jacobian", n_u, n_u),
            ca.MX.sym("norm"),
            ca.MX.sym("k"),
            ca.MX.sym("status"),
        ]
        fixed = [ca.MX.sym(name) for name in ("threshold", "floor", "max_iter")]
        fixed.insert(0, ca.MX.sym("w", w.numel()))
        names_in = [*names, "w", "threshold", "floor", "max_iter"]
        names_out = [f"{name}_next" for name in names]
        done = ca.Function("newton_done", state + fixed, state, names_in, names_out)
        level = done  # after the last unrolled iteration a RUNNING step is handed back
        x, R_m, J_m, norm_m, k_m, _ = state
        w_m, thr_m, floor_m, max_iter_m = fixed
        x_try = x + ca.solve(J_m, -R_m, "lapacklu")  # as lu_solve
        after = [x_try, *trial(x_try, w_m, norm_m, k_m, thr_m, floor_m, max_iter_m)]
        for i in reversed(range(UNROLLED_ITERATIONS)):
            more = ca.Function.conditional(f"newton_more_{i}", [level], done)
            level = ca.Function(
                f"newton_iteration_{i}",
                state + fixed,
                more(after[5], *after, *fixed),
                names_in,
                names_out,
            )
        iterate = ca.Function.conditional("newton_iterations", [level], done)

        qp_m, qn_m = ca.MX.sym("q_prev", chain.n_q), ca.MX.sym("q_now", chain.n_q)
        u_m = ca.MX.sym("u_prev", n_u)
        tp_m, tn_m = ca.MX.sym("tau_prev", n_u), ca.MX.sym("tau_now", n_u)
        settings = ca.MX.sym("settings", 3)  # dt, tol, max_iter
        w_m, thr_m, floor_m, R0, J0, norm0, status0 = start(
            u_m, qp_m, qn_m, tp_m, tn_m, settings[0], settings[1]
        )
        x, _, _, _, k_m, status_m = iterate(
            status0, u_m, R0, J0, norm0, 0, status0, w_m, thr_m, floor_m, settings[2]
        )
        # the configuration of the step function, F(u_n+1, q_n), as in the Python loop
        reparametrise = ca.Function("q_next", [u, qn], [q_next], ["u_next", "q_now"], ["q_next"])
        q_next = reparametrise(x, qn_m)
        return ca.Function(
            "newton_step",
            [qp_m, qn_m, u_m, tp_m, tn_m, settings],
            [qn_m, q_next, x, k_m, status_m],
            ["q_prev", "q_now", "u_prev", "tau_prev", "tau_now", "settings"],
            ["q_now_out", "q_next", "u_next", "iterations", "status"],
        )

    def chunk(self, size: int) -> ca.Function:
        """``size`` steps: (q_prev, q_now, u_prev, tau_prev, tau_now, settings) ->
        (q_next, u_next, iterations, status), one column per step."""
        if size not in self._chunks:
            n_q, n_u = self.chain.n_q, self.chain.n_dof
            steps = self.step.mapaccum(f"newton_steps_{size}", size, 3)
            qp, qn, u = ca.MX.sym("q_prev", n_q), ca.MX.sym("q_now", n_q), ca.MX.sym("u_prev", n_u)
            tp, tn = ca.MX.sym("tau_prev", n_u, size), ca.MX.sym("tau_now", n_u, size)
            settings = ca.MX.sym("settings", 3)
            out = steps(qp, qn, u, tp, tn, ca.repmat(settings, 1, size))
            self._chunks[size] = ca.Function(
                f"newton_chunk_{size}",
                [qp, qn, u, tp, tn, settings],
                out[1:],
                ["q_prev", "q_now", "u_prev", "tau_prev", "tau_now", "settings"],
                ["q_next", "u_next", "iterations", "status"],
            )
        return self._chunks[size]

    def prepare(self, n_steps: int) -> NewtonChunks:
        """Build the chunk functions a run of ``n_steps`` uses, before it starts.

        A SIGINT that arrives while CasADi builds a function can be lost: SWIG's argument
        conversion calls Python code, and swallows the exception the handler raises there.
        Evaluating does not call Python, so a loop that only evaluates keeps Ctrl-C.
        """
        for size in CHUNK_SIZES:
            if size < n_steps:
                self.chunk(size)
        return self

    def run(
        self,
        q: np.ndarray,
        u: np.ndarray,
        iters: np.ndarray,
        tau: np.ndarray,
        dt: float,
        tol: float,
        max_iter: int,
        python_step: Callable[[int], None],
        progress: Callable[[int], None] | None = None,
    ) -> None:
        """Fill q[2:], u[1:] and iters[1:] in place from q[0], q[1] and u[0].

        Parameters
        ----------
        q : (N+1, 12K), u : (N, n_dof), iters : (N,), tau : (N, n_dof) C-contiguous floats.
        python_step : ``python_step(n)`` computes step n (q[n+1], u[n], iters[n]) by
            :func:`newton`; called for the steps handed back.
        progress : called with the number of steps done after every chunk.
        """
        n_steps = u.shape[0]
        settings = np.array([dt, tol, float(max_iter)])
        k_out, status = np.zeros(n_steps), np.zeros(n_steps)
        self.prepare(n_steps)
        sizes = [c for c in CHUNK_SIZES if c < n_steps]
        buffers = {c: self._chunks[c].buffer() for c in sizes}
        for buf, _ in buffers.values():
            buf.set_arg(5, memoryview(settings))
        size, n = FIRST_CHUNK, 1
        while n < n_steps:
            c = max(s for s in sizes if s <= min(size, n_steps - n))
            buf, trigger = buffers[c]
            ins = (q[n - 1], q[n], u[n - 1], tau[n - 1 : n - 1 + c], tau[n : n + c])
            for i, a in enumerate(ins):
                buf.set_arg(i, memoryview(a))
            outs = (q[n + 1 : n + 1 + c], u[n : n + c], k_out[n : n + c], status[n : n + c])
            for i, a in enumerate(outs):
                buf.set_res(i, memoryview(a))
            started = time.perf_counter()
            trigger()
            elapsed = time.perf_counter() - started
            converged = status[n : n + c] == CONVERGED
            if buf.ret() != 0:  # the evaluation failed somewhere in the chunk
                converged[:] = False
            good = c if converged.all() else int(np.argmin(converged))
            iters[n : n + good] = k_out[n : n + good]
            n += good
            if good < c:
                python_step(n)
                n += 1
            else:
                per_step = max(elapsed / c, 1e-9)
                size = max(int(CHUNK_SECONDS / per_step), 1)
            if progress is not None:
                progress(n)
