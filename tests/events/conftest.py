import os

import pytest

from _evhelpers import DVX, SPARKLERS

# aedat (Rust) prints a backtrace on a caught panic when RUST_BACKTRACE is set; keep logs short.
os.environ["RUST_BACKTRACE"] = "0"


@pytest.fixture
def sparklers():
    return SPARKLERS


@pytest.fixture
def dvx():
    return DVX
