"""Muscles and wrap objects of an .osim model: Hill parameters, path points, WrapCylinder
(with its quadrant), WrapSphere and WrapEllipsoid (as its inscribed sphere by default,
:data:`biooc.scenario.osim_base.ELLIPSOID_KIND`) (:mod:`biooc.scenario.osim`)."""

from __future__ import annotations

from biooc.scenario.osim_base import (
    ELLIPSOID_KIND,
    MUSCLE_TYPES,
    _bool,
    _float,
    _floats,
    body_fixed_xyz,
)
from biooc.scenario.osim_xml import XmlElement


class OsimMuscles:
    """The muscle half of the importer (mixed into :class:`biooc.scenario.osim._Importer`)."""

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
                    if dims.min() <= 0:
                        raise self.err(w, "an ellipsoid needs positive dimensions")
                    # as its inscribed sphere (ELLIPSOID_KIND); the semi-axes and their
                    # directions make it an ellipsoid with kind: ellipsoid
                    entry["kind"] = ELLIPSOID_KIND
                    entry["radius"] = float(dims.min())
                    entry["ellipsoid"] = [float(x) for x in dims]
                    entry["axes"] = [
                        [float(x) for x in self.dir_to_base(b.name, R[:, i])] for i in range(3)
                    ]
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
