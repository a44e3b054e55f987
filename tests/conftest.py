"""Shared fixtures: small parameter sets and a state builder for hand-made situations."""

from __future__ import annotations

import pytest

from uavsearch.env import make
from uavsearch.env.params import EnvParams


@pytest.fixture(scope="session")
def s0():
    """S0 with the evasive evader."""
    return make("S0", "evasive")


@pytest.fixture(scope="session")
def open_params():
    """S0's searchers and rules in an area without obstacles."""
    return EnvParams(evader="evasive")
