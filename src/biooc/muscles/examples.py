"""The muscle examples of Maas (2014) sec. 6.1.1.5 as library functions returning time series.

E1 (eqs. (6.11)-(6.16), Figs. 6.3-6.10): a point mass ``m`` at height ``q`` (m, up) hangs on
the three-component rat muscle through a gearing factor ``G``; the muscle length is
``l_m = l_m0 - G q``, so the muscle force acts on the mass as ``G F_m`` and
``L = m qdot^2/2 - m g q``. The mass starts at rest in static equilibrium on the
pre-activated muscle (``F_m = m g / G`` with A = A0, fv = 1); then the stimulus (6.4) starts.

E2 (eq. (6.18), Figs. 6.11-6.14): an arm (one homogeneous cylinder) on a spherical shoulder
joint at the origin, lifted against gravity by the rat muscle scaled in force, on a straight
line from a fixed origin on the trunk to an insertion on the arm; one contraction over 1 s
(E2a) or a square-wave stimulus (E2b). The geometry is ours (see :class:`ArmLift`).

Integrators: ``variational`` (discrete Euler-Lagrange equations with the midpoint
potential (4.2), the muscle force as discrete force (6.23)-(6.24), the CC length by the
trapezoidal rule (6.10); per step Newton's method on (q_n+1 or u_n+1, dl_CC,n+1) with
the exact CasADi Jacobian) and ``rk4`` (fixed step), ``dop853``, ``radau`` (scipy, adaptive,
sampled at the nodes) on the ODE ``(q, qdot, dl_CC)`` in minimal coordinates.

Energy check (6.13)-(6.16), the same quadrature for every integrator: with the node forces
F_n, the interval force ``Fbar_n = (F_n + F_n+1)/2`` and the muscle work of a step
``W_n+1 = Fbar_n (l_m,n - l_m,n+1)`` (= ``G Fbar_n (q_n+1 - q_n)`` in E1),
``Echec_n+1 = E_n+1 - E_n - W_n+1`` and ``Eerr = 100 Echec / W`` (%). Fbar_n is exactly the
force of the variational scheme's discrete forces, so for E1 (constant mass, linear
potential) its Echec vanishes identically; for the ODE integrators the quadrature is a
second order rule on their node values. As a second, quadrature-free measure the ODE runs
carry the work as a state (``W' = -F_m dl_m/dt``), ``echec_state = Delta E - Delta W``.

Angular momentum check (6.18), about the shoulder: ``Lchec_n+1 = L_n+1 - L_n -
dt/2 [T_g(q_n) + T_g(q_n+1) + Fbar_n (t_m(q_n) + t_m(q_n+1))]`` with the gravity moment
T_g and the moment t_m of a unit muscle tension, again the moments the variational scheme's
discrete forces impose (discrete Noether theorem), evaluated on every integrator's nodes.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from biooc.errors import SimulationError
from biooc.mechanics.bodies import RigidBody
from biooc.mechanics.chain import Chain
from biooc.mechanics.discrete import DiscreteMechanics
from biooc.mechanics.joints import SphericalJoint
from biooc.muscles import three_component as tc

GRAVITY = 9.81
"""m/s^2."""

INTEGRATORS = ("variational", "rk4", "dop853", "radau")

NEWTON_TOL = 1e-14
"""Newton's tolerance on the scaled step residual: the momentum residual relative to the
step's momentum or weight impulse, the CC residual in units of 1 mm."""
NEWTON_ACCEPT = 1e-9
"""A step whose scaled residual stays above this after Newton is an error. Newton aims at
NEWTON_TOL; near rest (momentum ~ the weight impulse dt m g) the round-off of
``M (q_n+1 - q_n) / dt`` alone is ~1e-10 of the scale at dt = 1e-4, so a stall there is
accepted."""

E1_CASES = {
    "E1a": {"mass": 0.05, "gearing": 1.0, "t_end": 0.25},
    "E1b_mass": {"mass": 0.2, "gearing": 1.0, "t_end": 0.4},
    "E1b_gearing": {"mass": 0.05, "gearing": 0.5, "t_end": 0.25},
}
"""The cases of Figs. 6.7-6.10: mass (kg), gearing G (-), simulated time (s)."""


@dataclass
class MuscleRun:
    """Time series of a muscle example.

    Attributes
    ----------
    integrator : name. dt : s. time : (N+1,) s.
    coordinates : (N+1, n) q (m) in E1; the configuration (12 per body) in E2.
    muscle_length : (N+1,) l_m, m. cc_length : (N+1,) dl_CC, m. force : (N+1,) F_m, N.
    activation : (N+1,) A (-).
    energy : (N+1,) total energy, J. work : (N,) muscle work of each step, J (common
    quadrature). echec : (N,) J, eq. (6.14). eerr : (N,) %, eq. (6.16) (NaN where W = 0).
    echec_state : (N,) J, energy error against the work integrated as a state (ODE runs only,
    else NaN). angular_momentum : (N+1, 3) kg m^2/s about the shoulder (E2). lchec : (N, 3)
    N m s, eq. (6.18) (E2). wall_time_s : s.
    """

    integrator: str
    dt: float
    time: np.ndarray
    coordinates: np.ndarray
    muscle_length: np.ndarray
    cc_length: np.ndarray
    force: np.ndarray
    activation: np.ndarray
    energy: np.ndarray
    work: np.ndarray
    echec: np.ndarray
    eerr: np.ndarray
    echec_state: np.ndarray
    wall_time_s: float
    angular_momentum: np.ndarray | None = None
    lchec: np.ndarray | None = None


def _energy_check(energy, force, muscle_length, work_state=None):
    F_bar = 0.5 * (force[:-1] + force[1:])
    work = F_bar * (muscle_length[:-1] - muscle_length[1:])
    echec = np.diff(energy) - work
    eerr = np.full_like(work, np.nan)
    np.divide(100 * echec, work, out=eerr, where=work != 0)
    if work_state is None:
        state = np.full_like(work, np.nan)
    else:
        state = np.diff(energy) - np.diff(work_state)
    return work, echec, eerr, state


def _step_solver(name: str, z, params: list, names: list, R, outputs: dict) -> ca.Function:
    """A named Function ``(z_guess, *params, scale) -> (z, residual, *outputs)`` that solves
    ``R(z, params) = 0`` by CasADi's Newton rootfinder (exact Jacobian) in one call.

    The residual is divided componentwise by ``scale``; Newton stops at a scaled residual of
    :data:`NEWTON_TOL` or when the step falls to round-off. ``residual`` is the scaled
    residual at the returned z, for the caller to check.
    """
    scale = ca.SX.sym("scale", R.shape[0])
    par = ca.vertcat(*params, scale)
    G = ca.Function(f"{name}_residual", [z, par], [R / scale], ["z", "par"], ["residual"])
    rf = ca.rootfinder(
        f"{name}_newton",
        "newton",
        G,
        {"abstol": NEWTON_TOL, "abstolStep": 1e-17, "max_iter": 40, "error_on_fail": False},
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


class _PackedStep:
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


def _check_step(residual, n: int, t: float) -> None:
    norm = float(np.max(np.abs(np.asarray(residual))))
    if not norm <= NEWTON_ACCEPT:
        msg = (
            f"Newton did not converge at step {n} (t = {t:.6g} s): scaled residual "
            f"{norm:.3e} > {NEWTON_ACCEPT:.1e}; try a smaller dt"
        )
        raise SimulationError(msg)


# -- E1: point mass ----------------------------------------------------------------------------
def point_mass_start(mass: float, gearing: float, p: tc.ThreeComponentParameters):
    """(l_m0, dl_CC0) (m): the mass hanging at rest on the pre-activated muscle."""
    return tc.hanging_equilibrium(mass * GRAVITY / gearing, p.A0, p)


def _point_mass_step(p: tc.ThreeComponentParameters) -> ca.Function:
    z = ca.SX.sym("z", 2)  # q_next (m), dl_cc_next (m)
    names = ["q_now", "p_now", "F_now", "x_now", "v_now", "act_next", "dt", "m", "G", "l_m0"]
    params = [ca.SX.sym(n) for n in names]
    q_now, p_now, F_now, x_now, v_now, act_next, dt, m, G, l0 = params
    q_next, x = z[0], z[1]
    node = tc.evaluate_node(l0 - G * q_next, x, act_next, p)
    F_bar = 0.5 * (F_now + node.force)
    # p_n + D1 Ld(q_n, q_n+1) + f-_n = 0 with Ld of (4.2) and f-_n = dt/2 G Fbar_n
    r_mech = p_now - m * (q_next - q_now) / dt - dt * m * GRAVITY / 2 + dt / 2 * G * F_bar
    r_cc = x - x_now - dt / 2 * (v_now + node.v_cc)  # (6.10)
    p_next = m * (q_next - q_now) / dt - dt * m * GRAVITY / 2 + dt / 2 * G * F_bar  # p+_n+1
    return _step_solver(
        "point_mass_step",
        z,
        params,
        names,
        ca.vertcat(r_mech, r_cc),
        {"F_next": node.force, "v_next": node.v_cc, "p_next": p_next},
    )


def _point_mass_ode(p: tc.ThreeComponentParameters) -> tuple[ca.Function, ca.Function]:
    y = ca.SX.sym("y", 4)  # q, qdot, dl_cc, W
    act, m, G, l0 = ca.SX.sym("act"), ca.SX.sym("m"), ca.SX.sym("G"), ca.SX.sym("l_m0")
    q, qd, x = y[0], y[1], y[2]
    node = tc.evaluate_node(l0 - G * q, x, act, p)
    ydot = ca.vertcat(qd, G * node.force / m - GRAVITY, node.v_cc, G * node.force * qd)
    f = ca.Function(
        "point_mass_ode", [y, act, m, G, l0], [ydot], ["y", "act", "m", "G", "l_m0"], ["y_dot"]
    )
    jac = ca.Function(
        "point_mass_ode_jacobian",
        [y, act, m, G, l0],
        [ca.jacobian(ydot, y)],
        ["y", "act", "m", "G", "l_m0"],
        ["jac"],
    )
    return f, jac


def _integrate_ode(method, f, jac, y0, times, act_of_t, rtol, atol):
    """States (N+1, n) at ``times`` of ``y' = f(y, act(t))`` (f, jac: CasADi Functions)."""

    def rhs(t, y):
        return np.asarray(f(y, act_of_t(t))).ravel()

    if method == "rk4":
        y, a, h = ca.MX.sym("y", len(y0)), ca.MX.sym("act", 3), ca.MX.sym("h")
        k1 = f(y, a[0])
        k2 = f(y + h / 2 * k1, a[1])
        k3 = f(y + h / 2 * k2, a[1])
        k4 = f(y + h * k3, a[2])
        step = ca.Function(
            "rk4_step",
            [y, a, h],
            [y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
            ["y", "act", "h"],
            ["y_next"],
        )
        hs = np.diff(times)
        a_node, a_mid = act_of_t(times), act_of_t(times[:-1] + hs / 2)
        ys = np.zeros((len(times), len(y0)))
        ys[0] = y0
        for k in range(len(times) - 1):
            ys[k + 1] = np.asarray(step(ys[k], [a_node[k], a_mid[k], a_node[k + 1]], hs[k])).ravel()
            if not np.all(np.isfinite(ys[k + 1])):
                msg = f"rk4 diverged at step {k + 1} (t = {times[k + 1]:.6g} s)"
                raise SimulationError(msg)
        return ys
    if method in ("dop853", "radau"):
        kw = {}
        if method == "radau":
            kw["jac"] = lambda t, y: np.asarray(jac(y, act_of_t(t)))
        sol = solve_ivp(
            rhs,
            (times[0], times[-1]),
            y0,
            method={"dop853": "DOP853", "radau": "Radau"}[method],
            t_eval=times,
            rtol=rtol,
            atol=atol,
            **kw,
        )
        if not sol.success:
            msg = f"{method} failed: {sol.message}"
            raise SimulationError(msg)
        return sol.y.T
    msg = f"unknown integrator {method!r}; known: {', '.join(INTEGRATORS)}"
    raise SimulationError(msg)


def simulate_point_mass(
    mass: float = 0.05,
    gearing: float = 1.0,
    dt: float = 1e-3,
    t_end: float = 0.25,
    integrator: str = "variational",
    params: tc.ThreeComponentParameters = tc.RAT_GASTROCNEMIUS,
    rtol: float = 1e-8,
    atol: float = 1e-12,
) -> MuscleRun:
    """Example E1: the muscle lifts a point mass through the gearing G, Maas (2014) (6.11)-(6.16).

    Parameters
    ----------
    mass : kg. gearing : G (-). dt : step (and output step), s. t_end : s.
    integrator : one of :data:`INTEGRATORS`. params : muscle parameters (SI).
    rtol, atol : tolerances of dop853 and radau.

    Returns
    -------
    MuscleRun with ``coordinates`` (N+1, 1): q (m).
    """
    p = params
    start = _time.perf_counter()
    n_steps = round(t_end / dt)
    times = dt * np.arange(n_steps + 1)
    act = tc.activation(times, p)
    l0, x0 = point_mass_start(mass, gearing, p)
    work_state = None
    if integrator == "variational":
        step = _PackedStep(_point_mass_step(p))
        q, x, F, v, mom = (np.zeros(n_steps + 1) for _ in range(5))
        x[0] = x0
        node0 = tc.evaluate_node(l0, x0, act[0], p)
        F[0], v[0] = float(node0.force), float(node0.v_cc)
        for n in range(n_steps):
            scale = [max(abs(mom[n]), dt * mass * GRAVITY), 1e-3]
            z0 = [q[n] + (q[n] - q[n - 1] if n else 0.0), x[n] + dt * v[n]]
            out = step(z0, q[n], mom[n], F[n], x[n], v[n], act[n + 1], dt, mass, gearing, l0, scale)
            _check_step(out[1], n + 1, times[n + 1])
            q[n + 1], x[n + 1] = out[0]
            F[n + 1], v[n + 1], mom[n + 1] = (o[0] for o in out[2:])
        qd = mom / mass
    else:
        f_all, jac_all = _point_mass_ode(p)
        y_s, a_s = ca.SX.sym("y", 4), ca.SX.sym("act")
        f_act = ca.Function("point_mass_ode_case", [y_s, a_s], [f_all(y_s, a_s, mass, gearing, l0)])
        jac_act = ca.Function(
            "point_mass_ode_case_jacobian", [y_s, a_s], [jac_all(y_s, a_s, mass, gearing, l0)]
        )
        y0 = np.array([0.0, 0.0, x0, 0.0])
        ys = _integrate_ode(
            integrator, f_act, jac_act, y0, times, lambda t: tc.activation(t, p), rtol, atol
        )
        q, qd, x, work_state = ys.T
        F = np.asarray(tc.sec_force(l0 - gearing * q - p.l_ref - x, p), float)
    l_m = l0 - gearing * q
    energy = 0.5 * mass * qd**2 + mass * GRAVITY * q
    work, echec, eerr, state = _energy_check(energy, F, l_m, work_state)
    return MuscleRun(
        integrator=integrator,
        dt=dt,
        time=times,
        coordinates=q.reshape(-1, 1),
        muscle_length=l_m,
        cc_length=x,
        force=F,
        activation=act,
        energy=energy,
        work=work,
        echec=echec,
        eerr=eerr,
        echec_state=state,
        wall_time_s=_time.perf_counter() - start,
    )


# -- E2: arm on a spherical joint --------------------------------------------------------------
@dataclass(frozen=True)
class ArmLift:
    """Geometry and muscle of example E2 (our choice; the thesis' Fig. 6.11 gives none).

    The arm is a homogeneous cylinder (length 0.3 m, radius 0.02 m, density 1100 kg/m^3, so
    0.415 kg) hanging from a spherical shoulder joint at the origin, d3 along its axis
    pointing up. The insertion is on the anterior surface 0.05 m below the shoulder, body
    point (0, 0.02, 0.10); the origin is fixed on the trunk 0.1 m above the shoulder,
    slightly lateral and anterior, (0.02, 0.03, 0.10) m, so the straight line muscle
    (0.153 m) flexes the shoulder with a 23 mm moment arm and also abducts and rotates it a
    little: the motion is three-dimensional. The rat muscle's forces are scaled by
    ``force_scale`` (F_im 11.2 -> 44.8 N) so that it can lift the arm; a tendon, rigid,
    takes up the rest of the path so that the muscle starts at ``l_m = 52 mm`` (thesis
    E2b), with the CC in isometric equilibrium at A0 and the arm at rest.
    """

    length: float = 0.3
    radius: float = 0.02
    density: float = 1100.0
    insertion: tuple[float, float, float] = (0.0, 0.02, 0.10)
    origin: tuple[float, float, float] = (0.02, 0.03, 0.10)
    muscle_start_length: float = 0.052
    force_scale: float = 4.0
    base: tc.ThreeComponentParameters = tc.RAT_GASTROCNEMIUS

    @property
    def params(self) -> tc.ThreeComponentParameters:
        return self.base.scaled(self.force_scale)

    @property
    def mass(self) -> float:
        return self.density * np.pi * self.radius**2 * self.length

    def chain(self) -> Chain:
        m, r, L = self.mass, self.radius, self.length
        J1 = m * (3 * r**2 + L**2) / 12
        arm = RigidBody("arm", m, (J1, J1, m * r**2 / 2))
        shoulder = SphericalJoint("shoulder", None, "arm", np.zeros(3), np.array([0, 0, L / 2]))
        return Chain([arm], [shoulder], gravity=np.array([0.0, 0.0, -GRAVITY]))

    def hanging(self) -> np.ndarray:
        """Configuration (12,) of the hanging arm."""
        return np.concatenate([[0, 0, -self.length / 2], np.eye(3).ravel()])


class _ArmGeometry:
    """Muscle path quantities of :class:`ArmLift` as CasADi expressions."""

    def __init__(self, model: ArmLift, chain: Chain) -> None:
        self.model, self.chain = model, chain
        self.origin = ca.SX(np.asarray(model.origin, float))
        self.rho = np.asarray(model.insertion, float)
        qs = ca.SX.sym("q", 12)
        self.path_fn = ca.Function("arm_muscle_path", [qs], [self.path(qs)], ["q"], ["path"])
        self.tendon = float(self.path_fn(model.hanging())) - model.muscle_start_length

    def path(self, q):
        return ca.norm_2(self.origin - self.chain.body_point(q, "arm", self.rho))

    def direction(self, q):
        d = self.origin - self.chain.body_point(q, "arm", self.rho)
        return d / ca.norm_2(d)

    def muscle_length(self, q):
        return self.path(q) - self.tendon

    def unit_force(self, q):
        """Redundant force (12,) of a unit tension (N s / N s: per newton)."""
        return self.chain.point_force(q, "arm", self.rho, self.direction(q))


def _arm_step(model: ArmLift, chain: Chain, dm: DiscreteMechanics, geo: _ArmGeometry):
    p = model.params
    z = ca.SX.sym("z", 4)  # u_next (3, rad), dl_cc_next (m)
    names = ["q_now", "p_now", "F_now", "x_now", "v_now", "act_next", "dt"]
    params = [ca.SX.sym("q_now", 12), ca.SX.sym("p_now", 12)]
    params += [ca.SX.sym(n) for n in names[2:]]
    q_now, p_now, F_now, x_now, v_now, act_next, dt = params
    u, x = z[0:3], z[3]
    q_next = chain.reparametrise(u, q_now)
    node = tc.evaluate_node(geo.muscle_length(q_next), x, act_next, p)
    F_bar = 0.5 * (F_now + node.force)
    f_minus = dt / 2 * F_bar * geo.unit_force(q_now)  # (6.24)
    f_plus = dt / 2 * F_bar * geo.unit_force(q_next)  # (6.23), at the next node
    P = chain.null_space(q_now)
    r_mech = P.T @ (p_now + dm.d1_lagrangian(q_now, q_next, dt) + f_minus)  # (4.14), (A.12)
    r_cc = x - x_now - dt / 2 * (v_now + node.v_cc)  # (6.10)
    p_next = dm.d2_lagrangian(q_now, q_next, dt) + f_plus  # p+_n+1 (4.9), before projection
    return _step_solver(
        "arm_lift_step",
        z,
        params,
        names,
        ca.vertcat(r_mech, r_cc),
        {"q_next": q_next, "F_next": node.force, "v_next": node.v_cc, "p_next": p_next},
    )


def _arm_observables(model: ArmLift, chain: Chain, geo: _ArmGeometry) -> ca.Function:
    q, mom = ca.SX.sym("q", 12), ca.SX.sym("p", 12)
    gravity_f = ca.vertcat(ca.DM(chain.bodies[0].mass * chain.gravity), ca.DM.zeros(9))
    G = chain.constraint_jacobian(q)
    Minv = ca.DM(np.diag(1.0 / np.diag(chain.mass_matrix)))
    # M^-1-orthogonal projection onto the hidden constraint G M^-1 p = 0
    p_t = mom - G.T @ ca.solve(G @ Minv @ G.T, G @ Minv @ mom)
    energy = 0.5 * ca.dot(p_t, Minv @ p_t) + chain.potential(q)
    return ca.Function(
        "arm_lift_observables",
        [q, mom],
        [
            energy,
            chain.angular_momentum(q, p_t),
            chain.moment(q, gravity_f),
            chain.moment(q, geo.unit_force(q)),
            geo.muscle_length(q),
        ],
        ["q", "p"],
        ["energy", "L", "moment_gravity", "moment_unit_muscle", "l_m"],
    )


def _arm_ode(model: ArmLift, chain: Chain, geo: _ArmGeometry):
    p = model.params
    th, thd = ca.SX.sym("theta", 3), ca.SX.sym("theta_dot", 3)
    x, W, act = ca.SX.sym("x"), ca.SX.sym("W"), ca.SX.sym("act")
    q = chain.configuration(th)
    J = ca.jacobian(q, th)
    qdot = J @ thd
    M = ca.DM(chain.mass_matrix)
    gravity_f = ca.vertcat(ca.DM(chain.bodies[0].mass * chain.gravity), ca.DM.zeros(9))
    l_m = geo.muscle_length(q)
    node = tc.evaluate_node(l_m, x, act, p)
    bias = ca.jacobian(qdot, th) @ thd
    rhs = J.T @ (gravity_f + node.force * geo.unit_force(q) - M @ bias)
    thdd = ca.solve(J.T @ M @ J, rhs)
    l_dot = ca.jacobian(l_m, th) @ thd
    y = ca.vertcat(th, thd, x, W)
    ydot = ca.vertcat(thd, thdd, node.v_cc, -node.force * l_dot)
    f = ca.Function("arm_lift_ode", [y, act], [ydot], ["y", "act"], ["y_dot"])
    jac = ca.Function(
        "arm_lift_ode_jacobian", [y, act], [ca.jacobian(ydot, y)], ["y", "act"], ["jac"]
    )
    nodes = ca.Function(
        "arm_lift_ode_nodes", [y], [q, M @ qdot, node.force], ["y"], ["q", "p", "force"]
    )
    return f, jac, nodes


def simulate_arm_lift(
    dt: float = 1e-4,
    t_end: float = 1.0,
    integrator: str = "variational",
    model: ArmLift | None = None,
    stimulus: str = "single",
    period: float = 1.0,
    rtol: float = 1e-8,
    atol: float = 1e-12,
    progress: Callable[[int], None] | None = None,
) -> MuscleRun:
    """Example E2: a muscle lifts an arm on a spherical joint, Maas (2014) (6.18), Fig. 6.11.

    Parameters
    ----------
    dt : step (and output step), s. t_end : s. integrator : one of :data:`INTEGRATORS`.
    model : geometry and muscle, default :class:`ArmLift`.
    stimulus : ``"single"`` (E2a: (6.4) from t = 0) or ``"square"`` (E2b: on for half of
        each ``period`` s, :func:`~biooc.muscles.three_component.square_wave_activation`).
    rtol, atol : tolerances of dop853 and radau.

    Returns
    -------
    MuscleRun with ``coordinates`` (N+1, 12), ``angular_momentum`` and ``lchec``.
    """
    model = model or ArmLift()
    p = model.params
    start = _time.perf_counter()
    chain = model.chain()
    geo = _ArmGeometry(model, chain)
    n_steps = round(t_end / dt)
    times = dt * np.arange(n_steps + 1)
    if stimulus == "single":

        def act_of_t(t):
            return tc.activation(t, p)
    elif stimulus == "square":

        def act_of_t(t):
            return tc.square_wave_activation(t, p, period)
    else:
        msg = f"unknown stimulus {stimulus!r}; known: single, square"
        raise SimulationError(msg)
    act = act_of_t(times)
    q0 = model.hanging()
    x0 = tc.isometric_cc_length(model.muscle_start_length, p.A0, p)
    obs = _arm_observables(model, chain, geo)
    work_state = None
    if integrator == "variational":
        dm = DiscreteMechanics(chain)
        step = _PackedStep(_arm_step(model, chain, dm, geo))
        q = np.zeros((n_steps + 1, 12))
        mom = np.zeros((n_steps + 1, 12))
        x, F, v = (np.zeros(n_steps + 1) for _ in range(3))
        q[0], x[0] = q0, x0
        node0 = tc.evaluate_node(model.muscle_start_length, x0, act[0], p)
        F[0], v[0] = float(node0.force), float(node0.v_cc)
        weight = chain.total_mass * GRAVITY * model.length
        u = np.zeros(3)
        for n in range(n_steps):
            scale = [max(np.abs(mom[n]).max(), dt * weight)] * 3 + [1e-3]
            out = step(
                np.concatenate([u, [x[n] + dt * v[n]]]),
                q[n],
                mom[n],
                F[n],
                x[n],
                v[n],
                act[n + 1],
                dt,
                scale,
            )
            _check_step(out[1], n + 1, times[n + 1])
            u, x[n + 1] = out[0][:3], out[0][3]
            q[n + 1] = out[2]
            F[n + 1], v[n + 1] = out[3][0], out[4][0]
            mom[n + 1] = out[5]
            if progress is not None:
                progress(n + 1)
    else:
        f, jac, nodes = _arm_ode(model, chain, geo)
        y0 = np.concatenate([np.zeros(6), [x0, 0.0]])
        ys = _integrate_ode(integrator, f, jac, y0, times, act_of_t, rtol, atol)
        qs, ps, Fs = nodes.map(len(times))(ys.T)
        q, mom, F = np.asarray(qs).T, np.asarray(ps).T, np.asarray(Fs).ravel()
        x, work_state = ys[:, 6], ys[:, 7]
    E, L, T_g, t_m, l_m = (np.asarray(o).T for o in obs.map(len(times))(q.T, mom.T))
    E, l_m = E.ravel(), l_m.ravel()
    work, echec, eerr, state = _energy_check(E, F, l_m, work_state)
    F_bar = 0.5 * (F[:-1] + F[1:])
    impulse = dt / 2 * (T_g[:-1] + T_g[1:] + F_bar[:, None] * (t_m[:-1] + t_m[1:]))
    lchec = np.diff(L, axis=0) - impulse
    return MuscleRun(
        integrator=integrator,
        dt=dt,
        time=times,
        coordinates=q,
        muscle_length=l_m,
        cc_length=x,
        force=F,
        activation=act,
        energy=E,
        work=work,
        echec=echec,
        eerr=eerr,
        echec_state=state,
        wall_time_s=_time.perf_counter() - start,
        angular_momentum=L,
        lchec=lchec,
    )


# -- benchmark -----------------------------------------------------------------------------------
def run_summary(run: MuscleRun) -> dict:
    """Scalar figures of a run: max |Echec| (J), its relative forms, max |Lchec|, time."""
    scale_W = float(np.sum(np.abs(run.work)))
    out = {
        "integrator": run.integrator,
        "dt_s": run.dt,
        "n_steps": len(run.time) - 1,
        "wall_time_s": run.wall_time_s,
        "max_abs_echec_J": float(np.max(np.abs(run.echec))),
        "max_abs_echec_rel_total_work": float(np.max(np.abs(run.echec))) / scale_W,
        "median_abs_eerr_percent": float(np.nanmedian(np.abs(run.eerr))),
        "max_abs_echec_state_J": float(np.nanmax(np.abs(run.echec_state)))
        if np.any(np.isfinite(run.echec_state))
        else None,
        "total_muscle_work_J": float(np.sum(run.work)),
        "max_muscle_shortening_m": float(run.muscle_length[0] - run.muscle_length.min()),
    }
    if run.lchec is not None:
        L_scale = float(np.max(np.linalg.norm(run.angular_momentum, axis=1)))
        lmax = float(np.max(np.linalg.norm(run.lchec, axis=1)))
        out["max_abs_lchec_Nms"] = lmax
        out["max_abs_lchec_rel"] = lmax / L_scale
    return out


def _summary_or_failure(run: Callable[[], MuscleRun], integrator: str) -> dict:
    try:
        return run_summary(run())
    except SimulationError as exc:  # a diverging baseline is a result, not a crash
        return {"integrator": integrator, "failed": str(exc)}


def bench_examples(
    e1_dt: float = 1e-3,
    e2_dt: float = 1e-4,
    e2b_t_end: float = 100.0,
    e2b_integrators: tuple[str, ...] = ("variational", "rk4"),
    e2b_period: float = 1.0,
) -> dict:
    """All examples with every integrator: E1 (three cases), E2a (1 s), E2b (square-wave
    stimulus of ``e2b_period`` s over ``e2b_t_end`` s, by default only variational and RK4:
    1e6 steps each, several minutes). For ``make bench``.

    Returns
    -------
    ``{"E1a": {integrator: summary}, ..., "E2a": {...}, "E2b": {...}}`` of :func:`run_summary`;
    an integrator that fails (RK4 is unstable on the stiff CC dynamics of E1b_mass at
    dt = 1e-3) gets ``{"failed": message}``.
    """
    out: dict = {}
    for name, case in E1_CASES.items():
        out[name] = {
            k: _summary_or_failure(
                lambda k=k, c=case: simulate_point_mass(
                    c["mass"], c["gearing"], e1_dt, c["t_end"], k
                ),
                k,
            )
            for k in INTEGRATORS
        }
    out["E2a"] = {
        k: _summary_or_failure(lambda k=k: simulate_arm_lift(e2_dt, 1.0, k), k) for k in INTEGRATORS
    }
    out["E2b"] = {
        k: _summary_or_failure(
            lambda k=k: simulate_arm_lift(
                e2_dt, e2b_t_end, k, stimulus="square", period=e2b_period
            ),
            k,
        )
        for k in e2b_integrators
    }
    return out
