"""Shared pieces of the scenario schema: the base model, common field types and the
located error that validators raise (see :mod:`biooc.scenario.schema`)."""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Sequence
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, StringConstraints
from pydantic_core import PydanticCustomError

GROUND = "ground"
"""Name of the fixed inertial frame; a joint's ``parent`` defaults to it."""

Vec3 = tuple[float, float, float]
"""Three components; accepted from a YAML list, finite floats only."""

Name = Annotated[str, StringConstraints(min_length=1, pattern=r"^[A-Za-z0-9_-]+$")]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]

_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")


class Spec(BaseModel):
    """Base of every section: unknown keys are errors, floats must be finite."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


def field_path(loc: Iterable[str | int]) -> str:
    """Format a location tuple as a field path, e.g. ``model.joints[2].axis``.

    Parameters
    ----------
    loc
        Keys (str) and list indices (int) from the document root.

    Returns
    -------
    str
        The dotted path; keys that are not plain names are quoted, ``angles_deg['a b']``.
    """
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _NAME_RE.match(str(part)):
            out += f".{part}" if out else str(part)
        else:
            out += f"[{str(part)!r}]"
    return out


def field_error(loc: tuple[str | int, ...], detail: str) -> PydanticCustomError:
    """Error for the value at ``loc`` (relative to the validating model)."""
    return PydanticCustomError(
        "biooc_field",
        "{field}: {detail}",
        {"field": field_path(loc), "detail": detail, "loc": loc},
    )


def unknown_name(kind: str, plural: str, name: str, known: Sequence[str]) -> str:
    """Message for a reference to an unknown name, with the close match if there is one."""
    listed = ", ".join(sorted(known)) if known else "none"
    msg = f"unknown {kind} {name!r}; known {plural}: {listed}"
    close = difflib.get_close_matches(name, list(known), n=1)
    if close:
        msg += f"; did you mean {close[0]!r}?"
    return msg
