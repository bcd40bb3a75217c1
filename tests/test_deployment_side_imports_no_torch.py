"""The deployment side must run on numpy, OpenCV and onnxruntime alone: importing it must not import torch.

(The source-level rules, no application importing ``uadlib.sim`` and the worlds importing no application among
them, are in test_import_rules.py.)
"""

import subprocess
import sys

import pytest

DEPLOYMENT = [
    "uadlib",
    "uadlib.core",
    "uadlib.core.letterbox",
    "uadlib.core.images",
    "uadlib.core.resources",
    "uadlib.runtime",
    "uadlib.runtime.live",
    "uadlib.vehicle",
    "uadlib.avoid",
    "uadlib.track",
    "uadlib.track.run",
    "uadlib.track.adnet",
    "uadlib.landing",
    "uadlib.road",
    "uadlib.sim",
    "uadlib.sim.flight.run",
    "uadlib.sim.pursuit.loop",
    "uadlib.sim.road.loop",
    "uadlib.sim.landing.loop",
    "uadlib.sim.mission.loop",
    "uadlib.worlds",
    "uadlib.worlds.obstacles",
    "uadlib.worlds.pursuit",
    "uadlib.worlds.stereo_scenes",
    "uadlib.worlds.quadrotor",
    "uadlib.mapping",
    "uadlib.stereo",
    "uadlib.data.synth",
]


@pytest.mark.parametrize("module", DEPLOYMENT)
def test_imports_without_torch(module):
    code = (
        "import sys\n"
        "sys.modules['torch'] = None  # any 'import torch' now raises ImportError\n"
        f"import {module}\n"
        "assert 'torch' not in [m for m, v in sys.modules.items() if v is not None]\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_mapping_imports_neither_torch_nor_scipy():
    code = "import sys, uadlib.mapping, uadlib.stereo.pointcloud; print('torch' in sys.modules, 'scipy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
