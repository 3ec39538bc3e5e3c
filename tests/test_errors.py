"""``with_file``: a build error gets the scenario file in front of its field path; an
interruption that arrives while building stays the plain interruption (the CLI prints
``error: interrupted (SIGTERM)`` whenever the signal arrives)."""

from __future__ import annotations

from biooc.errors import InterruptError, ScenarioError, with_file


def test_a_field_error_gets_the_file_in_front_of_its_path():
    exc = with_file(ScenarioError("must be positive", path="simulation.dt"), "s.yaml")
    assert isinstance(exc, ScenarioError)
    assert str(exc) == "s.yaml: simulation.dt: must be positive"


def test_an_interruption_while_building_is_not_about_the_file():
    interrupted = InterruptError("interrupted (SIGTERM)")
    assert with_file(interrupted, "s.yaml") is interrupted
    assert str(interrupted) == "interrupted (SIGTERM)"
