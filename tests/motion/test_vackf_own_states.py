"""``VACKF(own_states=True)``, the filter a patched tracker builds: ``update`` gives the same result as the checked
filter, still refuses bad shapes, NaN and sizes <= 0 by name, and skips only the positive-definiteness re-check."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.motion.vackf import VACKF


@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
def test_update_is_bit_identical_to_the_checked_filter(measurement):
    rng = np.random.default_rng(0)
    checked, own = VACKF(measurement), VACKF(measurement, own_states=True)
    z0 = np.array([500.0, 400.0, 0.41 if measurement == "xyah" else 40.0, 120.0])
    m, P = checked.initiate(z0)
    for _ in range(20):
        m, P = checked.predict(m, P)
        z = z0 + rng.normal(0, [3.0, 3.0, 0.01 if measurement == "xyah" else 1.0, 1.0])
        a, b = checked.update(m, P, z), own.update(m, P, z)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
        m, P = a


def test_own_states_still_refuses_bad_input_by_name():
    kf = VACKF("xyah", own_states=True)
    m, P = kf.initiate(np.array([500.0, 400.0, 0.41, 120.0]))
    z = np.array([500.0, 400.0, 0.41, 120.0])
    with pytest.raises(ValueError, match="NaN"):
        kf.update(np.where(np.arange(9) == 0, np.nan, m), P, z)
    with pytest.raises(ValueError, match="shape"):
        kf.update(m[:8], P, z)
    bad = m.copy()
    bad[3] = -1.0
    with pytest.raises(ValueError, match="> 0"):
        kf.update(bad, P, z)


def test_only_the_pd_recheck_is_skipped():
    m, P = VACKF("xyah").initiate(np.array([500.0, 400.0, 0.41, 120.0]))
    not_pd = P.copy()
    not_pd[0, 0] = -1.0  # finite, symmetric, not positive definite
    z = np.array([500.0, 400.0, 0.41, 120.0])
    with pytest.raises(ValueError, match="positive definite"):
        VACKF("xyah").update(m, not_pd, z)
    VACKF("xyah", own_states=True).update(m, not_pd, z)  # trusted: the filter never produces such a state
    with pytest.raises(ValueError, match="positive definite"):
        VACKF("xyah", own_states=True).predict(m, not_pd)  # the other public methods check as always


def test_adapters_build_their_filters_with_own_states():
    from socialtrack_plugins.adapters._common import build_kf
    from socialtrack_plugins.config import SocialTrackConfig

    assert build_kf("xyah", SocialTrackConfig(), "adaptive").own_states
    assert not VACKF("xyah").own_states
