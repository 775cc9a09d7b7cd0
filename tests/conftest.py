"""Shared fixtures."""

from __future__ import annotations

import pytest
from hypothesis import settings

from quadcrawl.design import Design, load_design

settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True)
settings.register_profile("dev", max_examples=100, deadline=None)
settings.load_profile("ci")


@pytest.fixture(scope="session")
def design() -> Design:
    """The reference robot."""
    return load_design()
