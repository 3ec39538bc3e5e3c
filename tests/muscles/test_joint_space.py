"""Muscle paths in joint space (:mod:`biooc.muscles.joint_space`): on the constraint manifold
the lengths and the reduced force maps P^T W are those of the paths in the bodies'
coordinates, for every path kind of the arm; the form is not used where it would be wrong or
singular; and the transcription's node functions built on it are the direct ones at
configurations of the manifold."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from biooc.mechanics.bodies import RigidBody
from biooc.mechanics.chain import Chain
from biooc.mechanics.joints import SphericalJoint
from biooc.muscles.actuation import MuscleSet
from biooc.muscles.geometry import Attachment, MuscleGeometry
from biooc.muscles.joint_space import joint_space_paths
from biooc.scenario.build import build_chain, build_muscles, build_problem
from biooc.scenario.load import load_scenario
from biooc.transcription.nodes import NodeFunctions
from tests.muscles.numpy_muscles import ARM_LIFT


def _arm(path: str):
    spec = load_scenario(ARM_LIFT).spec
    spec.model.muscle_path = path
    return spec, build_chain(spec.model), build_muscles(spec.model)


def _postures(chain: Chain, n: int, seed: int = 5) -> list[np.ndarray]:
    """Configurations of the manifold: random joint angles, the elbow within 0-150 deg
    flexion and +-80 deg pronation."""
    rng = np.random.default_rng(seed)
    configuration = chain.configuration_function()
    elbow = chain.dof_slices["elbow"]
    out = []
    for _ in range(n):
        theta = rng.uniform(-1.0, 1.0, chain.n_dof)
        theta[elbow] = rng.uniform([0.0, -1.4], [2.6, 1.4])
        out.append(np.asarray(configuration(theta)).ravel())
    return out


@pytest.mark.parametrize("path", ["line", "smooth", "wrap"])
def test_lengths_and_reduced_force_maps_equal_the_direct_ones_on_the_manifold(path):
    """30 postures x 7 muscles: lengths to 1e-12 m, P^T W to 1e-10 relative (the path's
    derivatives in joint space through d theta/dq, against CasADi's derivative of the path in
    the bodies' coordinates)."""
    _, chain, muscles = _arm(path)
    ms = MuscleSet(chain, muscles)
    js = joint_space_paths(chain, ms.lengths)
    assert js is not None and js.joints == ("elbow",) and js.n_angles == 2
    q = ca.SX.sym("q", chain.n_q)
    P = chain.null_space(q)
    length, dl = js.path(js.angles(q))
    reduced = ca.Function(
        "reduced", [q], [length, P.T @ ms.force_map(q), -P.T @ js.angle_jacobian(q).T @ dl.T]
    )
    for qk in _postures(chain, 30):
        l_js, W_direct, W_js = (np.asarray(v) for v in reduced(qk))
        assert np.abs(l_js.ravel() - np.asarray(ms.lengths(qk)).ravel()).max() <= 1e-12
        assert np.abs(W_js - W_direct).max() <= 1e-10 * np.abs(W_direct).max()


def test_a_path_over_two_joints_spans_both():
    """A muscle from the upper arm to the hand spans the elbow and the wrist."""
    _, chain, muscles = _arm("line")
    hand = MuscleGeometry(
        "long", Attachment("upper_arm", np.array([0.0, 0.02, 0.1])),
        Attachment("hand", np.array([0.0, 0.01, 0.0])),
    )  # fmt: skip
    extra = dataclasses.replace(muscles[0], geometry=hand)
    ms = MuscleSet(chain, [*muscles, extra])
    js = joint_space_paths(chain, ms.lengths)
    assert js is not None and js.joints == ("elbow", "wrist") and js.n_angles == 4
    for qk in _postures(chain, 5):
        direct = np.asarray(ms.lengths(qk)).ravel()
        assert np.abs(np.asarray(js.path(js.angles(qk))[0]).ravel() - direct).max() <= 1e-12


def test_not_used_over_a_spherical_joint():
    """Cardan angles of a spherical joint are singular at gimbal lock: such paths stay in
    the bodies' coordinates."""
    bodies = [RigidBody("a", 1.0, (0.01, 0.01, 0.01)), RigidBody("b", 1.0, (0.01, 0.01, 0.01))]
    joints = [
        SphericalJoint("j0", None, "a", np.zeros(3), np.array([0.0, 0.0, 0.1])),
        SphericalJoint("j1", "a", "b", np.array([0.0, 0.0, -0.1]), np.array([0.0, 0.0, 0.1])),
    ]
    chain = Chain(bodies, joints)
    _, _, muscles = _arm("line")
    geom = MuscleGeometry(
        "m", Attachment("a", np.array([0.02, 0.0, 0.0])), Attachment("b", np.array([0.02, 0, 0]))
    )
    ms = MuscleSet(chain, [dataclasses.replace(muscles[0], geometry=geom)])
    assert joint_space_paths(chain, ms.lengths) is None


@pytest.mark.parametrize("path", ["line", "smooth"])
def test_node_functions_equal_the_direct_ones_on_the_manifold(path):
    """The DEL and boundary momentum blocks of the transcription in joint space equal those
    in the bodies' coordinates at configurations of the manifold (they differ off it), and
    their Hessian is a fraction of the direct one (SX instructions)."""
    from biooc.transcription.cache_store import build_derivatives

    spec, chain, _ = _arm(path)
    problem = build_problem(spec.with_steps(6)).problem
    js, direct = NodeFunctions(problem), NodeFunctions(problem, joint_space=False)
    assert js.joint_space is not None and direct.joint_space is None
    rng = np.random.default_rng(11)
    qs = _postures(chain, 3, seed=12)
    n_c, n_m = problem.n_controls, problem.n_muscles
    cs = [rng.uniform(-1, 1, n_c) for _ in range(2)]
    acts = [rng.uniform(0.01, 1, n_m) for _ in range(2)]
    h, p0 = 0.02, rng.standard_normal(chain.n_q)
    cases = {
        "del_reduced": [*qs, *cs, *acts, h],
        "momentum_start": [qs[0], qs[1], cs[0], acts[0], h, p0],
        "momentum_end": [qs[0], qs[1], cs[0], acts[0], h],
    }
    for name, args in cases.items():
        a = np.asarray(getattr(js, name)(*args)).ravel()
        b = np.asarray(getattr(direct, name)(*args)).ravel()
        assert np.abs(a - b).max() <= 1e-10 * max(np.abs(b).max(), 1.0), name
    q_off = [qk + 1e-2 * rng.standard_normal(chain.n_q) for qk in qs]
    off = [np.asarray(f.del_reduced(*q_off, *cs, *acts, h)).ravel() for f in (js, direct)]
    assert np.abs(off[0] - off[1]).max() > 1e-6  # two different extensions off the manifold
    fn = js.del_reduced
    split = build_derivatives(fn, 7, js.splits[id(fn)]).hess.n_instructions()
    plain = build_derivatives(direct.del_reduced, 7).hess.n_instructions()
    assert split <= 0.5 * plain, (split, plain)
