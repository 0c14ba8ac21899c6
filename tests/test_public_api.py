"""The package's public face: lazy names, and the host dispatch of socialtrack_plugins.patch."""
from __future__ import annotations

import inspect
import subprocess
import sys

import pytest

import socialtrack_plugins as st


def test_import_is_cheap():
    code = (
        "import sys, socialtrack_plugins;"
        "assert 'torch' not in sys.modules, 'torch imported';"
        "assert 'boxmot' not in sys.modules and 'ultralytics' not in sys.modules, 'host imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


_SNAPSHOT = """
import sys
import boxmot.trackers.box.bytetrack.tracker as bt, boxmot.trackers.box.botsort.tracker as bs
import ultralytics.trackers.byte_tracker as ub, ultralytics.trackers.bot_sort as us, ultralytics.trackers.track as ut

def snap():
    out = {}
    for mod in (bt, bs, ub, us, ut):
        out[mod.__name__] = {k: v for k, v in vars(mod).items() if not k.startswith("__")}
        for k, v in vars(mod).items():
            if isinstance(v, type):
                out[f"{mod.__name__}.{k}"] = dict(vars(v))
    out["TRACKER_MAP"] = dict(ut.TRACKER_MAP)
    out["shared_kalman"] = (ub.STrack.shared_kalman, us.BOTrack.shared_kalman)
    return out

before = snap()
import socialtrack_plugins as st
for name in st.__all__:
    getattr(st, name)
import socialtrack_plugins.adapters.boxmot, socialtrack_plugins.adapters.ultralytics, socialtrack_plugins.adapters.official
import socialtrack_plugins.evaluation.hosts
after = snap()
changed = sorted(k for k in before if before[k] != after[k]) + sorted(set(after) - set(before))
assert not changed, f"importing socialtrack_plugins changed {changed}"
"""


def test_importing_everything_patches_nothing():
    pytest.importorskip("boxmot")
    pytest.importorskip("ultralytics")
    subprocess.run([sys.executable, "-c", _SNAPSHOT], check=True)


def test_contract_names_resolve():
    from socialtrack_plugins.config import SocialTrackConfig
    from socialtrack_plugins.motion.vackf import VACKF
    from socialtrack_plugins.social.gmcs import GMCS, GMCSResult, group_motion_compensation
    from socialtrack_plugins.social.handler import LowQualityHandler
    from socialtrack_plugins.social.stmp import STMP

    assert st.VACKF is VACKF and st.SocialTrackConfig is SocialTrackConfig and st.STMP is STMP
    assert st.LowQualityHandler is LowQualityHandler
    assert st.GMCS is GMCS and st.group_motion_compensation is group_motion_compensation
    assert callable(STMP.pretrained) and GMCSResult._fields[:2] == ("centres", "has_neighbour")
    kf = st.VACKF("xywh", adaptive=False)
    assert kf.measurement == "xywh" and not kf.adaptive and kf.initiate([10, 20, 5, 8])[0].shape == (9,)
    assert st.SocialTrackConfig.preset("paper") == st.SocialTrackConfig()
    params = inspect.signature(st.patch).parameters
    assert {"vackf", "gmcs", "stmp", "config"} <= set(params)
    assert any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())  # forwards every other keyword
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        st.nope  # noqa: B018


def test_patch_dispatches_on_the_host_class_and_its_subclasses():
    pytest.importorskip("boxmot")
    from boxmot import ByteTrack

    from socialtrack_plugins.adapters.boxmot import SocialByteTrack

    plain = st.patch(ByteTrack(), gmcs=False, stmp=False, config="paper")
    assert type(plain.kalman_filter).__name__ == "VACKF"
    sub = SocialByteTrack()  # patched at construction; patching again with the same settings is a no-op
    assert st.patch(sub) is sub
    assert type(sub.kalman_filter).__name__ == "VACKF"


def test_patch_refuses_unknown_hosts():
    class MyTracker:
        pass

    with pytest.raises(TypeError, match="unknown host tracker"):
        st.patch(MyTracker())


@pytest.mark.parametrize("cls_name", ["ByteTrackTracker", "BoTSORTTracker"])
def test_patch_dispatches_roboflow_trackers(cls_name):
    trackers = pytest.importorskip("trackers")
    from socialtrack_plugins.adapters import trackers as adapter

    tracker = st.patch(getattr(trackers, cls_name)(), config="paper")
    assert adapter.is_patched(tracker)
    assert type(tracker).__name__ == f"Social{cls_name}"


def test_every_registered_adapter_has_the_contract():
    from socialtrack_plugins.adapters import ADAPTERS, adapter_name

    pytest.importorskip("boxmot")
    pytest.importorskip("ultralytics")
    pytest.importorskip("trackers")
    from importlib import import_module

    for name in ADAPTERS:
        module = import_module(f"socialtrack_plugins.adapters.{name}")
        for attr in ("patch", "unpatch", "is_patched", "register", "unregister", "apply_protocol"):
            assert callable(getattr(module, attr, None)), (name, attr)
    assert adapter_name(object()) is None
