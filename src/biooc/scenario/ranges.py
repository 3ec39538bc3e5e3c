"""Physically plausible ranges of a scenario's numbers, checked after validation.

A number that parses can still make no sense: a mass of 1e300 kg overflows the mass matrix,
an inertia of 1e-300 kg m^2 makes it singular, a negative torque bound has no admissible
torque, a negative criterion weight maximises the criterion. Each range below is far wider
than any arm, finger or laboratory pendulum needs, and is named in the message.

===========================  ====================  ========================================
quantity                     range                 fields
===========================  ====================  ========================================
body mass                    :data:`MASS_KG`       mass, shape x density, + payload
principal inertia            :data:`INERTIA_KGM2`  inertia, from the shape
shape size, bone radius      :data:`SIZE_M`        shape dimensions, bone_radius
density                      :data:`DENSITY`       density
a position                   :data:`POSITION_M`    joint points, targets, reference point, ...
gravity                      :data:`GRAVITY`       model.gravity, per component
torque bound                 :data:`TORQUE_NM`     problem.actuation (null: unbounded)
criterion weight             :data:`WEIGHT`        problem.criteria (0 switches one off)
muscle example               MASS_KG, GEARING,     example.mass, .gearing, .period (checked
                             PERIOD_S              by :mod:`biooc.examples.scenario`)
any other number             :data:`ANY_NUMBER`    every number of the document
===========================  ====================  ========================================
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel

from biooc.scenario._base import field_error

MASS_KG = (1e-6, 1e4)
INERTIA_KGM2 = (1e-14, 1e4)
SIZE_M = (1e-5, 100.0)
DENSITY = (1.0, 1e5)  # kg/m^3: from aerogel to beyond osmium
POSITION_M = 100.0
GRAVITY = 1000.0  # m/s^2, per component
TORQUE_NM = (0.0, 1e6)  # exclusive lower end: a bound must admit some torque
WEIGHT = (0.0, 1e9)
GEARING = (1e-3, 1e3)  # 1, muscle examples
PERIOD_S = (1e-3, 1e3)  # s, the square-wave stimulus of the arm example
ANY_NUMBER = 1e12
"""Largest magnitude of any number in a scenario (the ranges above are tighter)."""

_SKIP = {"variants", "criterion_overrides"}  # merged before validation, checked there


def _range(loc: tuple, what: str, value: float, lo: float, hi: float, unit: str) -> None:
    if not lo <= value <= hi:
        msg = f"{what} {value:g} {unit} is outside the plausible range [{lo:g}, {hi:g}] {unit}"
        raise field_error(loc, msg.replace("  ", " "))


def _position(loc: tuple, v: Any) -> None:
    if v is None:
        return
    for i, c in enumerate(v):
        if abs(c) > POSITION_M:
            msg = (
                f"component {c:g} m is outside the plausible range [-{POSITION_M:g}, "
                f"{POSITION_M:g}] m"
            )
            raise field_error((*loc, i), msg)


def _every_number(node: Any, loc: tuple) -> None:
    if isinstance(node, BaseModel):
        for key in type(node).model_fields:
            if not loc and key in _SKIP:
                continue
            _every_number(getattr(node, key), (*loc, key))
    elif isinstance(node, dict):
        for k, v in node.items():
            _every_number(v, (*loc, k))
    elif isinstance(node, list | tuple):
        for i, v in enumerate(node):
            _every_number(v, (*loc, i))
    elif isinstance(node, int | float) and not isinstance(node, bool) and abs(node) > ANY_NUMBER:
        msg = f"{node:g} is beyond any plausible value (|x| <= {ANY_NUMBER:g})"
        raise field_error(loc, msg)


def check_bodies(model, loc: tuple = ("model",)) -> None:
    """Masses, inertias, sizes and densities of ``model.bodies`` within their ranges."""
    for i, body in enumerate(model.bodies):
        at = (*loc, "bodies", i)
        if body.shape is not None:
            _range((*at, "density"), "density", body.density, *DENSITY, "kg/m^3")
            for key, value in body.shape.model_dump().items():
                values = value if isinstance(value, list | tuple) else [value]
                if key in ("kind", "axis") or not all(isinstance(v, float) for v in values):
                    continue
                for k, v in enumerate(values):
                    where = (*at, "shape", key, *((k,) if len(values) > 1 else ()))
                    _range(where, f"shape {key}", v, *SIZE_M, "m")
        if body.bone_radius is not None:
            _range((*at, "bone_radius"), "bone radius", body.bone_radius, *SIZE_M, "m")
        mass, inertia = body.mass_properties()
        source = "mass" if body.mass is not None else "shape"
        _range((*at, source), f"body {body.name!r}: mass", mass, *MASS_KG, "kg")
        for k, J in enumerate(inertia):
            where = (*at, "inertia", k) if body.inertia is not None else (*at, "shape")
            _range(
                where, f"body {body.name!r}: inertia J{k + 1}{k + 1}", J, *INERTIA_KGM2, "kg m^2"
            )
    for k, joint in enumerate(model.joints):
        _position((*loc, "joints", k, "point_parent"), joint.point_parent)
        _position((*loc, "joints", k, "point_child"), joint.point_child)
    _position((*loc, "reference_point"), model.reference_point)
    for k, g in enumerate(model.gravity):
        if abs(g) > GRAVITY:
            msg = f"{g:g} m/s^2 is outside the plausible range [-{GRAVITY:g}, {GRAVITY:g}] m/s^2"
            raise field_error((*loc, "gravity", k), msg)


def check_problem(problem, loc: tuple = ("problem",)) -> None:
    """Torque bounds positive, criterion weights non-negative, targets within reach of the
    position range."""
    for joint, bound in problem.actuation.items():
        if bound is None:
            continue
        lo, hi = TORQUE_NM
        if not lo < bound <= hi:
            msg = (
                f"torque bound {bound:g} N m is outside ({lo:g}, {hi:g}] N m: the bound b is "
                "symmetric, -b <= tau <= b, so it must be positive (null: unbounded)"
            )
            raise field_error((*loc, "actuation", joint), msg)
    for name, spec in problem.criteria.items():
        weight = spec if isinstance(spec, int | float) else spec.weight
        at = (*loc, "criteria", name) + (() if isinstance(spec, int | float) else ("weight",))
        lo, hi = WEIGHT
        if not lo <= weight <= hi:
            msg = (
                f"criterion weight {weight:g} is outside [{lo:g}, {hi:g}]: the objective is "
                "minimised, so a negative weight would maximise the criterion"
            )
            raise field_error(at, msg)
    for key in ("initial", "final"):
        section = getattr(problem, key)
        points = [section.point] if key == "initial" else section.points
        for k, p in enumerate(points):
            if p is None:
                continue
            at = (*loc, key, "point") if key == "initial" else (*loc, key, "points", k)
            _position((*at, "point"), p.point)
            _position((*at, "target"), p.target)
    for k, hs in enumerate(problem.half_spaces):
        _position((*loc, "half_spaces", k, "point"), hs.point)
    if problem.circle is not None:
        _position((*loc, "circle", "center"), problem.circle.center)


def check_scenario(scenario) -> None:
    """Every range of this module on a validated :class:`~biooc.scenario.schema.Scenario`.

    Raises
    ------
    pydantic_core.PydanticCustomError
        ``biooc_field`` with the location of the first value out of range and the range.
    """
    check_bodies(scenario.model)
    if scenario.problem is not None:
        check_problem(scenario.problem)
    if scenario.simulation is not None:
        for name, position in scenario.simulation.initial.position.items():
            _position(("simulation", "initial", "position", name), position)
    _every_number(scenario, ())
