"""The companion-computer install: the wheel installed as ``pip install uadlib-*.whl`` (its base dependencies
only: numpy, OpenCV, PyYAML, tqdm, onnxruntime) in a fresh virtual environment that does not see this
machine's site-packages. torch and onnx are absent there; uad-predict and uad-avoid --sim run on a model
exported here, and the training commands answer with one line naming what to install.

The dependencies come from the machine's package index (pip as configured here).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from uadlib import build_model
from uadlib.export import detector_metadata, export_onnx

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]


def _run(cmd: list[str], cwd: Path, env: dict | None = None, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def _ok(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 0, (
        f"{' '.join(map(str, proc.args))} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    )
    return proc.stdout + proc.stderr


def _source_copy(dst: Path) -> Path:
    """The files a clean clone would hold (tracked, plus new files git does not ignore)."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split("\0")
    for rel in filter(None, listed):
        if (REPO / rel).is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, dst / rel)
    return dst


@pytest.fixture(scope="module")
def companion(tmp_path_factory) -> dict:
    """The wheel built here, installed with its dependencies into a venv without system site-packages."""
    tmp = tmp_path_factory.mktemp("companion")
    src = _source_copy(tmp / "src")
    dist = tmp / "dist"
    dist.mkdir()
    hook = "import sys; from setuptools import build_meta; build_meta.build_wheel(sys.argv[1])"
    _ok(_run([sys.executable, "-c", hook, str(dist)], cwd=src))
    wheel = next(dist.glob("*.whl"))
    root = tmp / "venv"
    venv.EnvBuilder(system_site_packages=False, with_pip=True).create(root)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    env.update(PATH=f"{root / 'bin'}{os.pathsep}{env.get('PATH', '')}", OMP_NUM_THREADS="1")
    _ok(_run([str(root / "bin" / "python"), "-m", "pip", "install", "--quiet", str(wheel)], cwd=tmp, env=env))
    work = tmp / "work"
    work.mkdir()
    return {"python": root / "bin" / "python", "bin": root / "bin", "env": env, "work": work}


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    """A tiny yolov8n detector exported in this (training) environment."""
    torch.manual_seed(0)
    net = build_model("yolov8n.yaml", nc=2).eval()
    net.names = ["pole", "tree"]
    path = tmp_path_factory.mktemp("companion_model") / "det.onnx"
    return export_onnx(net, torch.zeros(1, 3, 96, 128), path, metadata=detector_metadata(net, (96, 128)))


def test_torch_and_onnx_are_not_installed(companion):
    for package in ("torch", "onnx"):
        proc = _run([str(companion["python"]), "-c", f"import {package}"], companion["work"], companion["env"])
        assert proc.returncode != 0 and "ModuleNotFoundError" in proc.stderr, package
    out = _ok(_run([str(companion["python"]), "-c", "import uadlib, onnxruntime, cv2; print(uadlib.__file__)"],
                   companion["work"], companion["env"]))  # fmt: skip
    assert str(companion["python"].parents[1]) in out


def test_predict_and_avoid_run_on_an_exported_model(companion, model):
    work, env, bin_dir = companion["work"], companion["env"], companion["bin"]
    image = work / "scene.jpg"
    cv2.imwrite(str(image), np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8))
    out = _ok(_run([str(bin_dir / "uad-predict"), str(image), "--model", str(model), "--save-json", "--quiet",
                    "--project", str(work / "runs"), "--name", "p"], work, env))  # fmt: skip
    assert "1 images" in out and (work / "runs" / "p" / "predictions.json").is_file()
    out = _ok(_run([str(bin_dir / "uad-avoid"), "--sim", "--model", str(model), "--max-steps", "3", "--quiet",
                    "--no-draw", "--project", str(work / "runs"), "--name", "a"], work, env))  # fmt: skip
    assert "3 frames" in out and (work / "runs" / "a" / "config.yaml").is_file()


@pytest.mark.parametrize(
    ("command", "argv"),
    [("uad-train", ["quickstart"]), ("uad-val", ["best.pt"]), ("uad-export", ["best.pt"]), ("uad-info", ["yolov8n"])],
)
def test_training_commands_say_what_to_install(companion, command, argv):
    proc = _run([str(companion["bin"] / command), *argv], companion["work"], companion["env"])
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "needs torch" in lines[0] and 'pip install "uadlib[train]"' in lines[0]
