"""OpenSim 4 model files (.osim) -> biooc's explicit ``model`` section.

The subset read (anything else is a :class:`~biooc.errors.ScenarioError`, exit 2, naming the
element, its name and its line; display geometry, markers, probes and contact geometry,
which do not change the mechanics, are dropped with one warning):

* bodies: mass, mass centre and an inertia diagonal in the body frame (products zero);
* joints: WeldJoint, PinJoint, UniversalJoint, BallJoint, and CustomJoint whose spatial
  transform is one or two coordinate rotations about constant axes (identity or linear
  coordinate functions), the other axes constant zero;
* coordinates: range (joint limits), default value (initial posture);
* gravity;
* muscles (Thelen2003Muscle, Millard2012EquilibriumMuscle, DeGrooteFregly2016Muscle) as
  biooc's Hill model with a rigid tendon: ``max_isometric_force``, ``optimal_fiber_length``,
  ``tendon_slack_length``, ``pennation_angle_at_optimal``, ``max_contraction_velocity``;
* paths of fixed PathPoints with the wrap objects WrapCylinder (with its quadrant),
  WrapSphere and WrapEllipsoid (as its inscribed sphere, or itself with ``kind: ellipsoid``,
  :data:`~biooc.scenario.osim_base.ELLIPSOID_KIND`).

Frames. OpenSim's ground has x forward, y up, z to the right; biooc's global frame is
``e1 = z, e2 = x, e3 = y`` (:data:`OSIM_TO_BIOOC`, a rotation, same origin). A body's
directors are its OpenSim body axes in that order, at its mass centre, so they equal the
global axes at the reference posture (every coordinate rotation zero). Bodies welded to ground
become part of the ground; bodies welded to a moving body are merged into it.

Joint angles. A coordinate ``q`` drives the joint angle ``theta = scale q + offset`` (the
coordinate function's slope and intercept); ``joints[].coordinates`` keeps the name, scale,
offset, range and default so that results export under the OpenSim names.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biooc.errors import ScenarioError
from biooc.scenario.osim_base import (
    _DOC,
    _DROPPED,
    _TOL,
    OSIM_TO_BIOOC,
    _Body,
    _err,
    _float,
    _floats,
)
from biooc.scenario.osim_joints import OsimJoints
from biooc.scenario.osim_muscles import OsimMuscles
from biooc.scenario.osim_xml import XmlElement, parse_xml


@dataclass
class ImportedModel:
    """An imported OpenSim model.

    Attributes
    ----------
    model : the explicit ``model`` section (plain data, validated by ``ModelSpec``).
    sources : entry ('bodies.r_humerus', 'muscles.BRA', ...) -> where its numbers come from.
    dropped : what was dropped without changing the mechanics, for the one warning line.
    name : the OpenSim model's name.
    """

    model: dict
    sources: dict[str, str]
    dropped: list[str]
    name: str

    def warning(self) -> str | None:
        """The one warning line about dropped elements, or None."""
        if not self.dropped:
            return None
        what = ", ".join(self.dropped)
        return f"dropped from the OpenSim model (no effect on the mechanics): {what}"


class _Importer(OsimJoints, OsimMuscles):
    def __init__(self, path: Path) -> None:
        self.path = path
        self.dropped: dict[str, int] = {}
        self.sources: dict[str, str] = {}
        self.file = path.name

    # -- helpers ----------------------------------------------------------------------------
    def err(self, el: XmlElement, what: str) -> ScenarioError:
        return _err(self.path, el, what)

    def drop(self, what: str) -> None:
        self.dropped[what] = self.dropped.get(what, 0) + 1

    def objects(self, el: XmlElement | None) -> list[XmlElement]:
        if el is None:
            return []
        objs = el.find("objects")
        out = [] if objs is None else list(objs.children)
        for c in el.children:
            if c.tag not in ("objects", "groups"):
                raise self.err(c, f"unsupported element in {el.describe()}")
        groups = el.find("groups")
        if groups is not None and groups.children:
            self.drop("groups")
        return out

    def src(self, key: str, el: XmlElement, what: str = "") -> None:
        self.sources[key] = f"{self.file}:{el.line} {el.describe()}" + (f" {what}" if what else "")

    # -- model ------------------------------------------------------------------------------
    def run(self) -> ImportedModel:
        doc = parse_xml(self.path)
        if doc.tag != "OpenSimDocument":
            raise self.err(doc, "not an OpenSim document (expected <OpenSimDocument>)")
        version = doc.attrib.get("Version", "0")
        if not version.isdigit() or int(version) < 40000:
            raise self.err(
                doc, f"OpenSim document version {version}; only OpenSim 4 (40000+) files are read"
            )
        model = doc.find("Model")
        if model is None:
            raise self.err(doc, "no <Model> element")
        self.model_el = model
        known = {"Ground", "BodySet", "JointSet", "ForceSet", "ControllerSet", "ConstraintSet",
                 "ComponentSet"} | _DOC | set(_DROPPED)  # fmt: skip
        for c in model.children:
            if c.tag not in known:
                raise self.err(c, "unsupported element in <Model>")
            if c.tag in _DROPPED and _DROPPED[c.tag] and self.objects(c):
                self.drop(_DROPPED[c.tag])
        units = model.find("length_units")
        if units is not None and units.text not in ("meters", "m", ""):
            raise self.err(units, f"length units {units.text!r}; only meters are read")
        for tag in ("ControllerSet", "ConstraintSet", "ComponentSet"):
            objs = self.objects(model.find(tag))
            if objs:
                raise self.err(objs[0], f"unsupported element in <{tag}>")
        gravity = (
            _floats(self.path, model.find("gravity"), 3, model)
            if model.find("gravity")
            else np.array([0, -9.80665, 0])
        )
        ground = model.find("Ground")
        if ground is not None:
            self.check_frame_children(ground)
        self.read_bodies(model)
        self.read_joints(model)
        self.place_bodies()
        out_bodies = self.out_bodies()
        out_joints = self.out_joints()
        wraps = self.out_wraps()
        muscles = self.read_muscles(model, {w["name"] for w in wraps})
        spec = {
            "source": f"OpenSim model {model.name!r} ({self.file})",
            "gravity": [float(x) for x in OSIM_TO_BIOOC @ gravity],
            "reference_point": [0.0, 0.0, 0.0],
            "bodies": out_bodies,
            "joints": out_joints,
            "wrap_surfaces": wraps,
            "muscles": muscles,
        }
        if model.find("gravity") is not None:
            self.src("gravity", model.find("gravity"))
        dropped = [f"{what} ({n})" for what, n in self.dropped.items()]
        return ImportedModel(spec, self.sources, dropped, model.name)

    def read_bodies(self, model: XmlElement) -> None:
        self.bodies: dict[str, _Body] = {}
        for el in self.objects(model.find("BodySet")):
            if el.tag != "Body":
                raise self.err(el, "unsupported element in <BodySet>")
            self.check_frame_children(el, {"mass", "mass_center", "inertia", "WrapObjectSet"})
            mass = _float(self.path, el, "mass")
            com = _floats(self.path, el.find("mass_center"), 3, el)
            inertia = _floats(self.path, el.find("inertia"), 6, el)
            if np.any(np.abs(inertia[3:]) > _TOL * max(1.0, np.abs(inertia[:3]).max())):
                raise self.err(el.find("inertia"), f"body {el.name!r}: products of inertia "
                               f"{tuple(inertia[3:])} are not supported (inertia must be "
                               "diagonal in the body frame)")  # fmt: skip
            body = _Body(el.name, mass, com, inertia[:3], el)
            body.wraps = self.objects(el.find("WrapObjectSet"))
            self.bodies[el.name] = body

    # -- frames -----------------------------------------------------------------------------
    def out_bodies(self) -> list[dict]:
        out = []
        for b in self.bodies.values():
            if b.base != b.name:
                continue
            m, _, J = self.merged[b.name]
            Jd = OSIM_TO_BIOOC @ J  # (Izz, Ixx, Iyy): principal values along d1, d2, d3
            out.append({"name": b.name, "mass": float(m), "inertia": [float(x) for x in Jd]})
            self.src(f"bodies.{b.name}", b.el, "mass, mass_center, inertia")
        return out


def import_osim(path: str | Path) -> ImportedModel:
    """Read an OpenSim 4 model file into biooc's explicit model section.

    Raises
    ------
    ScenarioError
        The file cannot be read or parsed, or it uses an element outside the supported subset
        (the message names the element, its name and its line; exit code 2).
    """
    return _Importer(Path(path)).run()


def expand_osim_model(data: dict, scenario: Path) -> dict:
    """A scenario document with ``model: {osim: PATH, ...}`` replaced by the explicit model
    section of that file (PATH relative to the scenario file); other keys given next to
    ``osim`` replace the imported ones. Other documents are returned unchanged. The dropped
    elements are logged as one warning line.

    Raises
    ------
    ScenarioError
        As :func:`import_osim`, or if ``osim`` is not a string.
    """
    model = data.get("model") if isinstance(data, dict) else None
    if not isinstance(model, dict) or "osim" not in model:
        return data
    ref = model["osim"]
    if not isinstance(ref, str) or not ref:
        raise ScenarioError("must be the path of an .osim file", path=f"{scenario}: model.osim")
    try:
        imported = import_osim(Path(scenario).parent / ref)
    except ScenarioError as exc:
        raise ScenarioError(str(exc), path=f"{scenario}: model.osim") from None
    warning = imported.warning()
    if warning:
        import logging

        logging.getLogger("biooc").warning("warning: %s: %s", ref, warning)
    explicit = dict(imported.model)
    explicit.update({k: v for k, v in model.items() if k != "osim"})
    return {**data, "model": explicit}
