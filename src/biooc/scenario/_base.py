"""Shared pieces of the scenario schema: the base model, common field types and the
located error that validators raise (see :mod:`biooc.scenario.schema`)."""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Sequence
from types import UnionType
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, model_validator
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
    """Base of every section: unknown keys are errors, floats must be finite, and a YAML
    boolean is refused where a number (or a string) is expected."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _refuse_booleans(cls, data: Any) -> Any:
        return refuse_booleans(cls, data)


def refuse_booleans(model: type[BaseModel], data: Any) -> Any:
    """``data`` unchanged, or an error for the first YAML boolean (``true``, ``no``, ...)
    given to a field of ``model`` that does not take booleans: pydantic would read
    ``steps: true`` as 1 and ``weight: yes`` as 1.0."""
    if not isinstance(data, dict):
        return data
    for key, info in model.model_fields.items():
        if key in data:
            sub = _boolean_inside(data[key], info.annotation)
            if sub is not None:
                msg = (
                    f"expected {_expected(info.annotation)}, found the YAML boolean "
                    f"{_yaml_bool(sub[1])}"
                )
                raise field_error((key, *sub[0]), msg)
    return data


def _yaml_bool(value: bool) -> str:
    return "true" if value else "false"


def _expected(annotation: Any) -> str:
    text = str(annotation)
    return "a number" if "float" in text or "int" in text else "a value of another type"


def _takes_bool(annotation: Any) -> bool:
    origin = get_origin(annotation)
    if annotation is bool or annotation is Any or annotation is object:
        return True
    if origin is Annotated:
        return _takes_bool(get_args(annotation)[0])
    if origin is Literal:
        return any(isinstance(a, bool) for a in get_args(annotation))
    if origin in (Union, UnionType):
        return any(_takes_bool(a) for a in get_args(annotation))
    return False  # nor does a nested model: pydantic wants a mapping there


def _same_shape(value: Any, annotation: Any) -> bool:
    origin = get_origin(annotation)
    if origin is Annotated:
        return _same_shape(value, get_args(annotation)[0])
    if annotation is Any or annotation is object:
        return True
    if isinstance(value, list | tuple):
        return origin in (list, tuple)
    if isinstance(value, dict):
        return origin is dict or (
            isinstance(annotation, type) and issubclass(annotation, BaseModel)
        )
    return True


def _boolean_inside(value: Any, annotation: Any) -> tuple[tuple, bool] | None:
    """(location below the field, the boolean) of a boolean that ``annotation`` does not
    take, or None. Nested models check their own fields."""
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        return _boolean_inside(value, args[0])
    if isinstance(value, bool):
        return None if _takes_bool(annotation) else ((), value)
    if origin in (Union, UnionType):
        # only the arms that take a value of this shape (int | list[int] given a list)
        found = [_boolean_inside(value, a) for a in args if _same_shape(value, a)]
        return None if not found or any(f is None for f in found) else found[0]
    if isinstance(value, dict) and origin is dict and len(args) == 2:
        items: list[tuple[Any, Any]] = [(k, args[1]) for k in value]
    elif isinstance(value, list | tuple) and origin in (list, tuple) and args:
        if origin is tuple and not (len(args) == 2 and args[1] is Ellipsis):
            items = list(zip(range(len(value)), args, strict=False))
        else:
            items = [(i, args[0]) for i in range(len(value))]
    else:
        return None
    for k, arg in items:
        found = _boolean_inside(value[k], arg)
        if found is not None:
            return ((k, *found[0]), found[1])
    return None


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
