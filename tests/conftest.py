"""Shared fixtures."""

import pytest

from nibble_drake.vehicle import load_vehicle


@pytest.fixture(scope="module")
def vehicle():
    """The built-in 2004 F-150 (a fresh copy per test module)."""
    return load_vehicle()
