"""The action network's exporter beside the detector's: the tag it writes is the one the tracker reads."""

from __future__ import annotations

import subprocess
import sys

import pytest

from uadlib.export import action_net_metadata
from uadlib.models.action_net import ActionNet, ActionNetConfig
from uadlib.track.actions import ACTIONS
from uadlib.track.adnet import ACTION_NET_FORMAT

TINY = ActionNetConfig(patch_size=32, channels=(4, 8, 8), kernels=(5, 3, 3), strides=(1, 1, 1), fc=8, history=2)


def test_metadata_carries_the_readers_tag_and_the_action_set():
    meta = action_net_metadata(ActionNet(TINY), alpha=0.05, context=1.25, run="r1")
    assert meta["format"] == ACTION_NET_FORMAT and meta["actions"] == list(ACTIONS)
    assert (meta["patch_size"], meta["history"], meta["alpha"], meta["context"]) == (32, 2, 0.05, 1.25)
    assert meta["run"] == "r1"


def test_the_export_package_loads_the_action_exporter_on_first_use():
    code = (
        "import sys, uadlib.export\n"
        "before = sorted(m for m in sys.modules if m.startswith('uadlib.track'))\n"
        "f = uadlib.export.export_action_net\n"
        "print(before, f.__module__)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    assert out.stdout.split() == ["[]", "uadlib.export.action"]


def test_an_unknown_name_is_still_an_attribute_error():
    import uadlib.export

    with pytest.raises(AttributeError, match="export_nothing"):
        uadlib.export.export_nothing  # noqa: B018
