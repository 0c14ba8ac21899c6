"""Keep BLAS single-threaded in the motion tests.

The reference filters (boxmot) call scipy's tiny-matrix LAPACK/BLAS routines; with a multi-threaded
OpenBLAS pool on a loaded machine those calls were measured to stall (~14 ms each instead of ~8 us),
which made the host-equivalence tests 20x slower without changing any result.
"""
from __future__ import annotations

import pytest


@pytest.fixture(autouse=True, scope="session")
def _single_threaded_blas():
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield
