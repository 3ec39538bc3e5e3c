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
  WrapSphere and WrapEllipsoid (as a sphere, :data:`ELLIPSOID_RADIUS`).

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

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from biooc.errors import ScenarioError
from biooc.scenario.osim_xml import XmlElement, parse_xml

OSIM_TO_BIOOC = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Components in biooc's global frame (or a body's directors) of an OpenSim vector:
``v_biooc = OSIM_TO_BIOOC @ v_osim``."""

MUSCLE_TYPES = ("Thelen2003Muscle", "Millard2012EquilibriumMuscle", "DeGrooteFregly2016Muscle")
JOINT_TYPES = ("WeldJoint", "PinJoint", "UniversalJoint", "BallJoint", "CustomJoint")

ELLIPSOID_RADIUS = "min"
"""How a WrapEllipsoid with unequal semi-axes becomes a sphere: the inscribed sphere (radius
the smallest semi-axis). On arm26 against OpenSim's reference table
(``tests/data/arm26_opensim_reference.json``): BIClong within 0.31 mm (length) and 0.62 mm
(moment arm), where the mean semi-axis gives 2.7 and 1.3 mm; TRIlong within 6.5 and 4.3 mm
(mean: 6.0 and 1.5 mm), its error coming from the postures where OpenSim wraps TRIlongglen
and TRIlonghh one after the other on their constrained quadrants, which biooc does not."""

_DROPPED = {
    "MarkerSet": "markers",
    "ProbeSet": "probes",
    "ContactGeometrySet": "contact geometry",
    "attached_geometry": "display geometry",
    "FrameGeometry": "display geometry",
    "Appearance": "display geometry",
    "WrapObjectSet": None,  # read
}
_DOC = {"credits", "publications", "length_units", "force_units", "defaults", "gravity"}
_TOL = 1e-12


def _err(path: Path, el: XmlElement, what: str) -> ScenarioError:
    where = f"{path}:{el.line}"
    return ScenarioError(f"{el.describe()}: {what}", path=where)


def _floats(path: Path, el: XmlElement | None, n: int, parent: XmlElement) -> np.ndarray:
    if el is None:
        raise _err(path, parent, f"missing a value with {n} numbers")
    try:
        values = [float(x) for x in el.text.split()]
    except ValueError:
        raise _err(path, el, f"expected {n} numbers, found {el.text!r}") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise _err(path, el, f"expected {n} finite numbers, found {el.text!r}")
    return np.array(values)


def _float(path: Path, parent: XmlElement, tag: str, default: float | None = None) -> float:
    el = parent.find(tag)
    if el is None:
        if default is None:
            raise _err(path, parent, f"missing <{tag}>")
        return default
    return float(_floats(path, el, 1, parent)[0])


def _bool(parent: XmlElement, tag: str, default: bool) -> bool:
    el = parent.find(tag)
    return default if el is None else el.text.strip().lower() == "true"


def body_fixed_xyz(angles: np.ndarray) -> np.ndarray:
    """Rotation matrix of body-fixed X-Y-Z Euler angles (rad), OpenSim's ``orientation`` and
    ``xyz_body_rotation``: ``R = Rx(a) Ry(b) Rz(c)``."""
    a, b, c = angles
    ca_, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    cc, sc = math.cos(c), math.sin(c)
    rx = np.array([[1, 0, 0], [0, ca_, -sa], [0, sa, ca_]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rx @ ry @ rz


def _xyz_angles(R: np.ndarray) -> np.ndarray:
    """Angles (a, b, c) of ``R = Rx(a) Ry(b) Rz(c)``, b in [-pi/2, pi/2]."""
    return np.array([
        math.atan2(-R[1, 2], R[2, 2]),
        math.atan2(R[0, 2], math.hypot(R[0, 0], R[0, 1])),
        math.atan2(-R[0, 1], R[0, 0]),
    ])  # fmt: skip


def ball_coordinates(angles: np.ndarray) -> np.ndarray:
    """OpenSim BallJoint coordinates (body-fixed X-Y-Z about OpenSim's axes, rad) of biooc's
    spherical joint angles (intrinsic X-Y-Z about biooc's axes); offset frames unrotated."""
    R = OSIM_TO_BIOOC.T @ body_fixed_xyz(np.asarray(angles, float)) @ OSIM_TO_BIOOC
    return _xyz_angles(R)


def ball_angles(coordinates: np.ndarray) -> np.ndarray:
    """Inverse of :func:`ball_coordinates`: biooc's spherical joint angles (rad)."""
    R = OSIM_TO_BIOOC @ body_fixed_xyz(np.asarray(coordinates, float)) @ OSIM_TO_BIOOC.T
    return _xyz_angles(R)


@dataclass
class Frame:
    """A frame fixed on an OpenSim body: the body's name ('ground' for ground) and the frame's
    rotation and origin in that body's frame."""

    body: str
    R: np.ndarray
    t: np.ndarray


@dataclass
class _Body:
    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # (3,) diagonal in the body frame
    el: XmlElement
    base: str = ""  # biooc body it belongs to ('ground' for fixed)
    R_base: np.ndarray = field(default_factory=lambda: np.eye(3))  # body frame in base
    t_base: np.ndarray = field(default_factory=lambda: np.zeros(3))
    R_ground: np.ndarray = field(default_factory=lambda: np.eye(3))  # at the reference
    t_ground: np.ndarray = field(default_factory=lambda: np.zeros(3))
    wraps: list[XmlElement] = field(default_factory=list)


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


class _Importer:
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

    def check_frame_children(self, el: XmlElement, allowed: set[str] | None = None) -> None:
        allowed = allowed or set()
        for c in el.children:
            if c.tag in ("FrameGeometry", "attached_geometry"):
                if c.tag == "attached_geometry" and c.children:
                    self.drop("display geometry")
                continue
            if c.tag in allowed:
                continue
            if c.tag == "WrapObjectSet":
                if self.objects(c):
                    raise self.err(
                        c, "wrap objects on ground are not supported (attach them to a body)"
                    )
                continue
            if c.tag == "components" and not c.children:
                continue
            raise self.err(c, f"unsupported element in {el.describe()}")

    # -- bodies -----------------------------------------------------------------------------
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
    def resolve_frame(self, ref: str, local: dict[str, XmlElement], el: XmlElement) -> Frame:
        """Frame named by a socket: ``/ground``, ``/bodyset/B``, a joint's own offset frame
        (by name or ``/jointset/J/F``)."""
        ref = ref.strip()
        if ref in ("/ground", "ground", "../ground"):
            return Frame("ground", np.eye(3), np.zeros(3))
        for prefix in ("/bodyset/", "bodyset/", "../bodyset/"):
            if ref.startswith(prefix) and ref[len(prefix) :] in self.bodies:
                return Frame(ref[len(prefix) :], np.eye(3), np.zeros(3))
        name = ref.rsplit("/", 1)[-1]
        if name in local:
            frame_el = local[name]
            parent = frame_el.find("socket_parent")
            if parent is None:
                raise self.err(frame_el, "offset frame without <socket_parent>")
            base = self.resolve_frame(parent.text, {}, frame_el)
            R = body_fixed_xyz(_floats(self.path, frame_el.find("orientation"), 3, frame_el))
            t = _floats(self.path, frame_el.find("translation"), 3, frame_el)
            return Frame(base.body, base.R @ R, base.R @ t + base.t)
        raise self.err(el, f"unknown frame {ref!r}")

    # -- joints -----------------------------------------------------------------------------
    def read_joints(self, model: XmlElement) -> None:
        self.joints: list[dict] = []
        for el in self.objects(model.find("JointSet")):
            if el.tag not in JOINT_TYPES:
                raise self.err(el, f"unsupported joint type; supported: {', '.join(JOINT_TYPES)}")
            frames_el = el.find("frames")
            local = {f.name: f for f in (frames_el.children if frames_el is not None else [])}
            for f in local.values():
                if f.tag != "PhysicalOffsetFrame":
                    raise self.err(f, "unsupported frame type in a joint")
            pref, cref = el.find("socket_parent_frame"), el.find("socket_child_frame")
            if pref is None or cref is None:
                raise self.err(el, "joint without socket_parent_frame/socket_child_frame")
            parent = self.resolve_frame(pref.text, local, pref)
            child = self.resolve_frame(cref.text, local, cref)
            if child.body == "ground":
                raise self.err(el, "ground cannot be a joint's child")
            coords = {}
            cset = el.find("coordinates")
            for c in cset.children if cset is not None else []:
                if c.tag != "Coordinate":
                    raise self.err(c, "unsupported element in <coordinates>")
                if _bool(c, "locked", False):
                    raise self.err(
                        c, f"coordinate {c.name!r} is locked; locked coordinates are not supported"
                    )
                pf = c.find("prescribed_function")
                if pf is not None and pf.children:
                    raise self.err(
                        c, f"coordinate {c.name!r} has a prescribed function; not supported"
                    )
                if _bool(c, "prescribed", False):
                    raise self.err(c, f"coordinate {c.name!r} is prescribed; not supported")
                rng = c.find("range")
                coords[c.name] = {
                    "el": c,
                    "default": _float(self.path, c, "default_value", 0.0),
                    "range": None if rng is None else _floats(self.path, rng, 2, c),
                }
            rotations = self.rotations(el, coords)
            self.joints.append({"el": el, "parent": parent, "child": child, "rot": rotations,
                                "coords": coords})  # fmt: skip

    def rotations(self, el: XmlElement, coords: dict) -> list[tuple[np.ndarray, str, float, float]]:
        """The joint's coordinate rotations: (axis in the parent offset frame, coordinate,
        scale, offset), in order."""
        names = list(coords)
        kind = el.tag
        if kind == "WeldJoint":
            expected, out = 0, []
        elif kind == "PinJoint":
            expected, out = 1, [(np.array([0.0, 0, 1]), names[0] if names else "", 1.0, 0.0)]
        elif kind == "UniversalJoint":
            expected = 2
            out = [(np.array([1.0, 0, 0]), n, 1.0, 0.0) for n in names[:1]]
            out += [(np.array([0.0, 1, 0]), n, 1.0, 0.0) for n in names[1:2]]
        elif kind == "BallJoint":
            expected, out = 3, [(np.eye(3)[i], n, 1.0, 0.0) for i, n in enumerate(names[:3])]
        else:
            expected, out = None, self.custom_rotations(el, coords)
        if expected is not None and len(names) != expected:
            raise self.err(el, f"{kind} needs {expected} coordinates, found {len(names)}")
        return out

    def custom_rotations(self, el: XmlElement, coords: dict) -> list:
        st = el.find("SpatialTransform")
        if st is None:
            raise self.err(el, "CustomJoint without <SpatialTransform>")
        out, used = [], set()
        for ax in st.children:
            if ax.tag != "TransformAxis":
                raise self.err(ax, "unsupported element in <SpatialTransform>")
            cnames = (
                ax.find("coordinates").text.split() if ax.find("coordinates") is not None else []
            )
            axis = _floats(self.path, ax.find("axis"), 3, ax)
            funcs = [c for c in ax.children if c.tag not in ("coordinates", "axis")]
            if len(funcs) != 1:
                raise self.err(ax, "TransformAxis needs exactly one function")
            fn = funcs[0]
            is_rotation = ax.name.startswith("rotation")
            if fn.tag == "Constant":
                value = _float(self.path, fn, "value", 0.0)
                if abs(value) > _TOL:
                    raise self.err(
                        fn,
                        f"TransformAxis {ax.name!r}: a constant {value} is not supported (only 0)",
                    )
                continue
            if len(cnames) != 1:
                raise self.err(
                    ax,
                    f"TransformAxis {ax.name!r}: {fn.tag} needs one coordinate, "
                    f"found {len(cnames)}",
                )
            if fn.tag == "LinearFunction":
                coef = _floats(self.path, fn.find("coefficients"), 2, fn)
                scale, offset = float(coef[0]), float(coef[1])
            else:
                raise self.err(fn, f"coordinate function of TransformAxis {ax.name!r} "
                               "(only LinearFunction and Constant 0 are supported)")  # fmt: skip
            if not is_rotation:
                raise self.err(
                    ax, f"TransformAxis {ax.name!r}: coordinate translations are not supported"
                )
            if cnames[0] not in coords:
                raise self.err(ax, f"unknown coordinate {cnames[0]!r}")
            if cnames[0] in used:
                raise self.err(ax, f"coordinate {cnames[0]!r} drives two axes; not supported")
            if abs(scale) < _TOL:
                raise self.err(fn, "a coordinate function with slope 0 is not supported")
            used.add(cnames[0])
            n = np.linalg.norm(axis)
            if n < _TOL:
                raise self.err(ax, "zero rotation axis")
            out.append((axis / n, cnames[0], scale, offset))
        unused = [c for c in coords if c not in used]
        if unused:
            raise self.err(coords[unused[0]]["el"], f"coordinate {unused[0]!r} drives no rotation")
        if len(out) > 2:
            raise self.err(el, "CustomJoint with three coordinate rotations is not supported "
                           "(one: revolute, two orthogonal: cardan)")  # fmt: skip
        if len(out) == 2 and abs(out[0][0] @ out[1][0]) > 1e-9:
            raise self.err(el, "CustomJoint rotations about non-orthogonal axes are not supported")
        return out

    # -- placement --------------------------------------------------------------------------
    def place_bodies(self) -> None:
        """Bodies in ground at the reference posture; welded bodies onto their base."""
        placed = {"ground"}
        ground = _Body("ground", 0.0, np.zeros(3), np.zeros(3), self.model_el, base="ground")
        self.all = {"ground": ground, **self.bodies}
        children = {}
        for j in self.joints:
            c = j["child"].body
            if c in children:
                raise self.err(
                    j["el"],
                    f"body {c!r} is the child of two joints (closed loops are not supported)",
                )
            children[c] = j
        for name, b in self.bodies.items():
            if name not in children:
                raise self.err(b.el, f"body {name!r} is the child of no joint")
        pending = list(self.joints)
        while pending:
            ready = [j for j in pending if j["parent"].body in placed]
            if not ready:
                raise self.err(pending[0]["el"], "the joints form a loop not connected to ground")
            for j in ready:
                pending.remove(j)
                p, c = self.all[j["parent"].body], self.all[j["child"].body]
                pf, cf = j["parent"], j["child"]
                R_cf_inv = cf.R.T
                c.R_ground = p.R_ground @ pf.R @ R_cf_inv
                c.t_ground = p.R_ground @ (pf.R @ (-R_cf_inv @ cf.t) + pf.t) + p.t_ground
                if j["el"].tag == "WeldJoint":
                    c.base = p.base
                    # body frame in the base's frame
                    Rb, tb = self.all[p.base].R_ground, self.all[p.base].t_ground
                    c.R_base = Rb.T @ c.R_ground
                    c.t_base = Rb.T @ (c.t_ground - tb)
                else:
                    c.base = c.name
                    if np.abs(c.R_ground - np.eye(3)).max() > 1e-9:
                        msg = (f"body {c.name!r} is rotated against ground at zero joint angles "
                               "(offset frame orientations); not supported")  # fmt: skip
                        raise self.err(j["el"], msg)
                placed.add(c.name)
        # merge welded bodies into their bases
        self.merged: dict[str, tuple[float, np.ndarray, np.ndarray]] = {}
        for b in self.bodies.values():
            if b.base != b.name:
                continue
            m, c, J = b.mass, b.com.copy(), np.diag(b.inertia)
            for w in self.bodies.values():
                if w.base != b.name or w is b:
                    continue
                cw = w.R_base @ w.com + w.t_base
                Jw = w.R_base @ np.diag(w.inertia) @ w.R_base.T
                mt = m + w.mass
                ct = (m * c + w.mass * cw) / mt if mt > 0 else c
                J = _shift(J, m, c - ct) + _shift(Jw, w.mass, cw - ct)
                m, c = mt, ct
            if np.abs(J - np.diag(np.diag(J))).max() > 1e-9 * max(np.abs(J).max(), 1e-30):
                raise self.err(
                    b.el,
                    f"body {b.name!r} with its welded bodies has products of inertia; "
                    "not supported",
                )
            if not m > 0:
                raise self.err(
                    b.el,
                    f"body {b.name!r} moves but has no mass; massless bodies are not supported",
                )
            self.merged[b.name] = (m, c, np.diag(J).copy())
        self.fixed_mass = sum(b.mass for b in self.bodies.values() if b.base == "ground")

    def to_base(self, body: str, p: np.ndarray) -> tuple[str, np.ndarray]:
        """(biooc body or 'ground', point in its directors from its mass centre, or global)."""
        b = self.all[body]
        base = b.base
        if base == "ground":
            return "ground", OSIM_TO_BIOOC @ (b.R_ground @ p + b.t_ground)
        pb = b.R_base @ p + b.t_base
        return base, OSIM_TO_BIOOC @ (pb - self.merged[base][1])

    def dir_to_base(self, body: str, v: np.ndarray) -> np.ndarray:
        b = self.all[body]
        R = b.R_ground if b.base == "ground" else b.R_base
        return OSIM_TO_BIOOC @ (R @ v)

    # -- output -----------------------------------------------------------------------------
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

    def out_joints(self) -> list[dict]:
        out = []
        for j in self.joints:
            el = j["el"]
            if el.tag == "WeldJoint":
                continue
            pf, cf = j["parent"], j["child"]
            parent = self.all[pf.body].base
            # joint point: origin of the parent offset frame
            _, pp = self.to_base(pf.body, pf.t)
            _, pc = self.to_base(cf.body, cf.t)
            entry: dict = {"name": el.name, "parent": parent, "child": cf.body,
                           "point_parent": [float(x) for x in pp],
                           "point_child": [float(x) for x in pc]}  # fmt: skip
            axes = [self.dir_to_base(pf.body, pf.R @ a) for a, *_ in j["rot"]]
            if el.tag == "BallJoint":
                if np.abs(pf.R - np.eye(3)).max() > 1e-12:
                    raise self.err(el, "BallJoint in a rotated offset frame: not supported")
                entry["type"] = "spherical"
            elif len(axes) == 1:
                entry["type"] = "revolute"
                entry["axis"] = [float(x) for x in axes[0]]
            elif len(axes) == 2:
                # the second axis of a body-fixed sequence is fixed in the child; at the
                # reference posture its components are the same in parent and child
                entry["type"] = "cardan"
                entry["axes"] = [[float(x) for x in a] for a in axes]
            else:
                raise self.err(
                    el, "a joint without coordinate rotations is not supported (use a WeldJoint)"
                )
            coords = []
            for _, name, scale, offset in j["rot"]:
                c = j["coords"][name]
                entry_c = {"name": name, "scale": scale, "offset": offset,
                           "default": float(c["default"])}  # fmt: skip
                if c["range"] is not None:
                    entry_c["range"] = [float(x) for x in c["range"]]
                coords.append(entry_c)
                self.src(f"coordinates.{name}", c["el"], "range, default_value")
            entry["coordinates"] = coords
            out.append(entry)
            self.src(f"joints.{el.name}", el, "frames, axes")
        return out

    def out_wraps(self) -> list[dict]:
        out = []
        for b in self.bodies.values():
            for w in b.wraps:
                if not _bool(w, "active", True):
                    self.drop("inactive wrap objects")
                    continue
                R = body_fixed_xyz(_floats(self.path, w.find("xyz_body_rotation"), 3, w))
                t = _floats(self.path, w.find("translation"), 3, w)
                body, centre = self.to_base(b.name, t)
                entry: dict = {"name": w.name, "body": body, "center": [float(x) for x in centre]}
                if w.tag == "WrapCylinder":
                    entry["kind"] = "cylinder"
                    entry["radius"] = _float(self.path, w, "radius")
                    entry["length"] = _float(self.path, w, "length")
                    entry["axis"] = [float(x) for x in self.dir_to_base(b.name, R[:, 2])]
                elif w.tag == "WrapSphere":
                    entry["kind"] = "sphere"
                    entry["radius"] = _float(self.path, w, "radius")
                elif w.tag == "WrapEllipsoid":
                    dims = _floats(self.path, w.find("dimensions"), 3, w)
                    entry["kind"] = "sphere"
                    entry["radius"] = float(dims.min())  # ELLIPSOID_RADIUS
                    entry["ellipsoid"] = [float(x) for x in dims]
                else:
                    raise self.err(
                        w,
                        "unsupported wrap object; supported: WrapCylinder, WrapSphere, "
                        "WrapEllipsoid",
                    )
                quadrant = w.find("quadrant")
                q = "all" if quadrant is None else quadrant.text.strip().lower()
                if q not in ("all", ""):
                    sign = -1.0 if q.startswith("-") else 1.0
                    axis = q.lstrip("+-")
                    if axis not in ("x", "y", "z"):
                        raise self.err(quadrant, f"unknown quadrant {q!r}")
                    side = sign * R[:, "xyz".index(axis)]
                    entry["side"] = [float(x) for x in self.dir_to_base(b.name, side)]
                for c in w.children:
                    if c.tag not in ("active", "xyz_body_rotation", "translation", "quadrant",
                                     "radius", "length", "dimensions", "Appearance",
                                     "display_preference", "color", "VisibleObject"):  # fmt: skip
                        raise self.err(c, f"unsupported property of {w.describe()}")
                out.append(entry)
                self.src(f"wrap_surfaces.{w.name}", w)
        return out

    def read_muscles(self, model: XmlElement, wraps: set[str]) -> list[dict]:
        out = []
        for el in self.objects(model.find("ForceSet")):
            if el.tag not in MUSCLE_TYPES:
                raise self.err(
                    el, f"unsupported force; supported muscles: {', '.join(MUSCLE_TYPES)}"
                )
            if not _bool(el, "appliesForce", True):
                self.drop("muscles that apply no force")
                continue
            gp = el.find("GeometryPath")
            if gp is None:
                raise self.err(el, "muscle without <GeometryPath>")
            points = []
            for p in self.objects(gp.find("PathPointSet")):
                if p.tag != "PathPoint":
                    raise self.err(p, "unsupported path point; only fixed PathPoints are read")
                frame = p.find("socket_parent_frame")
                if frame is None:
                    raise self.err(p, "path point without socket_parent_frame")
                f = self.resolve_frame(frame.text, {}, frame)
                body, point = self.to_base(
                    f.body, f.R @ _floats(self.path, p.find("location"), 3, p) + f.t
                )
                points.append({"body": body, "point": [float(x) for x in point]})
            if len(points) < 2:
                raise self.err(gp, "a path needs at least two points")
            path_wraps = []
            for pw in self.objects(gp.find("PathWrapSet")):
                if pw.tag != "PathWrap":
                    raise self.err(pw, "unsupported element in <PathWrapSet>")
                name = (
                    pw.find("wrap_object").text.strip()
                    if pw.find("wrap_object") is not None
                    else ""
                )
                if name not in wraps:
                    raise self.err(pw, f"unknown or inactive wrap object {name!r}")
                entry = {"surface": name}
                rng = pw.find("range")
                if rng is not None:
                    lo, hi = (round(x) for x in _floats(self.path, rng, 2, pw))
                    if lo >= 1 or hi >= 1:
                        n = len(points)
                        entry["points"] = [lo if lo >= 1 else 1, hi if hi >= 1 else n]
                path_wraps.append(entry)
            f_max = _float(self.path, el, "max_isometric_force")
            l_opt = _float(self.path, el, "optimal_fiber_length")
            vmax = _float(self.path, el, "max_contraction_velocity", 10.0)
            out.append({
                "name": el.name,
                "origin": points[0],
                "via": points[1:-1],
                "insertion": points[-1],
                "wraps": path_wraps,
                "f_max": f_max,
                "l_opt": l_opt,
                "tendon_slack_length": _float(self.path, el, "tendon_slack_length"),
                "pennation_at_optimal": _float(self.path, el, "pennation_angle_at_optimal", 0.0),
                "v_max": -vmax * l_opt,
                "source": f"{self.file}:{el.line} {el.tag}",
            })  # fmt: skip
            self.src(f"muscles.{el.name}", el, "path points, wraps, max_isometric_force, "
                     "optimal_fiber_length, tendon_slack_length, pennation_angle_at_optimal, "
                     "max_contraction_velocity")  # fmt: skip
        return out


def _shift(J: np.ndarray, m: float, d: np.ndarray) -> np.ndarray:
    """Inertia about a point displaced by -d from the mass centre (parallel axis theorem)."""
    return J + m * (float(d @ d) * np.eye(3) - np.outer(d, d))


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
