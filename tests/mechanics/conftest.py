"""Small models for the mechanics tests: one moving parent (free in space) and one child on
each joint type, and the same joints attached to the ground."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from biooc.mechanics.bodies import RigidBody
from biooc.mechanics.chain import Chain
from biooc.mechanics.joints import CardanJoint, FreeJoint, RevoluteJoint, SphericalJoint

JOINT_TYPES = ("spherical", "revolute", "cardan")


def make_joint(kind: str, parent, child: str, formulation: str):
    pp = [0.0, 0.1, -0.2] if parent else [0.05, 0.0, 0.1]
    pc = [0.02, -0.03, 0.15]
    if kind == "spherical":
        return SphericalJoint("j", parent, child, pp, pc, formulation=formulation)
    if kind == "revolute":
        return RevoluteJoint(
            "j", parent, child, pp, pc, formulation=formulation, axis=[1.0, 2.0, 0.5]
        )
    n1 = np.array([1.0, 0.0, 0.0])
    n2 = np.array([0.0, 0.6, 0.8])
    return CardanJoint(
        "j", parent, child, pp, pc, formulation=formulation, axis_parent=n1, axis_child=n2
    )


def make_chain(kind: str, grounded: bool, formulation: str) -> Chain:
    a = RigidBody("a", 1.3, (0.02, 0.03, 0.015))
    b = RigidBody("b", 0.7, (0.004, 0.006, 0.005))
    if grounded:
        return Chain([b], [make_joint(kind, None, "b", formulation)])
    root = FreeJoint("root", None, "a", formulation=formulation)
    return Chain([a, b], [root, make_joint(kind, "a", "b", formulation)])


def evaluator(chain: Chain, expr_builder, *sizes):
    syms = [ca.SX.sym(f"x{i}", s) for i, s in enumerate(sizes)]
    f = ca.Function("f", syms, [expr_builder(*syms)])

    def call(*args):
        return np.asarray(f(*args))

    return call


def random_configuration(chain: Chain, rng: np.random.Generator) -> np.ndarray:
    th = ca.SX.sym("th", chain.n_dof)
    f = ca.Function("conf", [th], [chain.configuration(th)])
    theta = rng.uniform(-1.2, 1.2, chain.n_dof)
    return np.asarray(f(theta)).ravel(), theta


@pytest.fixture(
    params=[
        (k, g, f) for k in JOINT_TYPES for g in (False, True) for f in ("relative", "independent")
    ],
    ids=lambda p: f"{p[0]}-{'ground' if p[1] else 'pair'}-{p[2]}",
)
def chain(request) -> Chain:
    return make_chain(*request.param)
