"""Tests of the scenario schema: mass properties, joint rules, cross references, loads."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.integrate import quad

from biooc.scenario.schema import (
    BodySpec,
    ConeShape,
    HarmonicLoad,
    JointSpec,
    PyramidShape,
    Scenario,
    SimulationSpec,
    TableLoad,
    field_path,
)

BASE: dict[str, Any] = {
    "biooc": 1,
    "name": "pendulum2",
    "model": {
        "bodies": [
            {"name": "upperarm", "shape": {"kind": "cylinder", "length": 0.3, "radius": 0.04}},
            {"name": "forearm", "shape": {"kind": "cuboid", "size": [0.03, 0.08, 0.25]}},
        ],
        "joints": [
            {
                "name": "shoulder",
                "type": "spherical",
                "child": "upperarm",
                "point_child": [0, 0, 0.15],
            },
            {
                "name": "elbow",
                "type": "cardan",
                "parent": "upperarm",
                "child": "forearm",
                "point_parent": [0, 0, -0.15],
                "point_child": [0, 0, 0.125],
                "axes": [[1, 0, 0], [0, 0, 2]],
            },
        ],
    },
    "simulation": {"dt": 0.01, "duration": 1.0},
}


def scenario(**changes: Any) -> dict[str, Any]:
    """A copy of BASE with dotted-path changes, e.g. ``**{"model.joints.1.child": "x"}``."""
    doc = copy.deepcopy(BASE)
    for dotted, value in changes.items():
        *parents, last = dotted.split(".")
        target: Any = doc
        for part in parents:
            target = target[int(part)] if isinstance(target, list) else target[part]
        if isinstance(target, list):
            target[int(last)] = value
        else:
            target[last] = value
    return doc


def first_error(doc: dict[str, Any]) -> tuple[str, str]:
    """Full field path and message of the first validation error of ``doc``."""
    with pytest.raises(ValidationError) as info:
        Scenario.model_validate(doc)
    err = info.value.errors()[0]
    loc = tuple(err["loc"])
    if err["type"] == "biooc_field":
        return field_path((*loc, *err["ctx"]["loc"])), err["ctx"]["detail"]
    return field_path(loc), err["msg"]


def test_base_scenario_is_valid() -> None:
    spec = Scenario.model_validate(BASE)
    assert spec.simulation is not None
    assert spec.simulation.n_steps == 100
    assert [j.n_dof for j in spec.model.joints] == [3, 2]
    assert spec.model.gravity == (0.0, 0.0, -9.81)


# --------------------------------------------------------------------------- mass properties


def test_cylinder_reference_values() -> None:
    body = BodySpec.model_validate(
        {"name": "b", "shape": {"kind": "cylinder", "length": 0.30, "radius": 0.045}}
    )
    m, inertia = body.mass_properties()
    assert m == pytest.approx(2.09937, rel=1e-5)
    assert inertia == pytest.approx((0.0168081, 0.0168081, 0.00212561), rel=1e-5)


def test_cuboid_reference_values() -> None:
    body = BodySpec.model_validate(
        {"name": "b", "shape": {"kind": "cuboid", "size": [0.03, 0.08, 0.18]}}
    )
    m, inertia = body.mass_properties()
    assert m == pytest.approx(0.4752, rel=1e-12)
    assert inertia == pytest.approx((0.00153648, 0.00131868, 0.00028908), rel=1e-6)


def _solid_of_slices(height: float, area, second_moment_transverse, second_moment_axial):
    """Mass properties of a solid built of thin slices along its axis (density 1), by quadrature.

    ``area(z)`` is the slice area at height z from the base; the second moments are those of
    the slice per unit thickness about its centre (transverse: about an in-plane axis).
    """
    m = quad(area, 0, height)[0]
    zc = quad(lambda z: z * area(z), 0, height)[0] / m
    J_t = quad(lambda z: second_moment_transverse(z) + (z - zc) ** 2 * area(z), 0, height)[0]
    J_a = quad(second_moment_axial, 0, height)[0]
    return m, zc, J_t, J_a


def test_cone_matches_slice_integration() -> None:
    L, r = 0.4, 0.07

    def radius(z: float) -> float:
        return r * (1 - z / L)

    m, zc, J_t, J_a = _solid_of_slices(
        L,
        lambda z: math.pi * radius(z) ** 2,
        lambda z: math.pi * radius(z) ** 4 / 4,
        lambda z: math.pi * radius(z) ** 4 / 2,
    )
    assert zc == pytest.approx(L / 4)
    mass, inertia = ConeShape(length=L, radius=r, axis=2).mass_properties(density=1.0)
    assert mass == pytest.approx(m, rel=1e-10)
    assert inertia == pytest.approx((J_t, J_a, J_t), rel=1e-10)


def test_pyramid_matches_slice_integration() -> None:
    h, b = 0.2, 0.09

    def edge(z: float) -> float:
        return b * (1 - z / h)

    m, zc, J_t, J_a = _solid_of_slices(
        h, lambda z: edge(z) ** 2, lambda z: edge(z) ** 4 / 12, lambda z: edge(z) ** 4 / 6
    )
    assert zc == pytest.approx(h / 4)
    mass, inertia = PyramidShape(base=b, height=h).mass_properties(density=1.0)
    assert mass == pytest.approx(m, rel=1e-10)
    assert inertia == pytest.approx((J_t, J_t, J_a), rel=1e-10)


@pytest.mark.parametrize(
    "shape",
    [
        {"kind": "cylinder", "length": 0.3, "radius": 0.05},
        {"kind": "cone", "length": 0.3, "radius": 0.05},
        {"kind": "pyramid", "base": 0.05, "height": 0.3},
    ],
)
def test_axis_permutes_the_principal_inertia(shape: dict[str, Any]) -> None:
    results = [BodySpec(name="b", shape={**shape, "axis": a}).mass_properties() for a in (1, 2, 3)]
    masses = {m for m, _ in results}
    assert len(masses) == 1
    for axis, (_, J) in zip((1, 2, 3), results, strict=True):
        axial = J[axis - 1]
        transverse = [J[i] for i in range(3) if i != axis - 1]
        assert axial == results[2][1][2]
        assert transverse == [results[2][1][0]] * 2


@pytest.mark.parametrize("kind", ["cylinder", "cuboid", "cone", "pyramid"])
def test_shape_inertia_satisfies_triangle_inequality_and_scales_with_density(kind: str) -> None:
    shape = {
        "cylinder": {"kind": "cylinder", "length": 0.01, "radius": 0.2},
        "cuboid": {"kind": "cuboid", "size": [0.3, 0.02, 0.1]},
        "cone": {"kind": "cone", "length": 0.5, "radius": 0.01},
        "pyramid": {"kind": "pyramid", "base": 0.4, "height": 0.01},
    }[kind]
    m1, J1 = BodySpec(name="b", shape=shape, density=1000).mass_properties()
    m2, J2 = BodySpec(name="b", shape=shape, density=2000).mass_properties()
    assert m2 == pytest.approx(2 * m1)
    assert np.allclose(J2, 2 * np.asarray(J1))
    # the inertia of the shape is itself a valid explicit inertia
    BodySpec(name="b", mass=m1, inertia=J1)


def test_explicit_mass_properties_are_returned() -> None:
    body = BodySpec(name="b", mass=2.0, inertia=(0.1, 0.2, 0.25))
    assert body.mass_properties() == (2.0, (0.1, 0.2, 0.25))


@pytest.mark.parametrize(
    ("fields", "expected"),
    [
        ({"mass": 1.0, "inertia": (0.1, 0.1, 0.3)}, "triangle inequality"),
        ({"mass": 1.0}, "together"),
        ({}, "needs a shape"),
        ({"shape": {"kind": "cone", "length": 1, "radius": 1}, "mass": 1.0}, "one or the other"),
    ],
)
def test_body_mass_source_rules(fields: dict[str, Any], expected: str) -> None:
    with pytest.raises(ValidationError, match=expected):
        BodySpec(name="b", **fields)


def test_non_positive_dimensions_are_rejected() -> None:
    doc = scenario(**{"model.bodies.0.shape.radius": 0.0})
    path, _ = first_error(doc)
    assert path == "model.bodies[0].shape.cylinder.radius"


# --------------------------------------------------------------------------- joints


def test_unit_axes_are_normalised() -> None:
    joint = JointSpec(name="j", type="cardan", child="b", axes=((0, 3, 0), (0, 0, -0.5)))
    assert joint.unit_axes == ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0))
    joint = JointSpec(name="j", type="revolute", child="b", axis=(1, 1, 0))
    assert np.linalg.norm(joint.unit_axis) == pytest.approx(1.0)
    assert joint.n_dof == 1


def test_cardan_axes_not_orthogonal() -> None:
    path, msg = first_error(scenario(**{"model.joints.1.axes": [[1, 0, 0], [1e-3, 0, 1]]}))
    assert path == "model.joints[1].axes"
    assert "orthogonal" in msg


def test_cardan_axes_orthogonal_within_tolerance_pass() -> None:
    Scenario.model_validate(scenario(**{"model.joints.1.axes": [[1, 0, 0], [1e-11, 0, 1]]}))


@pytest.mark.parametrize(
    ("changes", "path", "expected"),
    [
        ({"model.joints.1.axes": [[0, 0, 0], [0, 0, 1]]}, "model.joints[1].axes[0]", "non-zero"),
        ({"model.joints.1.type": "revolute"}, "model.joints[1].axis", "needs an axis"),
        ({"model.joints.0.axis": [1, 0, 0]}, "model.joints[0].axis", "revolute joints only"),
        ({"model.joints.0.type": "free"}, "model.joints[0]", ""),
    ],
)
def test_joint_type_rules(changes: dict[str, Any], path: str, expected: str) -> None:
    doc = scenario(**changes)
    if path == "model.joints[0]":  # a free joint is valid once it has no joint point
        Scenario.model_validate(doc)
        doc["model"]["joints"][0]["point_parent"] = [0, 0, 1]
        path, expected = "model.joints[0].point_parent", "no joint point"
    found, msg = first_error(doc)
    assert found == path
    assert expected in msg


def test_free_joint_needs_ground_parent() -> None:
    doc = scenario(**{"model.joints.1.type": "free", "model.joints.1.point_parent": [0, 0, 0]})
    del doc["model"]["joints"][1]["axes"]
    path, msg = first_error(doc)
    assert path == "model.joints[1].parent"
    assert "'ground'" in msg


# --------------------------------------------------------------------------- the joint tree


def test_unknown_body_suggests_close_match() -> None:
    path, msg = first_error(scenario(**{"model.joints.1.child": "forarm"}))
    assert path == "model.joints[1].child"
    assert "did you mean 'forearm'?" in msg
    assert "forearm, upperarm" in msg


def test_two_parents_are_rejected() -> None:
    doc = scenario(**{"model.joints.1.child": "upperarm", "model.joints.1.parent": "ground"})
    path, msg = first_error(doc)
    assert path == "model.joints[1].child"
    assert "'shoulder' and 'elbow'" in msg


def test_body_without_joint_is_rejected() -> None:
    doc = scenario()
    doc["model"]["joints"].pop()
    path, msg = first_error(doc)
    assert path == "model.bodies[1].name"
    assert "child of no joint" in msg


def test_cycle_is_rejected() -> None:
    doc = scenario(**{"model.joints.0.parent": "forearm"})
    path, msg = first_error(doc)
    assert path.startswith("model.joints[")
    assert path.endswith("].parent")
    assert "cycle" in msg
    assert "upperarm" in msg
    assert "forearm" in msg


def test_duplicate_names_are_rejected() -> None:
    path, _ = first_error(scenario(**{"model.bodies.1.name": "upperarm"}))
    assert path == "model.bodies[1].name"
    path, _ = first_error(scenario(**{"model.joints.1.name": "shoulder"}))
    assert path == "model.joints[1].name"


def test_unknown_keys_are_rejected() -> None:
    doc = scenario()
    doc["model"]["joints"][0]["axiss"] = [1, 0, 0]
    path, msg = first_error(doc)
    assert path == "model.joints[0].axiss"
    assert "Extra inputs" in msg


# --------------------------------------------------------------------------- simulation


def test_duration_not_multiple_of_dt() -> None:
    with pytest.raises(ValidationError, match="integer multiple"):
        SimulationSpec(dt=0.01, duration=1.005)
    # round-off in decimal inputs is not a mismatch
    assert SimulationSpec(dt=0.1, duration=0.3).n_steps == 3


@pytest.mark.parametrize(
    ("key", "values", "expected"),
    [
        ("angles_deg", {"elbow": [10.0]}, "takes 2 angles_deg values, found 1"),
        ("velocity", {"shoulder": [0.0, 1.0]}, "takes 3 velocity values, found 2"),
        ("position", {"shoulder": [0.0, 1.0, 0.0]}, "free joints only"),
        ("angles_deg", {"elbw": [1.0, 2.0]}, "did you mean 'elbow'?"),
    ],
)
def test_initial_state_checks(key: str, values: dict[str, Any], expected: str) -> None:
    doc = scenario(**{"simulation.initial": {key: values}})
    path, msg = first_error(doc)
    assert path == f"simulation.initial.{key}.{next(iter(values))}"
    assert expected in msg


@pytest.mark.parametrize(
    ("torque", "path"),
    [
        ([1.0, 2.0], "simulation.loads[0].torque"),
        (
            {"times": [0, 1], "values": [[0, 0, 0], [1, 1]]},
            "simulation.loads[0].torque.table.values[1]",
        ),
        ({"times": [0, 1], "values": [[0, 0], [1, 1]]}, "simulation.loads[0].torque.values[0]"),
        ({"amplitude": [1, 1], "frequency_hz": 1}, "simulation.loads[0].torque.amplitude"),
        (
            {"amplitude": [1, 1, 1], "frequency_hz": 1, "offset": [0, 0]},
            "simulation.loads[0].torque.harmonic.offset",
        ),
    ],
)
def test_load_width_must_match_joint_dof(torque: Any, path: str) -> None:
    # pydantic locations carry the union tag (table, harmonic); the loader strips it
    doc = scenario(**{"simulation.loads": [{"joint": "shoulder", "torque": torque}]})
    found, _ = first_error(doc)
    assert found == path


def test_load_on_unknown_joint() -> None:
    doc = scenario(**{"simulation.loads": [{"joint": "elbov", "torque": [1, 2]}]})
    path, msg = first_error(doc)
    assert path == "simulation.loads[0].joint"
    assert "did you mean 'elbow'?" in msg


def test_table_load_interpolates_and_holds() -> None:
    load = TableLoad(times=[0.0, 1.0, 3.0], values=[[0.0, 1.0], [2.0, 1.0], [-2.0, 0.0]])
    assert load.width() == 2
    for t in (0.0, 1.0, 3.0):
        row = load.values[load.times.index(t)]
        assert np.array_equal(load.value(t), row)
    assert np.allclose(load.value(0.5), [1.0, 1.0])
    assert np.array_equal(load.value(-5.0), load.value(0.0))
    assert np.array_equal(load.value(10.0), load.value(3.0))
    with pytest.raises(ValidationError, match="strictly increasing"):
        TableLoad(times=[0.0, 0.0], values=[[1.0], [1.0]])


def test_harmonic_load_is_periodic_and_matches_its_phase() -> None:
    load = HarmonicLoad(amplitude=[2.0, -1.0], frequency_hz=4.0, phase_deg=90, offset=[1.0, 0.0])
    assert np.allclose(load.value(0.0), [3.0, -1.0])
    for t in np.linspace(0, 1, 7):
        assert np.allclose(load.value(t), load.value(t + 0.25))
    assert np.allclose(HarmonicLoad(amplitude=[1.0], frequency_hz=1).value(0.0), [0.0])


def test_load_spec_kinds_are_dispatched_by_shape() -> None:
    doc = scenario(
        **{
            "simulation.loads": [
                {"joint": "elbow", "torque": [1.0, 2.0]},
                {"joint": "elbow", "torque": {"times": [0, 1], "values": [[0, 0], [1, 1]]}},
                {"joint": "shoulder", "torque": {"amplitude": [1, 0, 0], "frequency_hz": 2}},
            ]
        }
    )
    loads = Scenario.model_validate(doc).simulation.loads
    assert [type(ld.torque).__name__ for ld in loads] == [
        "ConstantLoad",
        "TableLoad",
        "HarmonicLoad",
    ]
    assert [ld.width() for ld in loads] == [2, 2, 3]
    assert np.array_equal(loads[0].value(123.0), [1.0, 2.0])


def test_field_path_format() -> None:
    assert field_path(("model", "joints", 2, "axis")) == "model.joints[2].axis"
    assert field_path(("simulation", "initial", "angles_deg", "a b")) == (
        "simulation.initial.angles_deg['a b']"
    )
