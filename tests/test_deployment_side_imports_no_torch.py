"""The deployment side must run on numpy, OpenCV and onnxruntime alone: importing it must not import torch.

(The source-level rules, no application importing ``uadlib.sim`` and the worlds importing no application among
them, are in test_import_rules.py.)
"""

import json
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


# One interpreter imports every module in turn with torch blocked (an ``import torch`` anywhere raises), so a
# module that reaches torch fails with its own import chain, whatever was imported before it; one process
# instead of one per module keeps the check under a second.
PROBE = """
import importlib, json, sys, traceback
sys.modules['torch'] = None  # any 'import torch' now raises ImportError
results = {}
for name in sys.argv[1:]:
    try:
        importlib.import_module(name)
        loaded = [m for m, v in sys.modules.items() if v is not None and m.split('.')[0] == 'torch']
        results[name] = 'ok' if not loaded else f'torch modules loaded: {loaded}'
    except BaseException:
        results[name] = traceback.format_exc()
print(json.dumps(results))
"""


@pytest.fixture(scope="module")
def imported() -> dict[str, str]:
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, *DEPLOYMENT], capture_output=True, text=True, timeout=300, check=False
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("module", DEPLOYMENT)
def test_imports_without_torch(module, imported):
    assert imported[module] == "ok", imported[module]


def test_the_probe_fails_a_module_that_imports_torch():
    """The check can fail: a module importing torch is reported with its traceback."""
    proc = subprocess.run([sys.executable, "-c", PROBE, "uadlib.engine"], capture_output=True, text=True, timeout=300)
    result = json.loads(proc.stdout.strip().splitlines()[-1])["uadlib.engine"]
    assert "ImportError" in result or "ModuleNotFoundError" in result, result


def test_mapping_imports_neither_torch_nor_scipy():
    code = "import sys, uadlib.mapping, uadlib.stereo.pointcloud; print('torch' in sys.modules, 'scipy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
