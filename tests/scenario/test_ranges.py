"""Numbers that parse but make no sense (issue 15.7): YAML booleans where numbers are
expected, magnitudes outside the plausible ranges of :mod:`biooc.scenario.ranges`, negative
torque bounds and criterion weights. Each is one located :class:`ScenarioError` naming the
field and the range, raised by the loader before anything is built."""

from __future__ import annotations

from pathlib import Path

import pytest

from biooc.errors import ScenarioError
from biooc.scenario.load import load_scenario
from tests.conftest import SCENARIOS

REACH = SCENARIOS / "reach.yaml"
PENDULUM = SCENARIOS / "pendulum3.yaml"


def _mutated(tmp_path: Path, scenario: Path, old: str, new: str) -> Path:
    text = scenario.read_text()
    assert text.count(old) == 1, old
    path = tmp_path / "mutated.yaml"
    path.write_text(text.replace(old, new))
    return path


def _error(path: Path) -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}:")
    return message


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("  steps: 26\n", "  steps: true\n", "problem.steps"),
        ("elbow: 20,", "elbow: yes,", "problem.actuation.elbow"),
        ("tol: 1.0e-8", "tol: true", "solver.tol"),
        ("[0.05, 0.40, -0.15]", "[0.05, true, -0.15]", "problem.final.points[0].target[1]"),
        ("min_deg: [0, -90]", "min_deg: [false, -90]", "problem.joint_limits.elbow.min_deg[0]"),
        ("criteria: {effort: 1.0}", "criteria: {effort: true}", "problem.criteria.effort"),
        ("radius: 0.045}", "radius: on}", "model.bodies[0].shape.radius"),
    ],
)
def test_a_yaml_boolean_is_not_a_number(tmp_path, old, new, field):
    message = _error(_mutated(tmp_path, REACH, old, new))
    assert f"{field}: expected a number, found the YAML boolean" in message


def test_booleans_stay_booleans_where_a_boolean_is_expected(tmp_path):
    path = _mutated(tmp_path, REACH, "    rest: true\n", "    rest: false\n")
    assert load_scenario(path).spec.problem.final.rest is False


@pytest.mark.parametrize(
    ("old", "new", "field", "words"),
    [
        ("elbow: 20,", "elbow: -20,", "problem.actuation.elbow", "must be positive"),
        ("elbow: 20,", "elbow: 0,", "problem.actuation.elbow", "(0, 1e+06] N m"),
        ("criteria: {effort: 1.0}", "criteria: {effort: -1.0}", "problem.criteria.effort",
         "would maximise"),
        ("length: 0.30,", "length: 1.0e+200,", "model.bodies[0].shape.length", "[1e-05, 100] m"),
        ("radius: 0.045}", "radius: 1.0e-300}", "model.bodies[0].shape.radius", "[1e-05, 100] m"),
        ("gravity: [0, 0, -9.81]", "gravity: [0, 0, -1.0e+30]", "model.gravity[2]",
         "[-1000, 1000] m/s^2"),
        ("tol: 1.0e-8", "tol: 1.0e+200", "solver.tol", "|x| <= 1e+12"),
        ("point_child: [0, 0, 0.15]", "point_child: [0, 0, 1.0e+9]",
         "model.joints[0].point_child[2]", "[-100, 100] m"),
        ("{name: hand, shape: {kind: cuboid, size: [0.03, 0.08, 0.18]}}",
         "{name: hand, mass: 1.0e+300, inertia: [1, 1, 1]}", "model.bodies[2].mass",
         "[1e-06, 10000] kg"),
        ("{name: hand, shape: {kind: cuboid, size: [0.03, 0.08, 0.18]}}",
         "{name: hand, mass: 0.5, inertia: [1.0e-300, 1.0e-300, 1.0e-300]}",
         "model.bodies[2].inertia[0]", "[1e-14, 10000] kg m^2"),
        ("{name: hand, shape: {kind: cuboid, size: [0.03, 0.08, 0.18]}}",
         "{name: hand, shape: {kind: cuboid, size: [0.03, 0.08, 0.18]}, density: 1.0e+300}",
         "model.bodies[2].density", "[1, 100000] kg/m^3"),
    ],
)  # fmt: skip
def test_numbers_outside_their_plausible_range(tmp_path, old, new, field, words):
    message = _error(_mutated(tmp_path, REACH, old, new))
    assert f"{field}: " in message
    assert words in message


def test_the_shipped_scenarios_and_variants_are_within_range():
    for path in sorted(SCENARIOS.glob("*.yaml")):
        loaded = load_scenario(path)
        for variant in loaded.spec.variants:
            load_scenario(path, variant=variant)


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("length: 0.3, radius: 0.02", "length: 1.0e+150, radius: 1.0e+150"),
        ("length: 0.3, radius: 0.02", "length: 1.0e-150, radius: 1.0e-150"),
        ("point_child: [0, 0, 0.15], axis", "point_child: [0, 0, 1.0e+200], axis"),
    ],
)
def test_absurd_numbers_never_reach_the_numerics(tmp_path, old, new):
    """Near the float limit the mass matrix overflowed (OverflowError) or became singular
    (LinAlgError) while building; the loader refuses such a file first."""
    path = tmp_path / "absurd.yaml"
    text = PENDULUM.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    assert "plausible range" in _error(path)


# ----------------------------------------------------------------------------- corpus

_ODD = [1e300, -1e300, 1e-300, -1e-300, 1e12, 1e13, -5.0, 0.0, 1e-9, 3.0e8]


def _numeric_paths(node, prefix=()):
    if isinstance(node, dict):
        for k, v in node.items():
            if k not in ("variants", "criterion_overrides"):
                yield from _numeric_paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _numeric_paths(v, (*prefix, i))
    elif isinstance(node, int | float) and not isinstance(node, bool):
        yield prefix


def _build_corpus():
    import yaml

    docs = {p.stem: yaml.safe_load(p.read_text()) for p in sorted(SCENARIOS.glob("*.yaml"))}
    return {k: v for k, v in docs.items() if isinstance(v.get("model"), dict)}


_CORPUS = _build_corpus()


def test_odd_magnitudes_never_reach_the_numerics_as_tracebacks(tmp_path_factory):
    """Every numeric leaf of the shipped models (masses, sizes, points, gravity, bounds,
    weights, time steps) set to a magnitude near the float limit, zero or a negative value:
    the scenario loads and builds, or fails with one located error; never LinAlgError,
    OverflowError or a NaN mass matrix."""
    import copy

    import numpy as np
    import yaml
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from biooc.errors import BioocError
    from biooc.scenario.build import build_chain, build_simulation

    tmp = tmp_path_factory.mktemp("magnitudes")

    @settings(
        max_examples=150,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(data=st.data())
    def run(data):
        name = data.draw(st.sampled_from(sorted(_CORPUS)))
        doc = copy.deepcopy(_CORPUS[name])
        paths = [p for p in _numeric_paths(doc) if p[0] in ("model", "simulation", "problem")]
        path = data.draw(st.sampled_from(paths))
        node = doc
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = data.draw(st.sampled_from(_ODD))
        file = tmp / "odd.yaml"
        file.write_text(yaml.safe_dump(doc, sort_keys=False))
        try:
            spec = load_scenario(file).spec
            chain = build_chain(spec.model)
            assert np.all(np.isfinite(chain.mass_matrix))
            if spec.simulation is not None:
                build_simulation(spec, duration=3 * spec.simulation.dt)
        except BioocError as exc:
            assert "\n" not in str(exc)

    run()


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        ("mass: 0.05", "mass: 1.0e+300", "example.mass: point mass 1e+300 kg is outside"),
        ("gearing: 1.0", "gearing: 1.0e+9", "example.gearing: gearing 1e+09 is outside"),
        ("mass: 0.05", "mass: true", "example.mass: expected a number, found the YAML boolean"),
    ],
)
def test_muscle_example_files_have_ranges_too(tmp_path, old, new, words):
    """A point mass of 1e300 kg on the rat muscle ran Newton for minutes."""
    from biooc.examples.scenario import load_example

    path = _mutated(tmp_path, SCENARIOS / "examples" / "e1a.yaml", old, new)
    with pytest.raises(ScenarioError, match=words.replace("+", r"\+")):
        load_example(path)
