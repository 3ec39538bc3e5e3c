"""A plain numpy model of straight-line muscles, read from the scenario document itself (not
from the model objects built from it), for independent computations in the tests: the straight
line between the attachment points, an attachment with ``joint`` sitting in that joint's frame
(n1, n2 x n1, n2), which follows flexion but not pronation, Maas (2014) (9.9)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from biooc.muscles import hill
from biooc.scenario.load import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
ARM_LIFT = SCENARIOS / "arm_lift.yaml"


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


@dataclass(frozen=True)
class NumpyAttachment:
    """An attachment point: body index and components; with a joint frame, the parent's
    index and first axis (n1, parent components) and the child axis (n2, body components)."""

    body: int
    point: np.ndarray
    parent: int | None = None
    n1: np.ndarray | None = None
    n2: np.ndarray | None = None

    def frame(self, q: np.ndarray) -> np.ndarray:
        """(3, 3) columns: the basis in which ``point`` is given."""
        qb = q[12 * self.body : 12 * self.body + 12]
        R = qb[3:].reshape(3, 3).T  # columns d1, d2, d3
        if self.parent is None:
            return R
        qp = q[12 * self.parent : 12 * self.parent + 12]
        n1 = qp[3:].reshape(3, 3).T @ self.n1
        n2 = R @ self.n2
        return np.column_stack([n1, np.cross(n2, n1), n2])

    def position(self, q: np.ndarray) -> np.ndarray:
        return q[12 * self.body : 12 * self.body + 3] + self.frame(q) @ self.point

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """d position / dq, (3, 12K), by hand."""
        J = np.zeros((3, q.size))
        k, p = self.body, self.point
        J[:, 12 * k : 12 * k + 3] = np.eye(3)
        if self.parent is None:
            for i in range(3):
                J[:, 12 * k + 3 + 3 * i : 12 * k + 6 + 3 * i] = p[i] * np.eye(3)
            return J
        e1, _, e3 = self.frame(q).T
        # x = phi + p0 n1 + p1 (n2 x n1) + p2 n2, n1 = sum a_i d_i(parent), n2 = sum b_i d_i
        dx_dn1 = p[0] * np.eye(3) + p[1] * skew(e3)
        dx_dn2 = p[2] * np.eye(3) - p[1] * skew(e1)
        for i in range(3):
            pj = 12 * self.parent + 3 + 3 * i
            J[:, pj : pj + 3] += self.n1[i] * dx_dn1
            J[:, 12 * k + 3 + 3 * i : 12 * k + 6 + 3 * i] += self.n2[i] * dx_dn2
        return J


@dataclass(frozen=True)
class NumpyMuscle:
    name: str
    origin: NumpyAttachment
    insertion: NumpyAttachment
    parameters: hill.MuscleParameters

    def line(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """Length (m) and unit vector from origin to insertion."""
        d = self.insertion.position(q) - self.origin.position(q)
        length = float(np.linalg.norm(d))
        return length, d / length

    def length(self, q: np.ndarray) -> float:
        return self.line(q)[0]

    def length_gradient(self, q: np.ndarray) -> np.ndarray:
        """dl/dq (12K,) by hand: e . (dx_i/dq - dx_o/dq)."""
        _, e = self.line(q)
        return e @ (self.insertion.jacobian(q) - self.origin.jacobian(q))


def load_line(path, variant: str | None = None):
    """A shipped muscle scenario with straight-line paths (``model.muscle_path: line``): this
    file checks the transcription against an independent numpy model of straight muscles (the
    smooth paths are checked in test_smooth_path.py). Without a variant it is the scenario's
    ``line`` variant, which also carries its solver options for straight paths (shelf: the
    adaptive barrier update)."""
    loaded = load_scenario(path, variant=variant or "line")
    loaded.spec.model.muscle_path = "line"
    return loaded


def numpy_muscles(spec) -> list[NumpyMuscle]:
    """The muscles of a scenario's model section: geometry and Hill parameters (PCSA m^2)."""
    bodies = [b.name for b in spec.model.bodies]
    joints = {j.name: j for j in spec.model.joints}

    def attachment(a) -> NumpyAttachment:
        point = np.asarray(a.point, float)
        if a.joint is None:
            return NumpyAttachment(bodies.index(a.body), point)
        j = joints[a.joint]
        assert j.type == "cardan" and j.child == a.body
        n1, n2 = (np.asarray(v, float) / np.linalg.norm(v) for v in j.axes)
        return NumpyAttachment(bodies.index(a.body), point, bodies.index(j.parent), n1, n2)

    out = []
    for m in spec.model.muscles:
        assert (getattr(spec.model, "muscle_path", None) or m.path) == "line"
        extra = {} if m.v_max is None else {"v_max": m.v_max}
        parameters = hill.MuscleParameters(
            name=m.name,
            l_opt=m.l_opt,
            l_min_ratio=m.l_min_ratio if m.l_min_ratio is not None else hill.L_MIN_RATIO,
            F_max=m.f_max,
            PCSA=m.pcsa_cm2 * 1e-4,
            k_p=m.k_p,
            **extra,
        )
        out.append(NumpyMuscle(m.name, attachment(m.origin), attachment(m.insertion), parameters))
    return out


def lengths(muscles: list[NumpyMuscle], q: np.ndarray) -> np.ndarray:
    """(n_nodes, n_muscles) for q (n_nodes, 12K)."""
    return np.array([[m.length(qn) for m in muscles] for qn in np.atleast_2d(q)])


def hill_forces(muscles, q: np.ndarray, act: np.ndarray, dt: float):
    """Tension F_n (6.19) with l = l(q_n), v = (l(q_n+1) - l(q_n))/dt; also v, fl, fv."""
    L = lengths(muscles, q)
    V = np.diff(L, axis=0) / dt
    F, fl, fv = np.zeros_like(V), np.zeros_like(V), np.zeros_like(V)
    for n in range(V.shape[0]):
        for k, m in enumerate(muscles):
            p = m.parameters
            F[n, k] = float(hill.muscle_force(act[n, k], L[n, k], V[n, k], p))
            fl[n, k] = float(hill.force_length(L[n, k], p.l_opt, p.l_min))
            fv[n, k] = float(hill.force_velocity(V[n, k], p.v_max, p.gamma, p.B1, p.B2, p.B3))
    return F, L, V, fl, fv


def configuration_function(chain) -> ca.Function:
    th = ca.SX.sym("theta", chain.n_dof)
    return ca.Function("configuration", [th], [chain.configuration(th)])


def chain_function(chain, name: str) -> ca.Function:
    qs = ca.SX.sym("q", chain.n_q)
    return ca.Function(name, [qs], [getattr(chain, name)(qs)])
