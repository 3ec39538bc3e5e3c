"""Body shapes of the scenario schema and their mass properties (solid, uniform density).

The body frame sits at the centre of mass along the principal axes. For a cone or a pyramid
the centre of mass lies on the axis a quarter of the height from the base: joint points are
given from there.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field

from biooc.scenario._base import Positive, Spec, Vec3

Axis = Literal[1, 2, 3]


def _principal(axis: int, axial: float, transverse: float) -> Vec3:
    """Principal inertia (J11, J22, J33) of a body of revolution about director ``axis``."""
    J = [transverse, transverse, transverse]
    J[axis - 1] = axial
    return (J[0], J[1], J[2])


class CylinderShape(Spec):
    """Solid circular cylinder, centre of mass at its middle."""

    kind: Literal["cylinder"] = "cylinder"
    length: Positive = Field(description="Length along director `axis`, in m.")
    radius: Positive = Field(description="Radius, in m.")
    axis: Axis = Field(3, description="Director (1, 2 or 3) along the length.")

    def mass_properties(self, density: float) -> tuple[float, Vec3]:
        """Mass in kg and principal inertia about the centre of mass in kg m^2.

        m = rho pi r^2 L, J_axial = m r^2 / 2, J_transverse = m (3 r^2 + L^2) / 12.
        """
        r, L = self.radius, self.length
        m = density * math.pi * r**2 * L
        return m, _principal(self.axis, m * r**2 / 2, m * (3 * r**2 + L**2) / 12)


class CuboidShape(Spec):
    """Solid rectangular box, centre of mass at its centre."""

    kind: Literal["cuboid"] = "cuboid"
    size: tuple[Positive, Positive, Positive] = Field(
        description="Edge lengths (a, b, c) along the directors d1, d2, d3, in m."
    )

    def mass_properties(self, density: float) -> tuple[float, Vec3]:
        """Mass in kg and principal inertia about the centre of mass in kg m^2.

        m = rho a b c, J11 = m (b^2 + c^2) / 12, J22 = m (a^2 + c^2) / 12,
        J33 = m (a^2 + b^2) / 12.
        """
        a, b, c = self.size
        m = density * a * b * c
        return m, (m * (b**2 + c**2) / 12, m * (a**2 + c**2) / 12, m * (a**2 + b**2) / 12)


class ConeShape(Spec):
    """Solid circular cone.

    The centre of mass lies on the axis, L/4 from the base; the body frame is at the centre of
    mass, so joint points (``point_child``, ``point_parent``) must be given from there.
    """

    kind: Literal["cone"] = "cone"
    length: Positive = Field(description="Height (base to apex) along director `axis`, in m.")
    radius: Positive = Field(description="Base radius, in m.")
    axis: Axis = Field(3, description="Director (1, 2 or 3) along the height.")

    def mass_properties(self, density: float) -> tuple[float, Vec3]:
        """Mass in kg and principal inertia about the centre of mass in kg m^2.

        m = rho pi r^2 L / 3, J_axial = 3 m r^2 / 10, J_transverse = 3 m (4 r^2 + L^2) / 80.
        """
        r, L = self.radius, self.length
        m = density * math.pi * r**2 * L / 3
        return m, _principal(self.axis, 3 * m * r**2 / 10, 3 * m * (4 * r**2 + L**2) / 80)


class PyramidShape(Spec):
    """Solid pyramid with a square base, base edges along the two other directors.

    The centre of mass lies on the axis, height/4 from the base; joint points must be given
    from there.
    """

    kind: Literal["pyramid"] = "pyramid"
    base: Positive = Field(description="Edge length of the square base, in m.")
    height: Positive = Field(description="Height (base to apex) along director `axis`, in m.")
    axis: Axis = Field(3, description="Director (1, 2 or 3) along the height.")

    def mass_properties(self, density: float) -> tuple[float, Vec3]:
        """Mass in kg and principal inertia about the centre of mass in kg m^2.

        m = rho b^2 h / 3, J_axial = m b^2 / 10, J_transverse = m (b^2 / 20 + 3 h^2 / 80).
        """
        b, h = self.base, self.height
        m = density * b**2 * h / 3
        return m, _principal(self.axis, m * b**2 / 10, m * (b**2 / 20 + 3 * h**2 / 80))


ShapeSpec = Annotated[
    CylinderShape | CuboidShape | ConeShape | PyramidShape,
    Field(discriminator="kind"),
]
"""A body's shape; ``kind`` selects cylinder, cuboid, cone or pyramid."""
