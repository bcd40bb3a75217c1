"""int8 (static QDQ) and its pieces: calibration images, node selection, the quantized file's sanity."""

from __future__ import annotations

import copy
import warnings

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch

from uadlib.export import export_detector_report, read_metadata
from uadlib.export.quantize import (
    ImageReader,
    calibration_images,
    nodes_to_keep_float,
    scope_names,
    unshare_initializers,
)
from uadlib.export.verify import correlations


def test_calibration_images_are_letterboxed_rgb(calib_yaml):
    imgs = calibration_images(calib_yaml, (64, 96), 4)
    assert imgs.shape == (4, 3, 64, 96) and imgs.dtype == np.float32
    assert 0.0 <= imgs.min() and imgs.max() <= 1.0
    # 120x160 sources letterboxed into 64x96: 64x85 content between grey (114) bars of 5 and 6 px
    assert np.allclose(imgs[..., :5], 114 / 255) and np.allclose(imgs[..., -6:], 114 / 255)
    assert not np.allclose(imgs[..., 5:11], 114 / 255)
    assert len(calibration_images(calib_yaml, (64, 96), 100)) == 6  # capped at the split's size


def test_image_reader_batches_and_rewinds():
    reader = ImageReader("images", np.zeros((5, 3, 8, 8), np.float32), batch=2)
    got = []
    while (item := reader.get_next()) is not None:
        got.append(item["images"].shape[0])
    assert got == [2, 2]
    reader.rewind()
    assert reader.get_next()["images"].shape == (2, 3, 8, 8)


def test_scopes_follow_the_exporter_naming(models, exported, rect):
    model = models("v4")
    fused = copy.deepcopy(model).eval().fuse()
    scopes = scope_names(fused, torch.rand(1, 3, *rect))
    names = {n.name for n in onnx.load(str(exported("v4").path)).graph.node}
    assert scopes["model.1.m.0.cv2.conv"] == "/model.1/m.0/cv2/conv"
    assert f"{scopes['model.1.m.0.cv2.conv']}/DeformConv" in names


@pytest.mark.parametrize("name", ["v4", "dyhead", "detect"])
def test_deformable_convs_and_the_decode_stay_float(name, models, exported, rect, tmp_path):
    model = copy.deepcopy(models(name)).eval().fuse()
    plain = tmp_path / "plain.onnx"
    unshare_initializers(exported(name).path, plain)
    graph = onnx.load(str(plain)).graph
    inits = {t.name for t in graph.initializer}
    assert not [n for n in graph.node if n.op_type == "Identity" and n.input[0] in inits]
    keep = set(nodes_to_keep_float(plain, model, torch.rand(1, 3, *rect)))
    by_name = {n.name: n for n in graph.node}
    for n in graph.node:
        if n.op_type in ("DeformConv", "GridSample"):
            assert n.name in keep
        if "conv_offset" in n.name or "/offset" in n.name:
            assert n.name in keep
        if "/dfl/" in n.name:
            assert n.name in keep
    scopes = scope_names(model, torch.rand(1, 3, *rect))
    stem = [k for k in by_name if k.startswith(scopes["model.0"] + "/")]  # the first layer stays float
    assert stem and set(stem) <= keep
    if name == "detect":  # and only the first: the next conv is quantized
        assert not any(k.startswith(scopes["model.1"] + "/") for k in keep)
    # the head's own nodes (decode) are kept; its branch convs are not
    head = scopes[f"model.{len(model.model) - 1}"]
    own = [k for k in by_name if k.startswith(head + "/") and "/" not in k[len(head) + 1 :]]
    assert own and set(own) <= keep
    assert not any(k.startswith(head + "/cv3") for k in keep)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["detect", "v4"])
def test_int8_file_is_quantized_and_correlates_with_fp32(name, models, exported, calib_yaml, rect, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        report = export_detector_report(
            models(name), tmp_path / "int8.onnx", imgsz=rect, int8=True, calib=calib_yaml, calib_images=6
        )
    meta = read_metadata(report.path)
    assert meta["precision"] == "int8" and meta["verification"]["calibration"]["images"] == 6
    proto = onnx.load(str(report.path))
    ops = [n.op_type for n in proto.graph.node]
    assert ops.count("QuantizeLinear") > 10 and ops.count("DequantizeLinear") > 10
    assert {n.domain for n in proto.graph.node} <= {"", "ai.onnx"}
    producers = {o: n for n in proto.graph.node for o in n.output}
    for n in proto.graph.node:
        if n.op_type == "DeformConv":  # offsets and mask (inputs 2 and 4) come straight from float nodes
            assert producers[n.input[2]].op_type != "DequantizeLinear"
            assert producers[n.input[4]].op_type != "DequantizeLinear"
    # the deformable blocks (their offset predictors included) keep float weights
    assert report.size_mb < (0.5 if name == "detect" else 0.8) * exported(name).size_mb
    # an independent look on new synthetic images: int8 scores and boxes follow fp32
    images = calibration_images(calib_yaml, rect, 6)[::-1].copy()
    sess = ort.InferenceSession(str(report.path), providers=["CPUExecutionProvider"])
    got = np.concatenate([sess.run(None, {"images": images[i : i + 1]})[0] for i in range(len(images))])
    fused = copy.deepcopy(models(name)).eval().fuse()
    with torch.no_grad():
        want = fused(torch.from_numpy(images)).numpy()
    corr = correlations(got, want, models(name).nc)
    assert min(corr.values()) > 0.9, corr
