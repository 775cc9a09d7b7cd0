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


#: The paper's attitude law alone: its 5 deg thresholds and no levelling integral.
PAPER_LAW = {"fpfc.theta1_deg": 5.0, "fpfc.theta2_deg": 5.0, "fpfc.level_rate": 0.0}


@pytest.fixture(scope="session")
def paper_law_design() -> Design:
    """The reference robot with the paper's attitude law alone (:data:`PAPER_LAW`)."""
    return load_design(overrides=PAPER_LAW)
