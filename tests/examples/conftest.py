"""Fixtures of the muscle example tests: a report site of the example results."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def example_site(tmp_path_factory, example_results):
    """The report site of the muscle example results alone (``example_results``)."""
    from biooc.report.site import build_site

    return build_site(list(example_results.values()), tmp_path_factory.mktemp("example-site"))
