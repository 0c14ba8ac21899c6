"""The package's public face: lazy names, and the host dispatch of socialtrack_plugins.patch."""
from __future__ import annotations

import subprocess
import sys

import pytest

import socialtrack_plugins as st


def test_import_is_cheap_and_patches_nothing():
    code = (
        "import sys, socialtrack_plugins;"
        "assert 'torch' not in sys.modules, 'torch imported';"
        "assert 'boxmot' not in sys.modules and 'ultralytics' not in sys.modules, 'host imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_contract_names_resolve():
    for name in ("VACKF", "GMCS", "STMP", "SocialTrackConfig", "LowQualityHandler", "patch"):
        assert getattr(st, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        st.nope  # noqa: B018


def test_patch_dispatches_on_the_host_class_and_its_subclasses():
    from boxmot import ByteTrack

    from socialtrack_plugins.adapters.boxmot import SocialByteTrack

    plain = st.patch(ByteTrack(), gmcs=False, stmp=False)
    assert type(plain.kalman_filter).__name__ == "VACKF"
    sub = SocialByteTrack()  # patched at construction; patching again with the same settings is a no-op
    assert st.patch(sub) is sub
    assert type(sub.kalman_filter).__name__ == "VACKF"


def test_patch_refuses_unknown_hosts():
    class MyTracker:
        pass

    with pytest.raises(TypeError, match="unknown host tracker"):
        st.patch(MyTracker())
