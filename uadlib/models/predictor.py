"""A uadlib checkpoint (or model) behind the runtime's detector interface, run by torch.

:class:`TorchDetector` is the torch twin of :class:`uadlib.runtime.Detector`: the same call
(``detector(bgr_image) -> ImageResult``), the same letterbox (:mod:`uadlib.core.letterbox`), the
same letterbox inverse and result types; only the forward pass (the model in eval mode) and the
NMS (:mod:`uadlib.ops`) are torch. A checkpoint and its ONNX export therefore predict the same
boxes on the same images (up to the export's float rounding).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from typing import cast

import numpy as np
import torch
from torch import nn

from uadlib.core.letterbox import round_to_stride
from uadlib.models.checkpoint import load_model, read_checkpoint
from uadlib.models.detection import DetectionModel
from uadlib.ops.end2end import postprocessor
from uadlib.ops.nms import non_max_suppression, non_max_suppression_obb

# the one crossing of this module into the deployment side (allow-listed in tests/test_import_rules.py): the
# torch twin shares the runtime's pipeline, result types and error type, so .pt and .onnx predict alike
from uadlib.runtime.base import DetectorBase, positive_int
from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.metadata import normalize_names, parse_imgsz

DEFAULT_IMGSZ = 640


def _load(model, weights: str) -> tuple[DetectionModel, int | None]:
    """A model instance as given, or the checkpoint's model and its training image size."""
    if isinstance(model, nn.Module):
        # a DetectionModel, or a module with its interface (names, nc, task, stride): read duck-typed
        return cast(DetectionModel, model), None
    path = os.fspath(model)
    try:
        ckpt = read_checkpoint(path)
        net = load_model(path, weights=weights)
    except (FileNotFoundError, ValueError, KeyError) as e:  # KeyError: StateDictMismatch, missing weights
        text = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
        raise RuntimeInputError(text if path in text else f"{path}: {text}") from None
    imgsz = (ckpt.get("train_args") or {}).get("imgsz")
    return net, imgsz if isinstance(imgsz, int) else None


def _device(device) -> torch.device:
    try:
        dev = torch.device(device)
        torch.empty(0, device=dev)
    except (RuntimeError, AssertionError, TypeError) as e:
        raise RuntimeInputError(
            f"device {device!r} is not usable here ({type(e).__name__}: {(str(e).splitlines() or [''])[0][:120]})"
        ) from None
    return dev


class TorchDetector(DetectorBase):
    """A detector checkpoint (``.pt``) or model run by torch, with the runtime's call interface.

    Args:
        model: a uadlib checkpoint path or a :class:`~uadlib.models.DetectionModel`.
        conf, iou, classes, agnostic, multi_label, max_det, max_nms, rotated_iou, batch: as for
            :class:`uadlib.runtime.Detector`.
        threads: torch intra-op threads (sets them process-wide; None leaves them).
        device: torch device (``"cpu"``, ``"cuda"``, ``"cuda:1"`` ...).
        names: class names overriding the model's.
        imgsz: square input size, or (h, w); default the checkpoint's training size, else 640.
        half: run in float16 (CUDA only).
        weights: which weights of the checkpoint, ``"model"`` or ``"ema"``.
    """

    def __init__(
        self,
        model,
        conf: float = 0.25,
        iou: float = 0.7,
        threads: int | None = None,
        device: str | torch.device = "cpu",
        names=None,
        imgsz=None,
        classes: Sequence[int] | None = None,
        agnostic: bool = False,
        multi_label: bool = False,
        max_det: int = 300,
        max_nms: int = 30000,
        rotated_iou: str = "probiou",
        batch: int = 8,
        half: bool = False,
        weights: str = "model",
    ):
        super().__init__(conf, iou, classes, agnostic, multi_label, max_det, max_nms, rotated_iou, batch)
        if threads is not None:
            torch.set_num_threads(positive_int(threads, "threads"))
        self.device = _device(device)
        if half and self.device.type != "cuda":
            raise RuntimeInputError(f"half precision needs a CUDA device, got {self.device}")
        net, trained_size = _load(model, weights)
        self.model = net.to(self.device).eval()
        self.half = bool(half)
        if self.half:
            self.model.half()
        self.path = None if isinstance(model, nn.Module) else os.fspath(model)
        self.names = normalize_names(names if names is not None else list(net.names), "names")
        if len(self.names) != net.nc:
            raise RuntimeInputError(f"names lists {len(self.names)} classes; the model has {net.nc}")
        self.task = net.task
        self.stride = [float(s) for s in net.stride]
        size = parse_imgsz(imgsz if imgsz is not None else trained_size or DEFAULT_IMGSZ, "imgsz")
        rounded = [round_to_stride(v, int(max(self.stride))) for v in size]
        for _, note in rounded:
            if note:
                warnings.warn(note, stacklevel=2)
        self.imgsz = (rounded[0][0], rounded[1][0])
        self._check_classes()

    def _infer(self, x: np.ndarray) -> torch.Tensor:
        t = torch.from_numpy(x).to(self.device)
        with torch.inference_mode():
            out = self.model(t.half() if self.half else t)
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)
        return out

    def _suppress(self, raw: torch.Tensor, n: int) -> list[np.ndarray]:
        # an end-to-end (NMS-free) head already gives its top-k rows: no suppression
        nms = postprocessor(self.model, non_max_suppression_obb if self.task == "obb" else non_max_suppression)
        return [d.float().cpu().numpy() for d in nms(raw[:n].float(), **self._nms_kwargs())]

    def __repr__(self) -> str:
        return (
            f"TorchDetector({self.path or type(self.model).__name__!r}, task={self.task!r}, nc={self.nc}, "
            f"imgsz={self.imgsz}, device={str(self.device)!r}, conf={self.conf}, iou={self.iou})"
        )
