"""Joints of an .osim model: frames, the coordinate rotations of PinJoint, UniversalJoint,
BallJoint and CustomJoint, the bodies placed at the reference posture, and the ``joints`` of
the explicit model (:mod:`biooc.scenario.osim`)."""

from __future__ import annotations

import numpy as np

from biooc.scenario.osim_base import (
    _TOL,
    JOINT_TYPES,
    OSIM_TO_BIOOC,
    Frame,
    _Body,
    _bool,
    _float,
    _floats,
    _shift,
    body_fixed_xyz,
)
from biooc.scenario.osim_xml import XmlElement


class OsimJoints:
    """The joint half of the importer (mixed into :class:`biooc.scenario.osim._Importer`)."""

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
