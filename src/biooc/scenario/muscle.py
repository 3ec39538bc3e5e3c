"""Schema of the muscles of a model (``model.muscles``), Maas (2014) ch. 6 and Table C.2."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from biooc.scenario._base import Name, Positive, Spec, Vec3
from biooc.scenario.path_spec import PathWrapSpec


class AttachmentSpec(Spec):
    """A muscle attachment: a point (m) in the body's directors from its centre of mass; with
    ``joint`` (a cardan joint whose child is the body) in that joint's frame (n1, n2 x n1, n2),
    which follows the joint's first rotation only (the triceps on the olecranon, (9.9))."""

    body: Name
    point: Vec3 = Field(description="m")
    joint: Name | None = None


class MuscleSpec(Spec):
    """A Hill-type muscle (6.19) with its path from origin to insertion."""

    name: Name
    origin: AttachmentSpec
    insertion: AttachmentSpec
    path: Literal["line", "wrap", "smooth"] = "line"
    l_opt: Positive = Field(description="Optimal length, m.")
    f_max: Positive = Field(description="Maximal isometric force, N.")
    pcsa_cm2: Positive | None = Field(
        None, description="Physiological cross-sectional area, cm^2 (documentation)."
    )
    v_max: float | None = Field(None, lt=0, description="m/s; default -10 l_opt per second.")
    l_min_ratio: float | None = Field(None, gt=0, lt=1, description="l_min / l_opt.")
    k_p: float = Field(0.0, ge=0, description="Parallel elasticity, N/m.")
    sphere_radius: Positive = Field(
        0.03, description="Radius of the joint sphere a wrapping path avoids, m."
    )
    source: str = Field("", description="Where the attachment points come from.")
    via: list[AttachmentSpec] = Field(
        default_factory=list,
        description="Path points between origin and insertion (a body may be 'ground').",
    )
    wraps: list[PathWrapSpec] = Field(
        default_factory=list, description="Wrap surfaces (model.wrap_surfaces) on the path."
    )
    tendon_slack_length: float = Field(
        0.0, ge=0, description="Rigid tendon: fibre length along it = path length minus this, m."
    )
    pennation_at_optimal: float = Field(
        0.0, ge=0, lt=1.5, description="Pennation angle at l_opt (constant width), rad."
    )
