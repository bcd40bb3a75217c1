"""The torch backend (a .pt checkpoint) and its ONNX export predict the same boxes through one interface."""

from __future__ import annotations

import numpy as np
import pytest

from uadlib.models.predictor import TorchDetector
from uadlib.runtime import Detector, ImageResult, RuntimeInputError

IMGSZ = 160  # the test models' input size (conftest)
NAMES = ["pole", "tree", "car"]  # their classes


@pytest.mark.parametrize("which", ["det", "obb"])
def test_checkpoint_and_its_export_predict_the_same(request, images, which, match):
    pt, onnx_file = request.getfixturevalue(f"{which}_pt"), request.getfixturevalue(f"{which}_onnx")
    torch_det, onnx_det = TorchDetector(pt, conf=0.3), Detector(onnx_file, conf=0.3)
    assert torch_det.imgsz == onnx_det.imgsz == (IMGSZ, IMGSZ)  # from the checkpoint's training size
    assert torch_det.names == onnx_det.names == NAMES and torch_det.task == onnx_det.task
    total = 0
    for got, want in zip(torch_det(images), onnx_det(images)):
        assert isinstance(got, ImageResult) and {type(d) for d in got} == {type(d) for d in want}
        match(got.data, want.data, atol=0.05, rtol=2e-4)  # the export's float rounding, in pixels
        total += len(got)
    assert total > 10


def test_model_instances_and_single_images(det_model, images):
    det = TorchDetector(det_model, imgsz=IMGSZ)
    one = det(images[0])
    assert isinstance(one, ImageResult) and len(one) > 0 and one.timing.inference > 0
    np.testing.assert_array_equal(det([images[0]])[0].data, one.data)
    assert det.warmup() is det


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(device="bogus"), "device 'bogus' is not usable"),
        (dict(names=["a"]), "names lists 1 classes; the model has 3"),
        (dict(half=True), "half precision needs a CUDA device"),
    ],
)
def test_bad_settings(det_pt, kwargs, match):
    with pytest.raises(RuntimeInputError, match=match):
        TorchDetector(det_pt, **kwargs)


def test_bad_checkpoints(tmp_path):
    (tmp_path / "notes.pt").write_text("not a checkpoint")
    with pytest.raises(RuntimeInputError, match="checkpoint not found"):
        TorchDetector(tmp_path / "missing.pt")
    with pytest.raises(RuntimeInputError, match="notes.pt: not a readable uadlib checkpoint"):
        TorchDetector(tmp_path / "notes.pt")


@pytest.mark.gpu
def test_cuda_matches_cpu(det_pt, images, match):
    import torch

    tf32 = torch.backends.cudnn.allow_tf32
    torch.backends.cudnn.allow_tf32 = False  # float32 convolutions, comparable with the CPU's
    try:
        cpu, gpu = TorchDetector(det_pt, conf=0.3), TorchDetector(det_pt, conf=0.3, device="cuda")
        for a, b in zip(cpu(images), gpu(images)):
            match(b.data, a.data, atol=0.05, rtol=2e-4)
    finally:
        torch.backends.cudnn.allow_tf32 = tf32


def test_imgsz_off_the_stride_is_rounded_up_with_a_warning(det_pt):
    with pytest.warns(UserWarning, match="imgsz 100 is not a multiple of the model's largest stride 32; using 128"):
        det = TorchDetector(det_pt, imgsz=100)
    assert det.imgsz == (128, 128)
