"""Shared fixtures."""

from __future__ import annotations

import pytest
from hypothesis import settings

from quadcrawl.design import PAPER_ATTITUDE_LAW, Design, load_design

settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True)
settings.register_profile("dev", max_examples=100, deadline=None)
settings.load_profile("ci")


@pytest.fixture(scope="session")
def design() -> Design:
    """The reference robot."""
    return load_design()


@pytest.fixture(scope="session")
def paper_law_design() -> Design:
    """The reference robot with the paper's attitude law alone (5 deg, no integral)."""
    return load_design(overrides=dict(PAPER_ATTITUDE_LAW))
