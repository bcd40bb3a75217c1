"""Detector (onnxruntime + numpy) gives the boxes of the torch model + uadlib.ops NMS + validation's inverse."""

from __future__ import annotations

import dataclasses
import importlib

import numpy as np
import onnx
import pytest
import torch

from uadlib.core.boxes import xywhr2corners
from uadlib.engine.validator import _unletterbox
from uadlib.ops import non_max_suppression, non_max_suppression_obb
from uadlib.runtime import Detection, Detector, ImageResult, OrientedDetection, RuntimeInputError
from uadlib.runtime.preprocess import letterbox_to

# the module itself: the package binds the name "letterbox" to the function
augment = importlib.import_module("uadlib.data.augment.letterbox")

IMGSZ = 160  # the test models' input size (conftest)
NAMES = ["pole", "tree", "car"]  # their classes


def torch_reference(model, img, size=IMGSZ, conf=0.25, iou=0.7, rect=None, forward=None, **kw) -> np.ndarray:
    """The training side's pipeline, step by step: dataset letterbox, model, ops NMS, validator inverse, clip.

    ``forward`` replaces the model's forward pass (e.g. by the ONNX file's, in onnxruntime).
    """
    if rect is None:
        resized, _ = augment.resize_long_side(img, size, augment=False)
        boxed, (gh, gw), (left, top) = augment.letterbox(resized, (size, size), scaleup=False)
        ratio_pad = ((gh * resized.shape[0] / img.shape[0], gw * resized.shape[1] / img.shape[1]), (left, top))
    else:
        boxed, lb = letterbox_to(img, rect)
        ratio_pad = (lb.gain, lb.pad)
    x = torch.from_numpy(np.ascontiguousarray(boxed[..., ::-1].transpose(2, 0, 1))).float()[None] / 255
    with torch.no_grad():
        out = model(x) if forward is None else torch.from_numpy(forward(x.numpy()))
    obb = model.task == "obb"
    det = (non_max_suppression_obb if obb else non_max_suppression)(out, conf, iou, **kw)[0]
    width = 5 if obb else 4
    boxes = _unletterbox(det[:, :width], ratio_pad, obb)
    if not obb:
        h, w = img.shape[:2]
        boxes[:, [0, 2]] = boxes[:, [0, 2]].clamp(0, w)
        boxes[:, [1, 3]] = boxes[:, [1, 3]].clamp(0, h)
    return torch.cat((boxes, det[:, width:]), 1).numpy()


def assert_same_detections(got: np.ndarray, want: np.ndarray, atol: float = 1e-3):
    assert got.shape == want.shape, (got.shape, want.shape)
    width = got.shape[1] - 2
    np.testing.assert_allclose(got[:, :width], want[:, :width], rtol=0, atol=atol)  # pixels
    np.testing.assert_allclose(got[:, -2], want[:, -2], rtol=0, atol=1e-5)  # conf
    np.testing.assert_array_equal(got[:, -1], want[:, -1])  # class


def _torch_forward(model):
    def infer(x: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return model(torch.from_numpy(x)).numpy()

    return infer


def _onnx_forward(det: Detector):
    return lambda x: det.session.run(None, {det.input_name: x})[0]


@pytest.mark.parametrize("which", ["det", "obb", "v5"])
def test_pipeline_matches_torch(request, images, which):
    """Detector's own steps around the forward pass (letterbox, decode, NMS, inverse) against the
    training side's, with the forward pass the torch model's: the same boxes to 1e-3 px."""
    model = request.getfixturevalue(f"{which}_model")
    det = Detector(request.getfixturevalue(f"{which}_onnx"))
    det._infer = _torch_forward(model)
    for img in images:
        want = torch_reference(model, img)
        assert len(want) > 2  # the comparison is about real NMS work
        assert_same_detections(det(img).data, want, atol=1e-3)


@pytest.mark.parametrize("which", ["det", "obb", "v5"])
def test_detector_matches_torch_postprocess_of_the_onnx_output(request, images, which):
    """The whole run in onnxruntime against the torch side's steps on the same ONNX output.

    (Against the torch model's own output the boxes differ by the export's float rounding, a few
    1e-3 px for these random models, and a near-tie of two scores can then keep the other box of an
    overlapping pair; :func:`test_onnx_output_is_the_torch_models` bounds that rounding.)
    """
    model = request.getfixturevalue(f"{which}_model")
    det = Detector(request.getfixturevalue(f"{which}_onnx"))
    for img in images:
        want = torch_reference(model, img, forward=_onnx_forward(det))
        assert len(want) > 2
        assert_same_detections(det(img).data, want, atol=1e-3)


@pytest.mark.parametrize("which", ["det", "obb", "v5"])
def test_onnx_output_is_the_torch_models(request, images, which):
    model = request.getfixturevalue(f"{which}_model")
    det = Detector(request.getfixturevalue(f"{which}_onnx"))
    for img in images:
        boxed, _ = letterbox_to(img, det.imgsz)
        x = boxed[None, ..., ::-1].transpose(0, 3, 1, 2).astype(np.float32) / 255
        with torch.no_grad():
            want = model(torch.from_numpy(x)).numpy()
        got = _onnx_forward(det)(x)
        np.testing.assert_allclose(got[:, :4], want[:, :4], rtol=2e-4, atol=0.05)  # input pixels
        nc = len(NAMES)
        np.testing.assert_allclose(got[:, 4 : 4 + nc], want[:, 4 : 4 + nc], rtol=0, atol=1e-4)  # scores
        np.testing.assert_allclose(got[:, 4 + nc :], want[:, 4 + nc :], rtol=0, atol=1e-3)  # the OBB angle


def test_detector_matches_torch_with_options(det_model, det_onnx, images):
    options = dict(conf=0.1, iou=0.45, multi_label=True, agnostic=True, max_det=20, classes=[0, 2])
    det = Detector(det_onnx, **options)
    kw = dict(conf=0.1, iou=0.45, multi_label=True, agnostic=True, max_det=20, classes=[0, 2])
    det._infer = _torch_forward(det_model)
    for img in images[:2]:
        assert_same_detections(det(img).data, torch_reference(det_model, img, **kw))


def test_rectangular_model_matches_torch(det_model, det_onnx_rect, images):
    det = Detector(det_onnx_rect)
    assert det.imgsz == (160, 224)
    for img in images:
        want = torch_reference(det_model, img, rect=(160, 224), forward=_onnx_forward(det))
        assert_same_detections(det(img).data, want)


@pytest.mark.slow
def test_uad_yolov8_v4_matches_torch(models_dir, images, calibrate, exporter):
    model = calibrate("uad-yolov8-v4.yaml")
    det = Detector(exporter(model, models_dir / "v4.onnx"))
    for img in images:
        assert_same_detections(det(img).data, torch_reference(model, img, forward=_onnx_forward(det)))
    det._infer = _torch_forward(model)
    for img in images:
        assert_same_detections(det(img).data, torch_reference(model, img))


def test_results_are_typed_lists_with_array_views(det_onnx, obb_onnx, images):
    res = Detector(det_onnx)(images[0])
    assert isinstance(res, ImageResult) and isinstance(res, list) and len(res) > 0
    d = res[0]
    assert isinstance(d, Detection) and d.name == NAMES[d.cls] and isinstance(d.conf, float)
    assert res.xyxy.shape == (len(res), 4) and res.conf.shape == (len(res),) and res.cls.dtype == np.int64
    np.testing.assert_array_equal(res.xyxy[0], d.xyxy)
    assert res.orig_shape == (200, 300) and res.polygons.shape == (len(res), 4, 2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.conf = 1.0
    with pytest.raises(ValueError):
        d.xyxy[0] = 5  # read-only
    assert d == Detection(d.xyxy.copy(), d.conf, d.cls, d.name)
    ores = Detector(obb_onnx)(images[0])
    o = ores[0]
    assert isinstance(o, OrientedDetection) and o.polygon.shape == (4, 2)
    np.testing.assert_allclose(ores.polygons, xywhr2corners(ores.xywhr), atol=1e-4)
    np.testing.assert_allclose(ores.xyxy[0], [*o.polygon.min(0), *o.polygon.max(0)])


def test_lists_and_batches(det_onnx, det_onnx_b1, images):
    dyn, one = Detector(det_onnx, batch=3), Detector(det_onnx_b1)
    assert dyn.fixed_batch is None and one.fixed_batch == 1
    singles = [dyn(img) for img in images]
    for results in (dyn(images), one(images), dyn(np.stack([images[2]] * 2))):
        assert isinstance(results, list) and all(isinstance(r, ImageResult) for r in results)
    for got, want in zip(dyn(images), singles):
        assert_same_detections(got.data, want.data, atol=1e-4)
    for got, want in zip(one(images), singles):
        assert_same_detections(got.data, want.data, atol=1e-4)
    assert dyn([]) == []


def test_fixed_batch_two_pads_the_last_chunk(det_model, det_onnx, models_dir, images, exporter):
    path = exporter(det_model, models_dir / "det_b2.onnx", dynamic_batch=False, batch=2)
    det = Detector(path)
    assert det.fixed_batch == 2
    results = det(images[:3])
    assert len(results) == 3
    for got, want in zip(results, Detector(det_onnx)(images[:3])):
        assert_same_detections(got.data, want.data, atol=1e-4)


def test_warmup_timings_and_threads(det_onnx, images):
    det = Detector(det_onnx, threads=1)
    assert det.session.get_session_options().intra_op_num_threads == 1
    assert det.warmup(2) is det
    res = det(images[:2])
    t = res[0].timing
    assert t.preprocess > 0 and t.inference > 0 and t.postprocess > 0 and t.total > t.inference
    assert det.timing().inference > 0 and det.stats.images == 2
    det.reset_timing()
    assert det.stats.images == 0


def test_spinning_is_onnxruntimes_by_default_and_can_be_turned_off(det_onnx, images):
    key = "session.intra_op.allow_spinning"
    spinning, still = Detector(det_onnx, threads=1), Detector(det_onnx, threads=1, spinning=False)
    with pytest.raises(RuntimeError):  # no entry: onnxruntime's default, workers spin
        spinning.session.get_session_options().get_session_config_entry(key)
    assert still.session.get_session_options().get_session_config_entry(key) == "0"
    # The switch changes when the workers sleep, never what they compute.
    for a, b in zip(spinning(images[:2]), still(images[:2])):
        np.testing.assert_array_equal(a.data, b.data)


def test_other_image_kinds_are_converted(det_onnx, images):
    det = Detector(det_onnx)
    img = images[0]
    want = det(img).data
    np.testing.assert_array_equal(det(np.dstack((img, np.full(img.shape[:2], 255, np.uint8)))).data, want)  # BGRA
    np.testing.assert_array_equal(det(img.astype(np.uint16) * 257).data, want)  # 16-bit
    gray = img[..., 1]
    np.testing.assert_array_equal(det(gray).data, det(np.dstack([gray] * 3)).data)


def test_file_without_metadata_needs_names(det_onnx, det_onnx_nometa, images):
    with pytest.raises(RuntimeInputError, match="no uadlib metadata.*names="):
        Detector(det_onnx_nometa)
    foreign = Detector(det_onnx_nometa, names={0: "a", 1: "b", 2: "c"}, imgsz=IMGSZ)
    assert foreign.names == ["a", "b", "c"] and foreign.task == "detect"
    np.testing.assert_array_equal(foreign(images[0]).data, Detector(det_onnx)(images[0]).data)
    wrong = Detector(det_onnx_nometa, names=["a", "b"])  # its output shape is symbolic: checked on the first run
    with pytest.raises(RuntimeInputError, match="does not fit task 'detect' with 2 classes"):
        wrong.warmup()


def test_foreign_python_literal_metadata(det_onnx, tmp_path, images):
    """Other tools store names as a Python dict literal; that is read too (literals only)."""
    proto = onnx.load(str(det_onnx))
    del proto.metadata_props[:]
    for k, v in (("names", "{0: 'x', 1: 'y', 2: 'z'}"), ("imgsz", "[160, 160]"), ("task", "detect")):
        entry = proto.metadata_props.add()
        entry.key, entry.value = k, v
    onnx.save(proto, str(tmp_path / "foreign.onnx"))
    det = Detector(tmp_path / "foreign.onnx")
    assert det.names == ["x", "y", "z"] and det.task == "detect"


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(imgsz=320), r"exported for 160x160 input \(height x width, fixed\), imgsz=320 given; pass imgsz=160 "),
        (dict(task="obb"), "is a 'detect' model; task='obb' given"),
        (dict(conf=1.5), "conf must be a number in"),
        (dict(iou="high"), "iou must be a number in"),
        (dict(max_det=0), "max_det must be a positive integer"),
        (dict(threads=0), "threads must be a positive integer"),
        (dict(classes=[5]), r"classes \[5\] out of range"),
        (dict(rotated_iou="gauss"), "rotated_iou must be one of"),
        (dict(providers=["NoSuchExecutionProvider"]), "not available"),
        (dict(names=[]), "names must be a non-empty list"),
        (dict(names={1: "a", 2: "b"}), "class ids of names must be 0"),
    ],
)
def test_bad_settings_raise_one_clear_line(det_onnx, kwargs, match):
    with pytest.raises(RuntimeInputError, match=match) as info:
        Detector(det_onnx, **kwargs)
    assert "\n" not in str(info.value)


def test_bad_files_raise_one_clear_line(tmp_path):
    (tmp_path / "notes.onnx").write_text("this is not a model")
    for path, match in (
        (tmp_path / "missing.onnx", "no such model file"),
        (tmp_path, "not a file"),
        (tmp_path / "notes.onnx", "not an ONNX model onnxruntime can load"),
    ):
        with pytest.raises(RuntimeInputError, match=match) as info:
            Detector(path)
        assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_bad_calls_raise_one_clear_line(det_onnx):
    det = Detector(det_onnx)
    for bad, match in (
        (None, "got NoneType"),
        ("img.jpg", "got str"),
        (np.zeros((0, 5, 3), np.uint8), "empty"),
        (np.zeros((5, 5, 3), np.float32), "float images"),
        ([np.zeros((4, 4, 3), np.uint8), 3], "image 1: expected"),
    ):
        with pytest.raises(RuntimeInputError, match=match):
            det(bad)
