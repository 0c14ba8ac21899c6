"""social/cost.py: the bonus subtracted inside the host's gate (the Mahalanobis and confidence terms use it)."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.social.cost import apply_bonus


def test_apply_bonus_keeps_the_hosts_gate_both_ways():
    cost = np.array([[0.10, 0.79, 0.85]])
    out = apply_bonus(cost, np.array([[0.2, -0.2, 0.3]]), thresh=0.8)
    np.testing.assert_allclose(out, [[-0.10, 0.80, 0.85]])  # a penalty cannot push past the gate, nor a bonus in
    with pytest.raises(ValueError, match="one shape"):
        apply_bonus(cost, np.zeros((2, 3)), 0.8)
