"""Shared fixtures for the ROS-free unit tests."""
from __future__ import annotations

import os

import pytest

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SHARED_DATA = os.path.abspath(os.environ.get("SAP_SHARED_DATA", os.path.join(REPO_ROOT, "..", "shared", "data")))


@pytest.fixture
def shared_data() -> str:
    """Path of ../shared/data (real LiDAR bags); the test is skipped when it is absent."""
    if not os.path.isdir(os.path.join(SHARED_DATA, "real")):
        pytest.skip("../shared/data is absent")
    return SHARED_DATA
