from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

from npulse.protocol.codebook import load_codebook

from protocol_fixtures import HELLO, PAPER90

settings.register_profile("default", max_examples=60, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("long", max_examples=1000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("NPULSE_HYPOTHESIS", "default"))


@pytest.fixture(scope="session")
def paper90():
    return load_codebook(PAPER90)


@pytest.fixture(scope="session")
def hello():
    return load_codebook(HELLO)
