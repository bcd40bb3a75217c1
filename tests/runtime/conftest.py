"""Small exported detectors shared by the runtime tests (built and exported once per session).

The zoo models are randomly initialised, so their BatchNorm statistics are first set from one
batch of synthetic scenes like the test images (otherwise the activations vanish through the depth
and every score is 0.5) and their class and box logits are tempered so that scores spread over
(0, 1) without saturating: that gives dozens of overlapping candidates per image, which is what
NMS comparisons need, and no ties at 1.0 that float rounding could reorder. Model building and
export run on one torch thread (the session fixtures run before the per-test thread fixture).
"""

from __future__ import annotations

from contextlib import contextmanager

import cv2
import numpy as np
import pytest
import torch
from torch import nn

from uadlib import build_model
from uadlib.export import detector_metadata, export_onnx
from uadlib.models import save_checkpoint

IMGSZ = 160
NAMES = ["pole", "tree", "car"]


@contextmanager
def _torch_threads(n: int = 1):
    old = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)


def _calibrated(cfg: str, seed: int = 0, temper: float = 0.15) -> nn.Module:
    with _torch_threads():
        return _calibrate(cfg, seed, temper)


def _calibrate(cfg: str, seed: int, temper: float) -> nn.Module:
    torch.manual_seed(seed)
    model = build_model(cfg, nc=len(NAMES))
    model.names = list(NAMES)
    for m in model.modules():
        if isinstance(m, nn.BatchNorm2d):
            m.momentum = 1.0
    model.train()
    calib = np.stack([scene(IMGSZ, IMGSZ, 100 + seed + i) for i in range(4)])[..., ::-1].transpose(0, 3, 1, 2)
    with torch.no_grad():
        model(torch.from_numpy(np.ascontiguousarray(calib)).float() / 255)
        head = model.head
        if hasattr(head, "cv3"):
            for branch in head.cv3:  # class logits
                branch[-1].weight.mul_(temper)
                branch[-1].bias.mul_(temper)
            for branch in head.cv2:  # DFL logits: softer, so float rounding moves the boxes less
                branch[-1].weight.mul_(0.3)
                branch[-1].bias.mul_(0.3)
        else:  # the anchor head: one conv per level, (na, 5 + nc) outputs; objectness and classes
            for conv in head.m:  # priors of objectness ~0.7 and class ~0.4: products spread around 0.3
                conv.weight.view(head.na, head.no, -1)[:, 4:].mul_(2 * temper)
                conv.bias.view(head.na, head.no)[:, 4] = 1.0
                conv.bias.view(head.na, head.no)[:, 5:] = -0.5
    return model.eval()


def _export(model, path, imgsz=IMGSZ, dynamic_batch=True, batch=1):
    h, w = (imgsz, imgsz) if isinstance(imgsz, int) else imgsz
    meta = detector_metadata(model, (h, w))
    with _torch_threads():
        return export_onnx(model, torch.zeros(batch, 3, h, w), path, dynamic_batch=dynamic_batch, metadata=meta)


@pytest.fixture(scope="session")
def det_model():
    return _calibrated("yolov8n.yaml")


@pytest.fixture(scope="session")
def obb_model():
    return _calibrated("yolov8n-obb.yaml")


@pytest.fixture(scope="session")
def v5_model():
    return _calibrated("yolov5n.yaml")


@pytest.fixture(scope="session")
def models_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("runtime_models")


@pytest.fixture(scope="session")
def det_onnx(det_model, models_dir):
    """yolov8n, 3 classes, 160 px, dynamic batch."""
    return _export(det_model, models_dir / "det.onnx")


@pytest.fixture(scope="session")
def det_onnx_b1(det_model, models_dir):
    """The same detector exported with a fixed batch of one."""
    return _export(det_model, models_dir / "det_b1.onnx", dynamic_batch=False)


@pytest.fixture(scope="session")
def det_onnx_rect(det_model, models_dir):
    """The same detector exported for a 160 x 224 (h x w) input."""
    return _export(det_model, models_dir / "det_rect.onnx", imgsz=(160, 224))


@pytest.fixture(scope="session")
def det_onnx_nometa(det_onnx, models_dir):
    """The same detector without uadlib metadata (as a foreign tool would write it)."""
    import onnx

    proto = onnx.load(str(det_onnx))
    del proto.metadata_props[:]
    path = models_dir / "det_nometa.onnx"
    onnx.save(proto, str(path))
    return path


@pytest.fixture(scope="session")
def det_pt(det_model, models_dir):
    """The detector as a uadlib checkpoint trained (so it says) at 160 px."""
    return save_checkpoint(models_dir / "det.pt", det_model, train_args={"imgsz": IMGSZ})


@pytest.fixture(scope="session")
def obb_onnx(obb_model, models_dir):
    return _export(obb_model, models_dir / "obb.onnx")


@pytest.fixture(scope="session")
def obb_pt(obb_model, models_dir):
    return save_checkpoint(models_dir / "obb.pt", obb_model, train_args={"imgsz": IMGSZ})


@pytest.fixture(scope="session")
def v5_onnx(v5_model, models_dir):
    return _export(v5_model, models_dir / "v5.onnx")


def scene(h: int, w: int, seed: int = 0) -> np.ndarray:
    """A BGR uint8 test image: a colour gradient with a few filled rectangles, discs and rotated bars."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.stack(((xx * 255 // max(w - 1, 1)), (yy * 255 // max(h - 1, 1)), np.full_like(xx, 90)), -1)
    img = img.astype(np.uint8)
    for _ in range(6):
        c = tuple(int(v) for v in rng.integers(0, 256, 3))
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        s = int(rng.integers(8, max(9, min(h, w) // 3)))
        kind = rng.integers(3)
        if kind == 0:
            cv2.rectangle(img, (x, y), (x + s, y + s // 2), c, -1)
        elif kind == 1:
            cv2.circle(img, (x, y), s // 2, c, -1)
        else:
            box = cv2.boxPoints(((x, y), (s, s / 4), float(rng.uniform(0, 180))))
            cv2.fillPoly(img, [np.round(box).astype(np.int32)], c)
    return img


@pytest.fixture(scope="session")
def images():
    """Test images of several sizes and aspect ratios (larger, smaller and equal to 160 px)."""
    return [scene(200, 300, 0), scene(240, 180, 1), scene(160, 160, 2), scene(90, 130, 3)]


def assert_match(got: np.ndarray, want: np.ndarray, atol: float, rtol: float = 0.0, conf_atol: float = 1e-4) -> None:
    """Two detection arrays (boxes..., conf, cls) hold the same detections in any order.

    Box values must agree within ``atol + rtol * |value|``.
    """
    assert got.shape == want.shape, (got.shape, want.shape)
    used = np.zeros(len(want), bool)
    for row in got:
        dist = (np.abs(want[:, :-2] - row[:-2]) - rtol * np.abs(want[:, :-2])).max(1)
        dist[used | (want[:, -1] != row[-1]) | (np.abs(want[:, -2] - row[-2]) > conf_atol)] = np.inf
        j = int(np.argmin(dist))
        assert dist[j] <= atol, f"no partner for {row} (closest differs by {dist[j]:.3g})"
        used[j] = True


@pytest.fixture(scope="session")
def make_scene():
    """:func:`scene` as a fixture, for tests that draw their own images."""
    return scene


@pytest.fixture(scope="session")
def match():
    """:func:`assert_match` as a fixture."""
    return assert_match


@pytest.fixture(scope="session")
def exporter():
    """``export(model, path, imgsz=160, dynamic_batch=True, batch=1)`` -> the ONNX file, with uadlib metadata."""
    return _export


@pytest.fixture(scope="session")
def calibrate():
    """``calibrate(cfg)`` -> a zoo model with calibrated BatchNorm and tempered logits (see the module)."""
    return _calibrated
