"""The path vocabulary of :mod:`biooc.muscles.geometry`: the path kinds are the scenario's
``path`` strings, and a path kind given as a string becomes the enum."""

from __future__ import annotations

import typing

import numpy as np

from biooc.muscles.geometry import PATH_CASES, Attachment, MuscleGeometry, PathKind
from biooc.scenario.muscle import MuscleSpec


def test_path_kinds_are_the_scenario_strings():
    scenario = set(typing.get_args(MuscleSpec.model_fields["path"].annotation))
    assert scenario == {k.value for k in PathKind} - {PathKind.POINTS.value}
    assert PathKind("smooth") is PathKind.SMOOTH
    assert f"{PathKind.WRAP}" == "wrap"  # formats as its YAML string


def test_a_string_path_becomes_the_enum():
    a = Attachment("upper_arm", np.zeros(3))
    assert MuscleGeometry("BIC", a, a, "line").path is PathKind.LINE


def test_path_cases_are_unique():
    assert len(set(PATH_CASES)) == len(PATH_CASES)
