"""Import of OpenSim models (:mod:`biooc.scenario.osim`), checked against OpenSim's own
numbers in ``tests/data/arm26_opensim_reference.json`` (written by ``python -m
biooc.bench.osim``, part of ``make bench``, with the optional ``opensim`` package)."""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biooc.errors import ScenarioError
from biooc.scenario.build import build_chain, build_muscles
from biooc.scenario.build_paths import coordinate_defaults_deg
from biooc.scenario.osim import import_osim
from biooc.scenario.osim_base import OSIM_TO_BIOOC, ball_angles, ball_coordinates
from biooc.scenario.schema import ModelSpec

ROOT = Path(__file__).resolve().parents[2]
ARM26 = ROOT / "models" / "arm26.osim"
REFERENCE = json.loads((ROOT / "tests" / "data" / "arm26_opensim_reference.json").read_text())
POINTS_AND_CYLINDERS = ("TRIlat", "TRImed", "BICshort", "BRA")
ELLIPSOID_BOUND = {"TRIlong": (0.0065, 0.0030), "BIClong": (0.0005, 0.0005)}
"""Worst length and moment arm errors (m) over the table of the muscles that wrap an
ellipsoid (imported as its inscribed sphere), measured: TRIlong 5.93 mm (shoulder 126 deg,
where OpenSim wraps two objects in sequence on constrained quadrants) / 2.52 mm (72 deg),
BIClong 0.31 / 0.13 mm (18 deg)."""
AS_ELLIPSOID_BOUND = {"TRIlong": (0.0050, 0.0080), "BIClong": (0.0001, 0.0005)}
"""The same with ``kind: ellipsoid`` (the ellipsoids themselves), measured: TRIlong 4.18 mm
/ 7.28 mm (both 126 deg), BIClong 0.030 / 0.35 mm."""


def _arm26(model: dict):
    spec = ModelSpec.model_validate(model)
    chain = build_chain(spec)
    muscles = build_muscles(spec)
    theta = ca.SX.sym("theta", chain.n_dof)
    q = chain.configuration(theta)
    lengths = ca.vertcat(*[m.geometry.length(chain, q) for m in muscles])
    coms = ca.vertcat(*[q[12 * i : 12 * i + 3] for i in range(len(chain.bodies))])
    f = ca.Function("arm26", [theta], [lengths, -ca.jacobian(lengths, theta), coms])
    return spec, chain, [m.name for m in muscles], f


@pytest.fixture(scope="module")
def arm26():
    return _arm26(import_osim(ARM26).model)


def test_shipped_model_is_the_shared_one():
    assert REFERENCE["model"] == "arm26.osim"
    assert REFERENCE["coordinates"] == ["r_shoulder_elev", "r_elbow_flex"]
    assert ARM26.read_bytes().startswith(b'<?xml version="1.0" encoding="UTF-8" ?>')


def test_mass_and_mass_centre_equal_opensim(arm26):
    spec, chain, _, f = arm26
    masses = np.array([b.mass for b in chain.bodies])
    assert masses.sum() == pytest.approx(REFERENCE["mass"], abs=1e-9)
    default = [c.angle(c.default) for j in spec.joints for c in j.coordinates]
    com = np.asarray(f(default)[2]).reshape(-1, 3)
    centre = masses @ com / masses.sum()
    assert np.abs(centre - OSIM_TO_BIOOC @ REFERENCE["mass_center"]).max() < 1e-9


def test_body_mass_centres_follow_opensim_at_every_posture(arm26):
    _, chain, _, f = arm26
    for p in REFERENCE["postures"]:
        com = np.asarray(f(p["q"])[2]).reshape(-1, 3)
        for k, b in enumerate(chain.bodies):
            assert np.abs(com[k] - OSIM_TO_BIOOC @ p["body_mass_center"][b.name]).max() < 1e-9


def _errors(arm26):
    _, _, names, f = arm26
    worst = {n: [0.0, 0.0] for n in names}
    for p in REFERENCE["postures"]:
        lengths, arms, _ = (np.asarray(x) for x in f(p["q"]))
        for k, n in enumerate(names):
            if n in p["opensim_discontinuous"]:
                continue  # OpenSim's own path jumps here
            worst[n][0] = max(worst[n][0], abs(lengths[k, 0] - p["length"][n]))
            worst[n][1] = max(worst[n][1], np.abs(arms[k] - p["moment_arm"][n]).max())
    return worst


def test_points_and_cylinder_paths_match_opensim(arm26):
    worst = _errors(arm26)
    for n in POINTS_AND_CYLINDERS:
        assert worst[n][0] < 1e-3, (n, worst[n])  # lengths within 1 mm
        assert worst[n][1] < 2e-3, (n, worst[n])  # moment arms within 2 mm


def test_ellipsoid_paths_stay_within_their_stated_error(arm26):
    worst = _errors(arm26)
    for n, (dl, dr) in ELLIPSOID_BOUND.items():
        assert worst[n][0] < dl and worst[n][1] < dr, (n, worst[n])


def test_ellipsoids_as_themselves_follow_opensim_closer():
    """``kind: ellipsoid`` on the imported entries (semi-axes and axes are imported) wraps
    the ellipsoids themselves: BIClong within 0.1 mm of OpenSim's table."""
    model = import_osim(ARM26).model
    for w in model["wrap_surfaces"]:
        if w.get("axes") is not None:
            w["kind"] = "ellipsoid"
    worst = _errors(_arm26(model))
    for n, (dl, dr) in AS_ELLIPSOID_BOUND.items():
        assert worst[n][0] < dl and worst[n][1] < dr, (n, worst[n])
    assert worst["BIClong"][0] < ELLIPSOID_BOUND["BIClong"][0] / 4


@pytest.mark.parametrize(("key", "value", "message"), [
    ("axes", None, "needs its semi-axes"),
    ("axes", "parallel", "non-zero and orthogonal"),
    ("ellipsoid", [0.02, 0.0, 0.02], "semi-axes > 0"),
])  # fmt: skip
def test_ellipsoid_entry_errors_name_the_surface(key, value, message):
    from pydantic import ValidationError

    model = import_osim(ARM26).model
    w = next(x for x in model["wrap_surfaces"] if x["name"] == "BIClonghh")
    w["kind"] = "ellipsoid"
    w[key] = [w["axes"][0]] * 3 if value == "parallel" else value
    with pytest.raises(ValidationError, match=message) as info:
        ModelSpec.model_validate(model)
    assert "BIClonghh" in str(info.value)


def test_moment_arm_is_minus_the_length_derivative(arm26):
    _, _, _, f = arm26
    h = 1e-6
    for p in REFERENCE["postures"][::7]:
        q = np.array(p["q"])
        arms = np.asarray(f(q)[1])
        for i in range(2):
            e = np.eye(2)[i] * h
            fd = -(np.asarray(f(q + e)[0]) - np.asarray(f(q - e)[0])).ravel() / (2 * h)
            assert arms[:, i] == pytest.approx(fd, abs=1e-7)


def test_import_records_sources_and_drops_markers():
    imported = import_osim(ARM26)
    assert "markers (1)" in imported.warning()
    assert imported.sources["bodies.r_humerus"].startswith("arm26.osim:")
    assert {m["name"] for m in imported.model["muscles"]} == {
        "TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA"}  # fmt: skip
    bra = next(m for m in imported.model["muscles"] if m["name"] == "BRA")
    assert bra["tendon_slack_length"] == 0.0535 and bra["v_max"] == pytest.approx(-0.858)


def _write(tmp_path, text: str) -> Path:
    out = tmp_path / "bad.osim"
    out.write_text(text)
    return out


def _renamed(tag: str, name: str, new_tag: str) -> str:
    """arm26 with the element ``<tag name="name">`` renamed to ``new_tag``."""
    text = ARM26.read_text()
    start = text.index(f'<{tag} name="{name}">')
    end = text.index(f"</{tag}>", start)
    body = text[start:end].replace(f"<{tag} ", f"<{new_tag} ", 1)
    return text[:start] + body + f"</{new_tag}>" + text[end + len(tag) + 3 :]


@pytest.mark.parametrize(
    ("tag", "name", "new_tag"),
    [
        ("CustomJoint", "r_elbow", "GimbalJoint"),
        ("Thelen2003Muscle", "BRA", "RigidTendonMuscle"),
        ("WrapCylinder", "TRI", "WrapTorus"),
        ("LinearFunction", "function", "SimmSpline"),
    ],
)
def test_unsupported_elements_name_themselves_and_their_line(tmp_path, tag, name, new_tag):
    path = _write(tmp_path, _renamed(tag, name, new_tag))
    with pytest.raises(ScenarioError) as info:
        import_osim(path)
    msg = str(info.value)
    line = next(i for i, t in enumerate(path.read_text().splitlines(), 1) if f"<{new_tag} " in t)
    assert f'<{new_tag} name="{name}">' in msg and f"bad.osim:{line}:" in msg
    assert "\n" not in msg


def test_malformed_xml_is_located(tmp_path):
    path = tmp_path / "broken.osim"
    path.write_text('<?xml version="1.0"?>\n<OpenSimDocument Version="40000">\n<Model>\n</Mod>\n')
    with pytest.raises(ScenarioError, match=r"broken.osim:4:"):
        import_osim(path)


_UNIVERSAL = """<UniversalJoint name="r_shoulder">
        <socket_parent_frame>base_offset</socket_parent_frame>
        <socket_child_frame>r_humerus_offset</socket_child_frame>
        <coordinates>
          <Coordinate name="r_shoulder_x"><default_value>0.1</default_value>
            <range>-1 1</range></Coordinate>
          <Coordinate name="r_shoulder_y"><default_value>0</default_value>
            <range>-0.5 0.8</range></Coordinate>
        </coordinates>
        FRAMES
      </UniversalJoint>"""
_BALL = """<BallJoint name="r_shoulder">
        <socket_parent_frame>base_offset</socket_parent_frame>
        <socket_child_frame>r_humerus_offset</socket_child_frame>
        <coordinates>
          <Coordinate name="r_shoulder_1"><default_value>0.1</default_value>
            <range>-0.8 0.8</range></Coordinate>
          <Coordinate name="r_shoulder_2"><default_value>-0.2</default_value>
            <range>-0.5 0.8</range></Coordinate>
          <Coordinate name="r_shoulder_3"><default_value>0.3</default_value>
            <range>-0.3 1.2</range></Coordinate>
        </coordinates>
        FRAMES
      </BallJoint>"""


def _synthetic_arm(shoulder: str) -> str:
    """arm26 with a UniversalJoint or BallJoint shoulder, a PinJoint elbow in rotated offset
    frames and a massive body welded to the forearm: the joint types and the weld merge."""
    shoulder_xml = {"universal": _UNIVERSAL, "ball": _BALL}[shoulder]
    text = ARM26.read_text()
    start = text.index('<CustomJoint name="r_shoulder">')
    end = text.index("</CustomJoint>", start) + len("</CustomJoint>")
    shoulder = text[start:end]
    frames = shoulder[shoulder.index("<frames>") : shoulder.index("</frames>") + len("</frames>")]
    text = text.replace(shoulder, shoulder_xml.replace("FRAMES", frames))
    start = text.index('<CustomJoint name="r_elbow">')
    end = text.index("</CustomJoint>", start) + len("</CustomJoint>")
    elbow = text[start:end]
    frames = elbow[elbow.index("<frames>") : elbow.index("</frames>") + len("</frames>")]
    frames = frames.replace(
        "<orientation>0 0 0</orientation>", "<orientation>0.3 -1.2 0.4</orientation>"
    )
    text = text.replace(
        elbow,
        f"""<PinJoint name="r_elbow">
        <socket_parent_frame>r_humerus_offset</socket_parent_frame>
        <socket_child_frame>r_ulna_radius_hand_offset</socket_child_frame>
        <coordinates>
          <Coordinate name="r_elbow_flex"><default_value>0.2</default_value>
            <range>0 2</range></Coordinate>
        </coordinates>
        {frames}
      </PinJoint>""",
    )
    weight = """<Body name="weight">
          <mass>0.8</mass><mass_center>0 -0.05 0</mass_center>
          <inertia>0.002 0.001 0.003 0 0 0</inertia>
        </Body>
      </objects>
      <groups />
    </BodySet>"""
    text = text.replace("</objects>\n\t\t\t<groups />\n\t\t</BodySet>", weight, 1)
    weld = """<WeldJoint name="hold">
          <socket_parent_frame>hand_frame</socket_parent_frame>
          <socket_child_frame>/bodyset/weight</socket_child_frame>
          <frames><PhysicalOffsetFrame name="hand_frame">
            <socket_parent>/bodyset/r_ulna_radius_hand</socket_parent>
            <translation>0 -0.2 0</translation><orientation>0 0 0</orientation>
          </PhysicalOffsetFrame></frames>
        </WeldJoint>
      </objects>
    </JointSet>"""
    return text.replace("</objects>\n\t\t</JointSet>", weld, 1)


@pytest.mark.parametrize("shoulder", ["universal", "ball"])
def test_joint_types_and_weld_follow_opensim(tmp_path, shoulder):
    """Pin (rotated frames), Universal or Ball and a weld merge, against OpenSim's own table
    (in a process of its own; skipped without the optional opensim package)."""
    import subprocess
    import sys

    if subprocess.run([sys.executable, "-c", "import opensim"], capture_output=True).returncode:
        pytest.skip("the optional extra biooc[opensim] (the opensim package) is absent")
    model = tmp_path / "synthetic.osim"
    model.write_text(_synthetic_arm(shoulder))
    table_file = tmp_path / "table.json"
    proc = subprocess.run(
        [sys.executable, "-m", "biooc.bench.osim", "--model", model, "--out", table_file],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    table = json.loads(table_file.read_text())
    spec = ModelSpec.model_validate(import_osim(model).model)
    kind = {"universal": "cardan", "ball": "spherical"}[shoulder]
    assert [j.type for j in spec.joints] == [kind, "revolute"]
    assert [b.name for b in spec.bodies] == ["r_humerus", "r_ulna_radius_hand"]
    chain = build_chain(spec)
    muscles = build_muscles(spec)
    coords = [c for j in spec.joints for c in j.coordinates]
    assert [c.name for c in coords] == table["coordinates"]
    theta = ca.SX.sym("theta", chain.n_dof)
    q = chain.configuration(theta)
    lengths = ca.vertcat(*[m.geometry.length(chain, q) for m in muscles])
    masses = np.array([b.mass for b in chain.bodies])
    centre = sum(masses[k] * q[12 * k : 12 * k + 3] for k in range(len(masses))) / masses.sum()
    f = ca.Function("f", [theta], [lengths, centre, q[0:3], q[12:15]])
    assert masses.sum() == pytest.approx(table["mass"], abs=1e-9)

    def angles(values):
        if shoulder == "universal":
            return [c.angle(v) for c, v in zip(coords, values, strict=True)]
        return [*ball_angles(values[:3]), coords[3].angle(values[3])]

    default = angles([c.default for c in coords])
    assert (
        np.abs(np.asarray(f(default)[1]).ravel() - OSIM_TO_BIOOC @ table["mass_center"]).max()
        < 1e-9
    )
    compared = 0
    for p in table["postures"]:
        th = angles(p["q"])
        lens, _, humerus, forearm = (np.asarray(x).ravel() for x in f(th))
        assert np.abs(humerus - OSIM_TO_BIOOC @ p["body_mass_center"]["r_humerus"]).max() < 1e-9
        # the forearm with the welded weight: the mass-weighted centre of the two
        c = p["body_mass_center"]
        merged = (
            1.534315 * np.array(c["r_ulna_radius_hand"]) + 0.8 * np.array(c["weight"])
        ) / 2.334315
        assert np.abs(forearm - OSIM_TO_BIOOC @ merged).max() < 1e-9
        for k, m in enumerate(muscles):
            if m.name in POINTS_AND_CYLINDERS and m.name not in p["opensim_discontinuous"]:
                assert abs(lens[k] - p["length"][m.name]) < 1e-3, (m.name, p["q"])
                compared += 1
    assert len(table["postures"]) == {"universal": 36, "ball": 81}[shoulder] and compared > 100
    if shoulder == "ball":  # the default posture is OpenSim's
        theta = np.radians(coordinate_defaults_deg(spec)["r_shoulder"])
        assert ball_coordinates(theta) == pytest.approx([0.1, -0.2, 0.3], abs=1e-12)


def test_screened_out_wraps_never_act_within_the_ranges(monkeypatch):
    """The (surface, segment) pairs left out by the screening, and the finite cylinders it
    makes infinite, change no length at random postures within the coordinate ranges."""
    from biooc.scenario import build_paths

    spec = ModelSpec.model_validate(import_osim(ARM26).model)
    chain = build_chain(spec)
    screened = build_muscles(spec)
    monkeypatch.setattr(build_paths, "_never_touch", lambda *a: set())
    monkeypatch.setattr(build_paths, "_screen_finite_cylinders", lambda m, c, p, pairs: pairs)
    full = build_muscles(spec)
    assert sum(len(m.geometry.wraps) for m in full) > sum(len(m.geometry.wraps) for m in screened)
    finite = [s.name for m in full for s, _ in m.geometry.wraps if s.length is not None]
    assert {s.name for m in screened for s, _ in m.geometry.wraps if s.length is not None} == {
        "TRIlongglen"
    } and "TRI" in finite  # TRI's tangent points stay 17 mm within its ends
    theta = ca.SX.sym("theta", chain.n_dof)
    q = chain.configuration(theta)
    f = ca.Function("f", [theta], [
        ca.vertcat(*[m.geometry.length(chain, q) for m in screened]),
        ca.vertcat(*[m.geometry.length(chain, q) for m in full]),
    ])  # fmt: skip
    lo = np.array([c.range[0] for j in spec.joints for c in j.coordinates])
    hi = np.array([c.range[1] for j in spec.joints for c in j.coordinates])
    samples = lo + np.random.default_rng(5).random((2000, 2)) * (hi - lo)
    a, b = (np.asarray(x) for x in f.map(len(samples))(samples.T))
    assert np.array_equal(a, b)


def test_inverse_kinematics_of_a_point_on_two_coordinates():
    """Three target equations, two coordinates: least squares finds the posture the target
    was made from, and a target off the reachable surface is refused with its miss."""
    import dataclasses

    from biooc.errors import GuessError
    from biooc.scenario.build import build_problem
    from biooc.scenario.load import load_scenario
    from biooc.transcription.guess import inverse_kinematics

    setup = build_problem(load_scenario(ROOT / "scenarios" / "arm26_reach.yaml").spec)
    problem = setup.problem
    theta = inverse_kinematics(problem, setup.theta_start)
    assert theta == pytest.approx(np.radians([45.0, 90.0]), abs=1e-6)
    target = problem.final_points[0]
    off = dataclasses.replace(target, target=target.target + np.array([0.0, 0.0, 0.002]))
    with pytest.raises(GuessError, match="misses by"):
        inverse_kinematics(problem, setup.theta_start, targets=[off])


def _pair_terms(spec, chain, muscle: str, surface: str, segment: int):
    """(excess, wrap angle, nearer and farther |z| of OpenSim's tangent points) of one
    (surface, segment) pair of an imported muscle, as a function of the joint angles."""
    from biooc.muscles.point_path import cylinder_wrap_terms, surface_excess
    from biooc.scenario.build_paths import point_path_geometry, wrap_surfaces

    m = next(m for m in spec.muscles if m.name == muscle)
    points = point_path_geometry(spec, m, lambda: chain).points
    s = wrap_surfaces(spec)[surface]
    theta = ca.SX.sym("theta", chain.n_dof)
    q = chain.configuration(theta)
    p1, p2 = (points[k].position(chain, q) for k in (segment, segment + 1))
    c, orient = s.at(chain, q)
    side = s.side_at(chain, q)
    out = [surface_excess(s, p1, p2, c, orient, side)[0]]
    if s.axis is not None:
        out += list(cylinder_wrap_terms(p1, p2, c, orient, s.radius, side))
    return ca.Function("pair", [theta], out)


OPENSIM_TRILONGGLEN_Z = {41.7: (14.99, 16.40), 45.0: (14.68, 15.92)}
"""mm: axial positions of TRIlong's wrap points on TRIlongglen (elbow 98 and 90 deg), from
OpenSim 4.6's own path (``GeometryPath.getCurrentPath``, the PathWrapPoints' locations in
the cylinder's frame), 2026-12-23; rounded to 0.01 mm."""


def test_trilongglen_wraps_on_its_quadrant_from_where_opensim_does():
    """TRIlongglen (quadrant +x, length 30 mm) wraps TRIlong's first segment round its +x side
    once OpenSim's tangent point passes within 15 mm of its centre (r_shoulder_elev 41.61
    deg, OpenSim's step of +1.9 mm): biooc's tangent points are OpenSim's, and its excess
    fades in over END_BAND (40.6-42.6 deg) to the full wrap."""
    spec = ModelSpec.model_validate(import_osim(ARM26).model)
    chain = build_chain(spec)
    f = _pair_terms(spec, chain, "TRIlong", "TRIlongglen", 0)
    for shoulder, z in OPENSIM_TRILONGGLEN_Z.items():
        elbow = 98.0 if shoulder < 45 else 90.0
        _, _, near, far = (float(v) for v in f(np.radians([shoulder, elbow])))
        assert abs(near * 1e3 - z[0]) < 0.015 and abs(far * 1e3 - z[1]) < 0.015
    excess = [float(f(np.radians([s, 90.0]))[0]) for s in (30.0, 40.5, 42.7, 45.0)]
    assert excess[0] == excess[1] == 0.0
    assert excess[2] == pytest.approx(1.93e-3, abs=0.02e-3)  # OpenSim's step: +1.9 mm
    assert excess[3] == pytest.approx(1.94e-3, abs=0.02e-3)


def test_inscribed_sphere_fades_out_as_an_end_enters_its_ellipsoid():
    """BIClong's scapula point enters BIClonghh (semi-axes 25, 20, 20 mm) at r_shoulder_elev
    31.27 deg, where OpenSim drops the wrap: the inscribed sphere's excess is zero beyond, the
    plain sphere's away from the band, and continuous between."""
    import dataclasses

    from biooc.scenario import build_paths

    spec = ModelSpec.model_validate(import_osim(ARM26).model)
    chain = build_chain(spec)
    [wrap] = next(m for m in spec.muscles if m.name == "BIClong").wraps
    k = wrap.points[0] - 1  # its PathWrap's range: points 2 to 3, the second segment
    assert wrap.surface == "BIClonghh" and k == 1
    f = _pair_terms(spec, chain, "BIClong", "BIClonghh", k)
    shoulders = np.linspace(25.0, 35.0, 1001)
    elbow = np.full_like(shoulders, 110.0)
    faded = np.asarray(f.map(len(shoulders))(np.radians([shoulders, elbow]))).ravel()
    surfaces = build_paths.wrap_surfaces(spec)
    plain = dataclasses.replace(surfaces["BIClonghh"], inside_semi_axes=None, frame=None)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(build_paths, "wrap_surfaces", lambda s: {**surfaces, "BIClonghh": plain})
        g = _pair_terms(spec, chain, "BIClong", "BIClonghh", k)
    sphere = np.asarray(g.map(len(shoulders))(np.radians([shoulders, elbow]))).ravel()
    assert np.all(faded[shoulders > 31.3] == 0.0) and np.all(sphere[shoulders > 31.3] > 1e-4)
    assert np.array_equal(faded[shoulders < 29.0], sphere[shoulders < 29.0])
    assert np.abs(np.diff(faded)).max() < 0.05e-3  # 0.01 deg steps: a fade, not a jump
