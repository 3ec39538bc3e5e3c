"""Cross references between the sections of a scenario (criterion overrides, problem and
simulation against the model) and physical sanity of its ``problem`` section, checked by
:class:`~biooc.scenario.schema.Scenario` before anything is built: names of bodies, joints
and criteria (with "did you mean"), angle counts, and targets within the reach of the chain.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING, Any

from biooc.scenario._base import GROUND, field_error, unknown_name
from biooc.scenario.loads import HarmonicLoad, TableLoad

if TYPE_CHECKING:
    from biooc.model import ModelSpec
    from biooc.problem import ProblemSpec
    from biooc.simulation import SimulationSpec


def check_scenario_references(
    model: ModelSpec,
    problem: ProblemSpec | None,
    simulation: SimulationSpec | None,
    criterion_overrides: dict[str, Any],
) -> None:
    """Names across sections: criterion overrides name known criteria; the problem's and the
    simulation's joints, bodies and loads are the model's, with the right widths."""
    from biooc.transcription.criteria import CRITERIA

    for name in criterion_overrides:
        if name not in CRITERIA:
            msg = unknown_name("criterion", "criteria", name, list(CRITERIA))
            raise field_error(("criterion_overrides", name), msg)
    if problem is not None:
        check_problem_references(model, problem)
    if simulation is None:
        return
    joints = {j.name: j for j in model.joints}
    base = ("simulation", "initial")
    initial = simulation.initial
    sections: list[tuple[str, dict[str, Any], str]] = [
        ("angles_deg", initial.angles_deg, "n_angles"),
        ("position", initial.position, ""),
        ("velocity", initial.velocity, "n_dof"),
    ]
    for key, entries, count in sections:
        for name, values in entries.items():
            loc = (*base, key, name)
            if name not in joints:
                raise field_error(loc, unknown_name("joint", "joints", name, list(joints)))
            joint = joints[name]
            if not count:
                if joint.type != "free":
                    msg = f"position is for free joints only; joint {name!r} is {joint.type}"
                    raise field_error(loc, msg)
                continue
            expected = getattr(joint, count)
            if len(values) != expected:
                msg = (
                    f"{joint.type} joint {name!r} takes {expected} {key} values, "
                    f"found {len(values)}"
                )
                raise field_error(loc, msg)
    for i, load in enumerate(simulation.loads):
        loc = ("simulation", "loads", i)
        if load.joint not in joints:
            msg = unknown_name("joint", "joints", load.joint, list(joints))
            raise field_error((*loc, "joint"), msg)
        joint = joints[load.joint]
        n = joint.n_dof
        torque = load.torque
        widths: list[tuple[tuple[str | int, ...], int]]
        if isinstance(torque, TableLoad):
            widths = [(("values", r), len(row)) for r, row in enumerate(torque.values)]
        elif isinstance(torque, HarmonicLoad):
            widths = [(("amplitude",), len(torque.amplitude))]
            if torque.offset is not None:
                widths.append((("offset",), len(torque.offset)))
        else:
            widths = [((), torque.width())]
        for sub, width in widths:
            if width != n:
                msg = (
                    f"{joint.type} joint {load.joint!r} has {n} dof, so its load needs "
                    f"{n} components, found {width}"
                )
                raise field_error((*loc, "torque", *sub), msg)
    return


def check_problem_references(model: ModelSpec, problem: ProblemSpec) -> None:
    """Names in the problem section refer to the model's bodies and joints."""
    from biooc.transcription.criteria import CRITERIA

    joints = {j.name: j for j in model.joints}
    bodies = [b.name for b in model.bodies]
    base: tuple[str | int, ...] = ("problem",)

    def body(loc, name):
        if name not in bodies:
            raise field_error((*base, *loc), unknown_name("body", "bodies", name, bodies))

    def joint(loc, name):
        if name not in joints:
            raise field_error((*base, *loc), unknown_name("joint", "joints", name, list(joints)))
        return joints[name]

    for name, values in problem.initial.angles_deg.items():
        j = joint(("initial", "angles_deg", name), name)
        if len(values) != j.n_angles:
            msg = f"{j.type} joint {name!r} takes {j.n_angles} angles, found {len(values)}"
            raise field_error((*base, "initial", "angles_deg", name), msg)
    if problem.initial.point is not None:
        body(("initial", "point", "body"), problem.initial.point.body)
    for key, items in (("initial", problem.initial.directors), ("final", problem.final.directors)):
        for i, d in enumerate(items):
            body((key, "directors", i, "body"), d.body)
    for i, p in enumerate(problem.final.points):
        body(("final", "points", i, "body"), p.body)
    for name in problem.actuation:
        j = joint(("actuation", name), name)
        if j.type == "free":
            raise field_error((*base, "actuation", name), "a free joint cannot be actuated here")
    for name, lim in problem.joint_limits.items():
        j = joint(("joint_limits", name), name)
        for key in ("min_deg", "max_deg"):
            found = len(getattr(lim, key))
            if found != j.n_angles:
                msg = f"{j.type} joint {name!r} has {j.n_angles} angles, found {found}"
                raise field_error((*base, "joint_limits", name, key), msg)
    if problem.circle is not None:
        body(("circle", "body"), problem.circle.body)
    for i, h in enumerate(problem.half_spaces):
        body(("half_spaces", i, "body"), h.body)
    for i, d in enumerate(problem.directors):
        body(("directors", i, "body"), d.body)
    for key in ("criteria", "criterion_options"):
        for name, spec in getattr(problem, key).items():
            if name not in CRITERIA:
                raise field_error(
                    (*base, key, name), unknown_name("criterion", "criteria", name, list(CRITERIA))
                )
            if not isinstance(spec, float | int) and spec.body is not None:
                body((key, name, "body"), spec.body)
    if problem.log_spiral is not None:
        body(("log_spiral", "body"), problem.log_spiral.body)
    targets = [(("final", "points", i), p) for i, p in enumerate(problem.final.points)]
    if problem.initial.point is not None:
        targets.append((("initial", "point"), problem.initial.point))
    for loc, p in targets:
        _check_reach(model, (*base, *loc), p.body, p.point, p.target)


_REACH_TOL = 1e-6  # m: a target exactly at full stretch is reachable


def _norm(v) -> float:
    return math.sqrt(sum(c * c for c in v))


def _check_reach(model: ModelSpec, loc: tuple[str | int, ...], body: str, point, target) -> None:
    """A body point's target must lie within the reach of the chain from its ground joint:
    the sum of the distances between consecutive joint points along the chain, plus the
    point's distance from its body's joint. Chains on a free joint reach everywhere."""
    parent_joint = {j.child: j for j in model.joints}
    path = []
    current = body
    while current != GROUND:
        j = parent_joint[current]
        if j.type == "free":
            return
        path.append(j)
        current = j.parent
    path.reverse()  # root joint first
    reach = 0.0
    for j, nxt in itertools.pairwise(path):
        a, b = j.point_child, nxt.point_parent  # both on body j.child
        reach += _norm([x - y for x, y in zip(a, b, strict=True)])
    reach += _norm([x - y for x, y in zip(point, path[-1].point_child, strict=True)])
    root = path[0].point_parent
    distance = _norm([x - y for x, y in zip(target, root, strict=True)])
    if distance > reach + _REACH_TOL:
        chain = " -> ".join([GROUND, *(j.child for j in path)])
        shown = ", ".join(f"{c:g}" for c in target)
        msg = (
            f"target [{shown}] m is {distance:.3g} m from joint {path[0].name!r}, beyond the "
            f"reach of the chain {chain} ({reach:.3g} m)"
        )
        raise field_error((*loc, "target"), msg)
