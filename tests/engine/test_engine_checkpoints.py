"""Checkpoint files: atomic copies keep the source's mode; one unwrapping rule for pretrained weights and imports."""

from __future__ import annotations

import os
import stat

import pytest
import torch

from uadlib.core.files import temp_name_pattern
from uadlib.engine import load_pretrained
from uadlib.engine.checkpoints import atomic_copy
from uadlib.models import build_model, import_state_dict
from uadlib.models.checkpoint import atomic_save, read_state_dict, save_checkpoint, unwrap_state_dict


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_atomic_copy_copies_the_bytes_and_keeps_the_source_mode(tmp_path):
    src = tmp_path / "last.pt"
    src.write_bytes(b"weights" * 1000)
    os.chmod(src, 0o640)
    dst = atomic_copy(src, tmp_path / "best.pt")
    assert dst == tmp_path / "best.pt" and dst.read_bytes() == src.read_bytes() and _mode(dst) == 0o640
    os.chmod(src, 0o604)
    src.write_bytes(b"newer")
    atomic_copy(src, dst)  # over an existing file
    assert dst.read_bytes() == b"newer" and _mode(dst) == 0o604
    assert list(tmp_path.glob(temp_name_pattern(dst))) == []


def test_a_failed_atomic_copy_keeps_the_old_destination(tmp_path):
    dst = tmp_path / "best.pt"
    dst.write_bytes(b"old")
    with pytest.raises(FileNotFoundError):
        atomic_copy(tmp_path / "missing.pt", dst)
    assert dst.read_bytes() == b"old" and list(tmp_path.glob(temp_name_pattern(dst))) == []


def test_atomic_save_round_trips_with_plain_file_permissions(tmp_path):
    path = atomic_save({"x": torch.arange(3)}, tmp_path / "sub" / "s.pt")
    assert torch.equal(torch.load(path, weights_only=True)["x"], torch.arange(3))
    umask = os.umask(0)
    os.umask(umask)
    assert _mode(path) == 0o666 & ~umask


@pytest.mark.parametrize(
    "wrap",
    [
        lambda s: s,
        lambda s: {"model": s},
        lambda s: {"state_dict": {f"module.{k}": v for k, v in s.items()}, "epoch": 3},
        lambda s: {"ema": {f"_orig_mod.{k}": v for k, v in s.items()}},
    ],
)
def test_pretrained_loading_and_import_unwrap_alike(tmp_path, tiny_model, wrap):
    torch.manual_seed(0)
    src = build_model(tiny_model(), nc=2)
    state = src.state_dict()
    assert unwrap_state_dict(wrap(state)).keys() == state.keys()
    path = tmp_path / "foreign.pt"
    torch.save(wrap(state), path)
    assert read_state_dict(path).keys() == state.keys()
    a, b = build_model(tiny_model(), nc=2), build_model(tiny_model(), nc=2)
    assert load_pretrained(a, path, verbose=False) == len(state)
    import_state_dict(b, wrap(state))
    for k, v in state.items():
        assert torch.equal(a.state_dict()[k], v) and torch.equal(b.state_dict()[k], v)


def test_read_state_dict_takes_a_uadlib_checkpoints_weights_and_refuses_other_objects(tmp_path, tiny_model):
    model = build_model(tiny_model(), nc=1)
    ckpt = save_checkpoint(tmp_path / "c.pt", model, epoch=0)
    assert read_state_dict(ckpt).keys() == model.state_dict().keys()
    torch.save(torch.zeros(3), tmp_path / "tensor.pt")
    with pytest.raises(ValueError, match="not a state dict"):
        read_state_dict(tmp_path / "tensor.pt")


def test_a_release_checkpoint_is_fp16_weights_only_and_loads_back(tmp_path, tiny_model):
    from uadlib.models.checkpoint import load_model, read_checkpoint, release_checkpoint, save_checkpoint

    torch.manual_seed(0)
    model = build_model(tiny_model(), nc=2)
    full = save_checkpoint(
        tmp_path / "best.pt", model, epoch=4, metrics={"map50": 0.5}, train_state={"optimizer": {"x": torch.ones(9)}}
    )
    out = release_checkpoint(full, tmp_path / "release.pt")
    ckpt = read_checkpoint(out)
    assert "train_state" not in ckpt and ckpt["metrics"] == {"map50": 0.5} and ckpt["epoch"] == 4
    assert all(v.dtype == torch.float16 for v in ckpt["model"].values() if v.is_floating_point())
    back = load_model(out)
    for k, v in model.state_dict().items():
        got = back.state_dict()[k]
        assert got.dtype == v.dtype  # cast back to the model's dtype
        assert torch.allclose(got.float(), v.float(), rtol=1e-3, atol=1e-3)


def test_shipped_weights_resolve_by_bare_name(tmp_path, monkeypatch):
    from uadlib.core.resources import shipped_names, shipped_path

    monkeypatch.chdir(tmp_path)
    names = shipped_names("weights")
    assert "uad-yolov8-flight.pt" in names
    path = shipped_path("weights", "uad-yolov8-flight.pt")
    assert path is not None and path.is_file() and shipped_path("weights", "uad-yolov8-flight") == path
    assert shipped_path("weights", "nope.pt") is None
    assert shipped_path("weights", "sub/uad-yolov8-flight.pt") is None  # a path is a path, never a name
    (tmp_path / "uad-yolov8-flight.pt").write_bytes(b"local")
    assert shipped_path("weights", "uad-yolov8-flight.pt") is None  # a local file wins


def test_pretrained_weights_that_do_not_exist_name_the_shipped_ones(tmp_path, tiny_model):
    from uadlib.engine.config import TrainConfigError

    expect = r"checkpoint not found: .*nope\.pt \(shipped weights: .*uad-yolov8-flight"
    with pytest.raises(TrainConfigError, match=expect):
        load_pretrained(build_model(tiny_model(), nc=2), tmp_path / "nope.pt", verbose=False)
