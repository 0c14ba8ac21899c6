"""``output_detection_box`` through the boxmot adapter: a track updated this frame reports its detection's box; the
ids, and so every association, are those of the same patch without it; the other adapters refuse it."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig

pytest.importorskip("boxmot")


def _frames(n: int = 12) -> list[np.ndarray]:
    """Two boxes moving on curved paths with detection jitter (seeded), scores 0.9 / 0.8."""
    rng = np.random.default_rng(3)
    out = []
    for f in range(n):
        rows = []
        for k, (x0, y0) in enumerate(((100.0, 200.0), (400.0, 220.0))):
            cx = x0 + 6.0 * f + 0.8 * f * f * (1 if k else -1) + rng.normal(0, 1.5)
            cy = y0 + 20.0 * np.sin(f / 3.0) + rng.normal(0, 1.5)
            w, h = 40 + rng.normal(0, 1), 100 + rng.normal(0, 2)
            rows.append([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2, 0.9 - 0.1 * k, 0])
        out.append(np.array(rows, dtype=np.float32))
    return out


def _run(host: str, config: SocialTrackConfig) -> list[np.ndarray]:
    from boxmot import BotSort, ByteTrack

    from socialtrack_plugins.adapters.boxmot import patch

    tracker = ByteTrack() if host == "bytetrack" else BotSort(use_embeddings=False, use_cmc=False)
    patch(tracker, config=config)
    img = np.zeros((720, 1280, 3), np.uint8)
    return [np.asarray(tracker.update(dets, img)) for dets in _frames()]


@pytest.mark.parametrize("host", ["bytetrack", "botsort"])
def test_updated_tracks_report_their_detection_box_and_keep_their_ids(host):
    base = SocialTrackConfig.preset("crossing")  # with the detection-box output on both boxmot hosts
    off = _run(host, base.replace(output_detection_box=False))
    on = _run(host, base.replace(output_detection_box=True))
    dets = _frames()
    shown = 0
    for frame, (a, b) in enumerate(zip(off, on)):
        assert a.shape == b.shape
        if not len(b):
            continue
        np.testing.assert_array_equal(a[:, 4:], b[:, 4:])  # ids, scores, classes, detection indices
        idx = b[:, -1].astype(int)
        np.testing.assert_allclose(b[:, :4], dets[frame][idx, :4], rtol=0, atol=1e-3)
        shown += len(b)
        if frame > 2:  # the filter's posterior is not the detection once the motion model has a say
            assert np.abs(a[:, :4] - b[:, :4]).max() > 0.01
    assert shown >= 16
