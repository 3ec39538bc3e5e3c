"""Applied joint loads of the scenario schema: constant, tabulated and harmonic."""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from pydantic import ConfigDict, Discriminator, Field, RootModel, Tag, model_validator

from biooc.scenario._base import Name, Spec, field_error


class ConstantLoad(RootModel[list[float]]):
    """A constant load, written as a plain list of its components."""

    model_config = ConfigDict(allow_inf_nan=False)
    root: list[float] = Field(min_length=1)

    def value(self, t: float) -> np.ndarray:
        """The load at time ``t`` (s); shape (width,)."""
        return np.array(self.root, dtype=float)

    def width(self) -> int:
        """Number of components."""
        return len(self.root)


class TableLoad(Spec):
    """A load piecewise linear in time between table rows, held constant outside."""

    times: list[float] = Field(min_length=2, description="Strictly increasing times, in s.")
    values: list[list[float]] = Field(description="One row per time, each of the load's width.")

    @model_validator(mode="after")
    def _check_table(self) -> TableLoad:
        for i in range(1, len(self.times)):
            if self.times[i] <= self.times[i - 1]:
                msg = (
                    f"times must be strictly increasing, but {self.times[i]:g} follows "
                    f"{self.times[i - 1]:g}"
                )
                raise field_error(("times", i), msg)
        if len(self.values) != len(self.times):
            msg = (
                f"{len(self.values)} rows of values for {len(self.times)} times; "
                "give one row per time"
            )
            raise field_error(("values",), msg)
        width = len(self.values[0])
        if width == 0:
            raise field_error(("values", 0), "a row of values must not be empty")
        for i, row in enumerate(self.values):
            if len(row) != width:
                msg = f"row has {len(row)} values, row 0 has {width}"
                raise field_error(("values", i), msg)
        return self

    def value(self, t: float) -> np.ndarray:
        """The load at time ``t`` (s), linearly interpolated; shape (width,)."""
        table = np.asarray(self.values, dtype=float)
        return np.array([np.interp(t, self.times, column) for column in table.T])

    def width(self) -> int:
        """Number of components."""
        return len(self.values[0])


class HarmonicLoad(Spec):
    """A load ``offset + amplitude * sin(2 pi f t + phase)``, componentwise."""

    amplitude: list[float] = Field(min_length=1, description="Amplitude per component.")
    frequency_hz: float = Field(ge=0, description="Frequency f, in Hz.")
    phase_deg: float = Field(0.0, description="Phase, in degrees.")
    offset: list[float] | None = Field(None, description="Offset per component (default 0).")

    @model_validator(mode="after")
    def _check_offset(self) -> HarmonicLoad:
        if self.offset is not None and len(self.offset) != len(self.amplitude):
            msg = f"offset has {len(self.offset)} components, amplitude has {len(self.amplitude)}"
            raise field_error(("offset",), msg)
        return self

    def value(self, t: float) -> np.ndarray:
        """The load at time ``t`` (s); shape (width,)."""
        amplitude = np.asarray(self.amplitude, dtype=float)
        offset = np.zeros_like(amplitude) if self.offset is None else np.asarray(self.offset)
        phase = math.radians(self.phase_deg)
        return offset + amplitude * math.sin(2 * math.pi * self.frequency_hz * t + phase)

    def width(self) -> int:
        """Number of components."""
        return len(self.amplitude)


def _load_kind(v: Any) -> str | None:
    """Tag of a load value: a list is constant, a mapping with times a table, with
    amplitude a harmonic."""
    if isinstance(v, ConstantLoad | list | tuple):
        return "constant"
    if isinstance(v, TableLoad):
        return "table"
    if isinstance(v, HarmonicLoad):
        return "harmonic"
    if isinstance(v, dict):
        if "times" in v or "values" in v:
            return "table"
        if "amplitude" in v or "frequency_hz" in v:
            return "harmonic"
    return None


LoadValue = Annotated[
    Annotated[ConstantLoad, Tag("constant")]
    | Annotated[TableLoad, Tag("table")]
    | Annotated[HarmonicLoad, Tag("harmonic")],
    Discriminator(
        _load_kind,
        custom_error_type="load_kind",
        custom_error_message="expected a list of constant values, a table {times, values} "
        "or a harmonic {amplitude, frequency_hz, phase_deg, offset}",
    ),
]


class LoadSpec(Spec):
    """A generalised load on a joint, added to the joint's generalised forces.

    Several loads on one joint add up.
    """

    joint: Name = Field(description="Joint name.")
    torque: LoadValue = Field(
        description="One component per joint dof: N m about the joint's axes; for a free "
        "joint (Fx, Fy, Fz, Tx, Ty, Tz) in N and N m, global frame. A list (constant), a "
        "table {times, values} or a harmonic {amplitude, frequency_hz, phase_deg, offset}."
    )

    def value(self, t: float) -> np.ndarray:
        """The load at time ``t`` (s); shape (width,)."""
        return self.torque.value(t)

    def width(self) -> int:
        """Number of components."""
        return self.torque.width()
