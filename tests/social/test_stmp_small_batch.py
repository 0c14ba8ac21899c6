"""STMP's forward passes (the compiled kernel where numba is installed, and the NumPy pass) against the torch
module at the batch sizes the tracker sends (1..8), at the kernel's largest batch and past it, and a large one."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.social.stmp import STMP, build_module, normalise


@pytest.mark.parametrize("batch", [1, 2, 3, 5, 8, 32, 33, 300])
def test_small_batches_match_the_torch_module(batch):
    import torch

    torch.manual_seed(batch)
    m = build_module(32, residual=True).eval()
    for p in m.parameters():  # larger weights than the init, so that every gate saturates somewhere
        p.data.mul_(3.0)
    pred = STMP.from_module(m)
    rng = np.random.default_rng(batch)
    c = np.cumsum(rng.normal(0, 3, (batch, 8, 2)), axis=1) + rng.uniform(100, 1500, (batch, 1, 2))
    s = np.c_[rng.uniform(20, 80, batch), rng.uniform(50, 300, batch)]
    f = normalise(c, s[:, 1])
    with torch.inference_mode():
        ref = m(torch.as_tensor(f, dtype=torch.float32)).numpy().astype(np.float64)
    assert np.abs(ref - f[:, -1, 2:4]).max() > 0.1  # the network's correction is not trivially small
    np.testing.assert_allclose(pred.predict_normalised(f), ref, rtol=0, atol=2e-5)
    np.testing.assert_allclose(pred._predict_normalised_numpy(f), ref, rtol=0, atol=2e-5)
    # one row alone gives what it gives inside a batch (no cross-talk between columns of the batch)
    np.testing.assert_allclose(pred.predict_normalised(f[-1:]), pred.predict_normalised(f)[-1:], rtol=0, atol=1e-6)
