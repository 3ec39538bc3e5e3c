"""The pieces the .osim import (:mod:`biooc.scenario.osim`) shares: OpenSim's frame and
angle conventions in biooc's, the element types read, frames and bodies, and the readers of
numbers from XML elements with located errors."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from biooc.errors import ScenarioError
from biooc.scenario.osim_xml import XmlElement

OSIM_TO_BIOOC = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
MUSCLE_TYPES = ("Thelen2003Muscle", "Millard2012EquilibriumMuscle", "DeGrooteFregly2016Muscle")
JOINT_TYPES = ("WeldJoint", "PinJoint", "UniversalJoint", "BallJoint", "CustomJoint")
ELLIPSOID_KIND = "sphere"
"""The wrap kind an imported WrapEllipsoid gets: its inscribed sphere (radius the smallest
semi-axis). The entry also carries the semi-axes and their directions, so ``kind:
ellipsoid`` in the model section makes it the ellipsoid itself (closer to OpenSim's lengths,
harder for Ipopt where OpenSim drops the wrap; see the README, "OpenSim models")."""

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


def _shift(J: np.ndarray, m: float, d: np.ndarray) -> np.ndarray:
    """Inertia about a point displaced by -d from the mass centre (parallel axis theorem)."""
    return J + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
