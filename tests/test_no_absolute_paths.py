"""No shipped file names a file of the machine it was made on: weights/, configs/, recipes/ (every string
of a checkpoint, read with the library's reader, recursively) and the ONNX metadata of an export of a
shipped checkpoint."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from uadlib.core.provenance import absolute_paths

REPO = Path(__file__).resolve().parents[1]
SHIPPED = ("weights", "configs", "recipes")
# an absolute path inside a longer text: a POSIX folder that belongs to one machine, or a Windows drive
_INSIDE = re.compile(r"(?<![\w.~])(/(?:root|home|tmp|work|Users|mnt|private|var/folders)/|[A-Za-z]:\\)")


def _shipped_files() -> list[Path]:
    return sorted(p for d in SHIPPED for p in (REPO / d).rglob("*") if p.is_file() and "__pycache__" not in p.parts)


def _strings(value) -> list[str]:
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [s for k, v in value.items() for s in _strings(k) + _strings(v)]
    if isinstance(value, (list, tuple)):
        return [s for v in value for s in _strings(v)]
    return []


def leaks(value) -> list[str]:
    """What in ``value`` (plain data) names an absolute path: whole strings, and paths inside texts."""
    found = absolute_paths(value)
    found += [f"(inside a text) {s[:120]}" for s in _strings(value) if _INSIDE.search(s)]
    return found


def test_the_scanner_finds_what_it_looks_for():
    assert leaks({"a": ["ok", {"b": "/root/data.yaml"}]}) == [
        ".a[1].b: /root/data.yaml",
        "(inside a text) /root/data.yaml",
    ]
    assert leaks("trained from C:\\Users\\me\\set.yaml") and leaks("see /home/u/x.yaml")
    assert leaks({"x": ("runs/train", "../data/x.yaml", "stride 1/32", "synth-flight.yaml")}) == []


def test_there_are_shipped_checkpoints():
    assert len([p for p in _shipped_files() if p.suffix == ".pt"]) >= 2


@pytest.mark.parametrize("path", _shipped_files(), ids=lambda p: str(p.relative_to(REPO)))
def test_no_shipped_file_holds_an_absolute_path(path):
    if path.suffix == ".pt":
        from uadlib.models.checkpoint import read_checkpoint

        ckpt = read_checkpoint(path)
        found = leaks({k: v for k, v in ckpt.items() if k != "model"}) + leaks(list(ckpt["model"]))
    else:
        text = path.read_text(encoding="utf-8")
        found = [
            f"line {i + 1}: {line.strip()[:120]}" for i, line in enumerate(text.splitlines()) if _INSIDE.search(line)
        ]
        if path.suffix in (".yaml", ".yml"):
            found += leaks(yaml.safe_load(text))
    assert found == [], f"{path.relative_to(REPO)} holds absolute paths: {found}"


def test_the_export_metadata_of_a_shipped_checkpoint_is_portable():
    """What uad-export embeds from a shipped checkpoint (dataset record and provenance), without the trace."""
    from uadlib.export.detector import _checkpoint_of, _trained_on, export_provenance

    for name in ("uad-yolov8-flight.pt", "uad-yolov8-pursuit.pt"):
        ckpt, run = _checkpoint_of(name)
        trained, prov = _trained_on(ckpt, run), export_provenance(ckpt, run)
        assert trained["yaml"] == trained["data"] == name.replace("uad-yolov8-", "synth-").replace(".pt", ".yaml")
        assert prov["checkpoint"]["dataset"] == trained["yaml"] and leaks([trained, prov]) == []


@pytest.mark.slow
def test_an_exported_shipped_checkpoint_has_portable_metadata(tmp_path):
    from uadlib.export import export_detector
    from uadlib.export.onnx import read_metadata

    meta = read_metadata(export_detector("uad-yolov8-pursuit.pt", tmp_path / "p.onnx", imgsz=64))
    assert meta["dataset"]["data"] == "synth-pursuit.yaml" and meta["provenance"]["checkpoint"]["uadlib"]
    assert leaks(meta) == []
