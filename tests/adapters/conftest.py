"""Fixtures of the adapter tests: the official stand-in modules and a ``Driver`` per host (tests/host_drivers.py)."""
from __future__ import annotations

import pytest

from host_drivers import Driver, standin_modules


@pytest.fixture
def official_modules():
    """Freshly imported official stand-in modules (``.bt``, ``.bs``), unpatched, for one test."""
    with standin_modules() as modules:
        yield modules


@pytest.fixture
def driver(request, official_modules, tmp_path):
    """``Driver`` of the host named by the test's indirect parameter (e.g. "boxmot-bytetrack")."""
    return Driver(request.param, official_modules, tmp_path)
