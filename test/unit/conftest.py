"""Shared fixtures for the ROS-free unit tests."""
from __future__ import annotations

import os

import pytest
from hypothesis import settings

# Property tests draw the same examples on every run (CI must not fail by chance); set
# SAP_HYPOTHESIS_RANDOM=1 to explore new examples locally.
settings.register_profile("deterministic", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile("explore" if os.environ.get("SAP_HYPOTHESIS_RANDOM") else "deterministic")

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SHARED_DATA = os.path.abspath(os.environ.get("SAP_SHARED_DATA", os.path.join(REPO_ROOT, "..", "shared", "data")))


@pytest.fixture
def shared_data() -> str:
    """Path of ../shared/data (real LiDAR bags); the test is skipped when it is absent."""
    if not os.path.isdir(os.path.join(SHARED_DATA, "real")):
        pytest.skip("../shared/data is absent")
    return SHARED_DATA
