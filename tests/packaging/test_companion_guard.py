"""The training commands on an install without torch or onnx: one line naming what to install, exit 2.

A fresh interpreter with ``torch`` and ``onnx`` made unimportable stands in for the companion install
(tests/packaging/test_companion_install.py runs the real one, marked slow).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from uadlib.cli.args import missing_training_package

CODE = """
import contextlib, importlib, io, json, sys
sys.modules["torch"] = None  # any 'import torch' now raises ModuleNotFoundError
sys.modules["onnx"] = None
cases = {"train": ["quickstart"], "val": ["best.pt"], "export": ["best.pt"], "ablate": ["recipe.yaml"],
         "track_train": ["action.yaml"], "info": ["yolov8n.yaml"]}
out = {}
for name, argv in cases.items():
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            rc = importlib.import_module("uadlib.cli." + name).main(argv)
        except SystemExit as e:
            rc = e.code
    out[name] = [rc, err.getvalue()]
print(json.dumps(out))
"""

PROGS = {"train": "uad-train", "val": "uad-val", "export": "uad-export", "ablate": "uad-ablate"}
PROGS |= {"track_train": "uad-track-train", "info": "uad-info"}


@pytest.fixture(scope="module")
def answers() -> dict:
    proc = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("command", list(PROGS))
def test_a_training_command_without_torch_says_what_to_install(answers, command):
    rc, err = answers[command]
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith(f"{PROGS[command]}: needs torch") and 'pip install "uadlib[train]"' in lines[0]


def test_only_the_training_packages_are_named():
    missing = ModuleNotFoundError("No module named 'onnx.helper'", name="onnx.helper")
    assert missing_training_package(missing) == "onnx"
    assert missing_training_package(ModuleNotFoundError("x", name="scipy")) is None
    assert missing_training_package(ImportError("torch")) is None
