"""The call interface every detector backend shares: images in, :class:`ImageResult` lists out.

A backend (the onnxruntime :class:`~uadlib.runtime.Detector`, the torch
:class:`~uadlib.models.predictor.TorchDetector`) implements two steps, ``_infer`` (a (N, 3, H, W)
float32 batch -> its raw output) and ``_suppress`` (raw output -> per-image NMS arrays in
model-input pixels); this class does the rest the same way for all of them: input checks and
conversions, letterbox, batching, the letterbox inverse, result objects and stage timings.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.image import as_bgr8
from uadlib.runtime.preprocess import letterbox_to, to_input
from uadlib.runtime.results import ImageResult, TimingStats, build_result

ROTATED_IOUS = ("probiou", "polygon")


def unit_interval(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
        raise RuntimeInputError(f"{name} must be a number in [0, 1], got {value!r}")
    return float(value)


def positive_int(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise RuntimeInputError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


class DetectorBase:
    """Settings and the shared pipeline; subclasses set ``names``, ``task``, ``imgsz``, ``fixed_batch``.

    Args:
        conf: candidates need a class score strictly above this.
        iou: NMS IoU threshold (a box is suppressed above it).
        classes: keep only these class ids (None: all).
        agnostic: NMS across classes instead of per class.
        multi_label: one candidate per (anchor, class) above ``conf`` instead of per anchor.
        max_det: detections kept per image.
        max_nms: candidates entering NMS per image (the most confident).
        rotated_iou: the overlap measure of oriented NMS, ``"probiou"`` (as trained) or ``"polygon"``.
        batch: most images per model call when the model takes any batch size.
    """

    names: list[str]
    task: str
    imgsz: tuple[int, int]
    fixed_batch: int | None = None

    def __init__(
        self,
        conf: float = 0.25,
        iou: float = 0.7,
        classes: Sequence[int] | None = None,
        agnostic: bool = False,
        multi_label: bool = False,
        max_det: int = 300,
        max_nms: int = 30000,
        rotated_iou: str = "probiou",
        batch: int = 8,
    ):
        self.conf = unit_interval(conf, "conf")
        self.iou = unit_interval(iou, "iou")
        self.classes = None if classes is None else [int(c) for c in classes]
        self.agnostic, self.multi_label = bool(agnostic), bool(multi_label)
        self.max_det = positive_int(max_det, "max_det")
        self.max_nms = positive_int(max_nms, "max_nms")
        self.batch = positive_int(batch, "batch")
        if rotated_iou not in ROTATED_IOUS:
            raise RuntimeInputError(f"rotated_iou must be one of {', '.join(ROTATED_IOUS)}, got {rotated_iou!r}")
        self.rotated_iou = rotated_iou
        self.stats = TimingStats()

    def _check_classes(self) -> None:
        if self.classes is not None:
            bad = [c for c in self.classes if not 0 <= c < len(self.names)]
            if bad:
                raise RuntimeInputError(
                    f"classes {bad} out of range: the model has {len(self.names)} classes (0..{len(self.names) - 1})"
                )

    @property
    def nc(self) -> int:
        return len(self.names)

    # ------------------------------------------------------------------ backend steps
    def _infer(self, x: np.ndarray):
        raise NotImplementedError

    def _suppress(self, raw, n: int) -> list[np.ndarray]:
        raise NotImplementedError

    # ------------------------------------------------------------------ the call
    def __call__(self, images) -> ImageResult | list[ImageResult]:
        """One H x W x 3 uint8 BGR array -> its :class:`ImageResult` (a list of detections);
        a list (or an N x H x W x 3 array) of images -> a list of them."""
        if isinstance(images, np.ndarray) and images.ndim == 4:
            return self._run(list(images))
        if isinstance(images, np.ndarray):
            return self._run([images])[0]
        if isinstance(images, (list, tuple)):
            return self._run(list(images))
        raise RuntimeInputError(
            f"expected an H x W x 3 uint8 BGR numpy array or a list of them, got {type(images).__name__}"
        )

    predict = __call__

    @property
    def chunk_size(self) -> int:
        """Images per model call: the fixed batch of the model, else ``batch``."""
        return self.fixed_batch or self.batch

    def _run(self, images: list) -> list[ImageResult]:
        checked = [as_bgr8(img, f"image {i}" if len(images) > 1 else "image") for i, img in enumerate(images)]
        results: list[ImageResult] = []
        step = self.chunk_size
        for start in range(0, len(checked), step):
            results.extend(self._run_chunk(checked[start : start + step]))
        return results

    def _run_chunk(self, images: list[np.ndarray]) -> list[ImageResult]:
        t0 = time.perf_counter()
        boxed = [letterbox_to(img, self.imgsz) for img in images]
        x = to_input([b[0] for b in boxed])
        n = len(images)
        if self.fixed_batch and n < self.fixed_batch:  # pad a short last chunk to the fixed batch
            x = np.concatenate((x, np.zeros((self.fixed_batch - n, *x.shape[1:]), x.dtype)))
        t1 = time.perf_counter()
        raw = self._infer(x)
        t2 = time.perf_counter()
        dets = self._suppress(raw, n)
        results = [build_result(d, lb, self.task, self.names) for d, (_, lb) in zip(dets, boxed)]
        t3 = time.perf_counter()
        timing = self.stats.add(n, (t1 - t0) * 1e3, (t2 - t1) * 1e3, (t3 - t2) * 1e3)
        for r in results:
            r.timing = timing
        return results

    def warmup(self, runs: int = 1):
        """Run the model ``runs`` times on a blank input (first calls allocate and plan); returns self.

        The output is post-processed too, so an output that does not fit the task and classes fails here.
        """
        x = np.zeros((self.fixed_batch or 1, 3, *self.imgsz), np.float32)
        for _ in range(positive_int(runs, "runs")):
            self._suppress(self._infer(x), 1)
        return self

    def timing(self):
        """Mean milliseconds per image of each stage since creation (or :meth:`reset_timing`)."""
        return self.stats.mean()

    def reset_timing(self) -> None:
        self.stats.reset()

    def _nms_kwargs(self) -> dict:
        kw: dict[str, Any] = dict(
            conf_thres=self.conf,
            iou_thres=self.iou,
            classes=self.classes,
            agnostic=self.agnostic,
            multi_label=self.multi_label,
            max_det=self.max_det,
            max_nms=self.max_nms,
        )
        if self.task == "obb":
            kw["iou"] = self.rotated_iou
        return kw
