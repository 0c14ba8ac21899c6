"""Fixtures shared across the test folders."""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _load_benchmark(name: str):
    """``benchmarks/<name>.py`` as a module; its imports of sibling scripts (``_report``, ...) resolve while it loads."""
    sys.path.insert(0, str(BENCHMARKS))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(BENCHMARKS))


@pytest.fixture(scope="session")
def load_benchmark():
    """``load_benchmark(name)``: the benchmark script ``benchmarks/<name>.py`` as a module."""
    return _load_benchmark
