"""Muscle paths in joint space: every length as a function of the angles of the joints it spans.

A path's length depends only on where its bodies are relative to each other: it does not change
when they all move rigidly together. On the constraint manifold their relative placement is a
function of the angles of the joints between them, so there

    l(q) = l~(theta(q)),    l~(theta) = l(q(theta)),

with ``theta(q)`` the angles of those joints computed from the directors
(:meth:`biooc.mechanics.chain.Chain.joint_angles`) and ``q(theta)`` the configuration of these
angles with every other joint at zero (:meth:`~biooc.mechanics.chain.Chain.configuration`).
Both sides are functions on all of R^12K that agree on the manifold, so they have the same
derivatives along it: the reduced force map ``P(q)^T dl/dq^T`` of the discrete equations of
motion (6.23)-(6.24), which only ever see the force through the null space ``P``, and hence the
optimum, the lengths, forces and reduced residuals at it, are the same to round-off. Off the
manifold (Ipopt's iterates before they converge) the two extensions differ.

What the joint-space form buys is a bottleneck: the elbow muscles of the arm depend on the 36
coordinates of upper arm and forearm, but on two angles. The transcription
(:mod:`biooc.transcription.nodes`) evaluates ``theta`` per node as the inner part of its node
functions, and their exact Hessian is assembled by the chain rule over that inner part
(:func:`biooc.transcription.cache_store.build_derivatives`): the second and third derivatives
of the wrapped paths are taken with respect to two angles instead of 36 coordinates. For
arm_lift with ``path: smooth`` the Hessian of its DEL block shrinks from 898,655 to about
183,000 SX instructions, as many as with straight lines.

It is not used (:func:`joint_space_paths` returns None) where a path spans a spherical or free
joint (their angles are singular at gimbal lock), where the muscles span no joint, or where the
two forms disagree at sampled configurations (a path fixed to the ground beyond the joints the
muscles span, say; the angles then run down from the ground). Post-processing (forces, lengths,
directions, joint reactions) always uses the paths in the bodies' coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from biooc.mechanics.chain import Chain
from biooc.mechanics.joints import CardanJoint, RevoluteJoint

CHECK_SAMPLES = 8
"""Configurations (random joint angles, fixed seed) at which both forms must agree."""

CHECK_TOLERANCE = 1e-11
"""Largest length difference (m) accepted at those configurations."""


@dataclass(frozen=True)
class JointSpacePaths:
    """The muscle lengths of a chain as functions of the angles of the joints they span.

    Attributes
    ----------
    joints : the joints whose angles the lengths depend on, in the chain's order.
    n_angles : how many angles (rad) that is.
    angles : Function q (12K) -> theta (n_angles), the angles computed from the directors.
    angle_jacobian : Function q -> d theta / d q (n_angles, 12K).
    path : Function theta -> (lengths (n_muscles) m, d lengths / d theta (n_muscles, n_angles)).
    """

    joints: tuple[str, ...]
    n_angles: int
    angles: ca.Function
    angle_jacobian: ca.Function
    path: ca.Function


def _ancestors(chain: Chain, body: str) -> list[str]:
    """The joints from ``body`` down to the ground, nearest first."""
    by_child = {j.child: j for j in chain.joints}
    out = []
    while body in by_child:
        j = by_child[body]
        out.append(j.name)
        if j.parent is None:
            break
        body = j.parent
    return out


def _spanned_joints(chain: Chain, bodies: list[str], to_ground: bool) -> list[str]:
    """The joints between ``bodies`` (up to their lowest common ancestor), or, with
    ``to_ground``, between them and the ground; in the chain's order."""
    chains = [_ancestors(chain, b) for b in bodies]
    common = set.intersection(*(set(c) for c in chains)) if chains and not to_ground else set()
    names = {j for c in chains for j in c if j not in common}
    return [j.name for j in chain.joints if j.name in names]


def _build(chain: Chain, lengths: ca.Function, joints: list[str]) -> JointSpacePaths:
    q = ca.SX.sym("q", chain.n_q)
    angle_map = chain.joint_angles(q)
    theta_q = ca.vertcat(*[angle_map[j] for j in joints])
    n = theta_q.shape[0]
    theta = ca.SX.sym("theta", n)
    full = ca.SX.zeros(chain.n_dof)
    k = 0
    for j in joints:
        sl = chain.dof_slices[j]
        full[sl] = theta[k : k + sl.stop - sl.start]
        k += sl.stop - sl.start
    ell = lengths(chain.configuration(full))
    opts = {"cse": True}
    outputs = [ell, ca.jacobian(ell, theta)]
    return JointSpacePaths(
        joints=tuple(joints),
        n_angles=n,
        angles=ca.Function("path_angles", [q], [theta_q], ["q"], ["theta"], opts),
        angle_jacobian=ca.Function(
            "path_angle_jacobian", [q], [ca.jacobian(theta_q, q)], ["q"], ["dtheta_dq"], opts
        ),
        path=ca.Function(
            "joint_space_path", [theta], outputs, ["theta"], ["length", "dlength_dtheta"], opts
        ),
    )


def _agrees(chain: Chain, lengths: ca.Function, js: JointSpacePaths) -> bool:
    """Both forms give the same lengths at sampled configurations of the manifold."""
    rng = np.random.default_rng(20141)
    configuration = chain.configuration_function()
    for _ in range(CHECK_SAMPLES):
        q = np.asarray(configuration(rng.uniform(-np.pi, np.pi, chain.n_dof))).ravel()
        direct = np.asarray(lengths(q)).ravel()
        reduced = np.asarray(js.path(js.angles(q))[0]).ravel()
        if not np.all(np.abs(direct - reduced) <= CHECK_TOLERANCE):
            return False
    return True


def joint_space_paths(chain: Chain, lengths: ca.Function) -> JointSpacePaths | None:
    """The joint-space form of the muscle ``lengths`` (Function q -> lengths), or None where
    it is not used (see the module docstring)."""
    q = ca.SX.sym("q", chain.n_q)
    dependence = ca.jacobian(lengths(q), q).sparsity()
    columns = sorted(set(dependence.get_col()))
    bodies = sorted({chain.bodies[c // 12].name for c in columns})
    if not bodies:
        return None
    for to_ground in (False, True):
        joints = _spanned_joints(chain, bodies, to_ground)
        if not joints:
            continue
        kinds = [chain.joint_by_name[j] for j in joints]
        if not all(isinstance(j, (RevoluteJoint, CardanJoint)) for j in kinds):
            return None
        js = _build(chain, lengths, joints)
        if _agrees(chain, lengths, js):
            return js
    return None
