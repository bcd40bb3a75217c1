"""The package as users install it: a wheel built from the tracked files, installed into a fresh virtual
environment, with no source tree on ``sys.path`` (the check that an editable install hides).

The virtual environment sees the machine's site-packages for the heavy dependencies (torch, onnxruntime,
OpenCV) so the test needs no network; the test asserts that ``uadlib`` itself is imported from the wheel.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tarfile
import textwrap
import venv
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
SHIPPED = {
    "uadlib/configs/models": REPO / "configs" / "models",
    "uadlib/configs/data": REPO / "configs" / "data",
    "uadlib/recipes": REPO / "recipes",
    "uadlib/recipes/ablate": REPO / "recipes" / "ablate",
    "uadlib/weights": REPO / "weights",
}
SHIPPED_PATTERNS = ("*.yaml", "*.pt")


def _run(cmd: list[str], cwd: Path, env: dict | None = None, timeout: float = 600) -> str:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout + proc.stderr


def _source_copy(dst: Path) -> Path:
    """The files git would check out (tracked, plus new files it does not ignore): a clean clone's tree."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split("\0")
    for rel in filter(None, listed):
        src = REPO / rel
        if src.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)
    return dst


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[str, Path]:
    """Build the sdist and the wheel from a copy of the tree with the installed setuptools (no network)."""
    tmp = tmp_path_factory.mktemp("pkg")
    src = _source_copy(tmp / "src")
    dist = tmp / "dist"
    dist.mkdir()
    for hook in ("build_sdist", "build_wheel"):  # one process each, as a build frontend runs them
        _run(
            [
                sys.executable,
                "-c",
                f"import sys; from setuptools import build_meta; build_meta.{hook}(sys.argv[1])",
                str(dist),
            ],
            cwd=src,
        )
    return {"wheel": next(dist.glob("*.whl")), "sdist": next(dist.glob("*.tar.gz")), "tmp": tmp}


def _shipped_files() -> list[tuple[str, Path]]:
    return [(dst, p) for dst, folder in SHIPPED.items() for pat in SHIPPED_PATTERNS for p in folder.glob(pat)]


def test_wheel_and_sdist_carry_every_shipped_yaml_and_checkpoint(built):
    assert any(p.suffix == ".pt" for _, p in _shipped_files())  # the quickstart's pretrained weights
    with zipfile.ZipFile(built["wheel"]) as zf:
        in_wheel = set(zf.namelist())
    assert {f"{dst}/{p.name}" for dst, p in _shipped_files()} - in_wheel == set()
    with tarfile.open(built["sdist"]) as tf:
        in_sdist = {name.split("/", 1)[1] for name in tf.getnames() if "/" in name}
    assert {str(p.relative_to(REPO)) for _, p in _shipped_files()} - in_sdist == set()


def test_wheel_carries_the_py_typed_marker(built):
    """PEP 561: with uadlib/py.typed in the wheel, users' type checkers read the library's annotations."""
    assert (REPO / "uadlib" / "py.typed").is_file()
    with zipfile.ZipFile(built["wheel"]) as zf:
        assert "uadlib/py.typed" in zf.namelist()
    with tarfile.open(built["sdist"]) as tf:
        assert any(name.endswith("/uadlib/py.typed") for name in tf.getnames())


@pytest.fixture(scope="module")
def wheel_env(built) -> dict:
    """A fresh venv holding the wheel (dependencies from the machine), and an environment to run it in."""
    root = built["tmp"] / "venv"
    venv.EnvBuilder(system_site_packages=True, with_pip=True).create(root)
    py = root / "bin" / "python"
    _run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", str(built["wheel"])], cwd=built["tmp"])
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(
        PATH=f"{root / 'bin'}{os.pathsep}{env.get('PATH', '')}",
        UADLIB_DATA=str(built["tmp"] / "data"),
        OMP_NUM_THREADS="1",
    )
    work = built["tmp"] / "work"
    work.mkdir()
    return {"python": py, "bin": root / "bin", "env": env, "work": work}


def test_installed_wheel_builds_every_zoo_model(wheel_env):
    script = textwrap.dedent(f"""
        import sys
        import uadlib
        from uadlib.models.zoo import zoo_names
        assert uadlib.__file__.startswith({str(wheel_env["python"].parents[1])!r}), uadlib.__file__
        assert not any(p.startswith({str(REPO)!r}) for p in sys.path if p), sys.path
        names = zoo_names()
        for name in names:
            uadlib.build_model(name, nc=2)
        print("built", len(names))
    """)
    out = _run([str(wheel_env["python"]), "-c", script], cwd=wheel_env["work"], env=wheel_env["env"])
    assert f"built {len(_zoo_names_here())}" in out


def _zoo_names_here() -> list[str]:
    from uadlib.models.zoo import zoo_names

    return zoo_names()


def test_installed_wheel_runs_uad_info_and_a_one_epoch_training(wheel_env):
    bin_, env, work = wheel_env["bin"], wheel_env["env"], wheel_env["work"]
    out = _run([str(bin_ / "uad-info"), "uad-yolov8-v4.yaml", "--nc", "1"], cwd=work, env=env)
    assert "681,185" in out  # the V4 count at nc=1, as the zoo's golden table pins it
    _run(
        [str(bin_ / "uad-synth"), "uad", str(work / "tiny"), "--n-train", "4", "--n-val", "2", "--imgsz", "64"],
        cwd=work,
        env=env,
    )
    # a shipped ablation recipe resolves by name from the installed package too
    ablate = [str(bin_ / "uad-ablate"), "paper000-table3.yaml", "--emit", "slurm", "--project", str(work / "ab")]
    out = _run(ablate, work, env)
    assert (work / "ab" / "paper000-table3" / "slurm.sh").is_file(), out
    # the shipped recipe resolves by name (no recipes/ folder here), and so do the shipped weights it
    # starts from; the overrides keep the run tiny
    out = _run(
        [
            str(bin_ / "uad-train"),
            "quickstart.yaml",
            f"data={work / 'tiny' / 'data.yaml'}",
            "epochs=1",
            "imgsz=64",
            "batch=2",
            "nbs=2",
            "workers=0",
            "name=wheel",
            "plots=false",
        ],
        cwd=work,
        env=env,
    )
    args = (work / "runs" / "train" / "wheel" / "args.yaml").read_text()
    assert "weights: uad-yolov8-flight.pt" in args  # taken from the shipped quickstart recipe
    loaded = next(line for line in out.splitlines() if "tensors loaded from" in line)
    assert "site-packages" in loaded and loaded.rstrip().endswith("uad-yolov8-flight.pt")
    assert (work / "runs" / "train" / "wheel" / "weights" / "last.pt").is_file()


def test_installed_wheel_resolves_shipped_dataset_configs(wheel_env):
    script = (
        "from uadlib.engine.data_setup import locate_data\n"
        "print(locate_data('synth-uad.yaml').read_text().count('names'))"
    )
    out = _run([str(wheel_env["python"]), "-c", script], cwd=wheel_env["work"], env=wheel_env["env"])
    assert out.strip() == "1"
