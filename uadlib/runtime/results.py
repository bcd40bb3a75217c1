"""What a detector returns: typed detections, one list per image with array views and timings.

Coordinates are pixels of the original image (the letterbox undone). Axis-aligned boxes are
clipped to the image; oriented boxes are not (their corners may legitimately poke out).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from uadlib.core.boxes import xywhr2corners
from uadlib.runtime.preprocess import LetterboxMap, unletterbox_xywhr, unletterbox_xyxy


def _frozen(a, dtype=np.float32) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


def _same(a, b) -> bool:
    return all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y for x, y in zip(a, b))


@dataclass(frozen=True, eq=False)
class Detection:
    """An axis-aligned detection: ``xyxy`` (4,) float32 pixels, ``conf``, class id and name."""

    xyxy: np.ndarray
    conf: float
    cls: int
    name: str

    def __post_init__(self):
        object.__setattr__(self, "xyxy", _frozen(self.xyxy).reshape(4))

    def __eq__(self, other) -> bool:
        return type(other) is type(self) and _same(
            (self.xyxy, self.conf, self.cls, self.name), (other.xyxy, other.conf, other.cls, other.name)
        )

    # unhashable: defining __eq__ without __hash__ makes Python set __hash__ = None

    def __repr__(self) -> str:
        box = ", ".join(f"{v:.1f}" for v in self.xyxy)
        return f"Detection(name={self.name!r}, cls={self.cls}, conf={self.conf:.3f}, xyxy=[{box}])"

    @property
    def xywh(self) -> np.ndarray:
        """(4,) centre x, centre y, width, height."""
        x1, y1, x2, y2 = self.xyxy
        return np.array([(x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1], np.float32)

    @property
    def polygon(self) -> np.ndarray:
        """(4, 2) corners tl, tr, br, bl."""
        x1, y1, x2, y2 = self.xyxy
        return np.array([[x1, y1], [x2, y1], [x2, y2], [x1, y2]], np.float32)

    def to_dict(self) -> dict:
        return {
            "cls": self.cls,
            "name": self.name,
            "conf": round(float(self.conf), 5),
            "xyxy": [round(float(v), 2) for v in self.xyxy],
        }


@dataclass(frozen=True, eq=False)
class OrientedDetection:
    """An oriented detection: ``xywhr`` (5,) centre, size, angle (radians), its ``polygon`` (4, 2)."""

    xywhr: np.ndarray
    polygon: np.ndarray
    conf: float
    cls: int
    name: str

    def __post_init__(self):
        object.__setattr__(self, "xywhr", _frozen(self.xywhr).reshape(5))
        object.__setattr__(self, "polygon", _frozen(self.polygon).reshape(4, 2))

    def __eq__(self, other) -> bool:
        fields = ("xywhr", "polygon", "conf", "cls", "name")
        return type(other) is type(self) and _same(
            [getattr(self, f) for f in fields], [getattr(other, f) for f in fields]
        )

    # unhashable: defining __eq__ without __hash__ makes Python set __hash__ = None

    def __repr__(self) -> str:
        box = ", ".join(f"{v:.1f}" for v in self.xywhr[:4])
        return (
            f"OrientedDetection(name={self.name!r}, cls={self.cls}, conf={self.conf:.3f}, "
            f"xywhr=[{box}, {self.xywhr[4]:.3f}])"
        )

    @property
    def xyxy(self) -> np.ndarray:
        """(4,) the axis-aligned hull of the polygon."""
        return np.concatenate((self.polygon.min(0), self.polygon.max(0)))

    def to_dict(self) -> dict:
        return {
            "cls": self.cls,
            "name": self.name,
            "conf": round(float(self.conf), 5),
            "xywhr": [round(float(v), 4 if i == 4 else 2) for i, v in enumerate(self.xywhr)],
            "polygon": [[round(float(x), 2), round(float(y), 2)] for x, y in self.polygon],
        }


@dataclass(frozen=True)
class Timing:
    """Milliseconds spent per image in each stage (a batch's time is shared among its images)."""

    preprocess: float = 0.0
    inference: float = 0.0
    postprocess: float = 0.0

    @property
    def total(self) -> float:
        return self.preprocess + self.inference + self.postprocess

    def __str__(self) -> str:
        return (
            f"{self.preprocess:.1f} ms preprocess, {self.inference:.1f} ms inference, "
            f"{self.postprocess:.1f} ms postprocess per image"
        )


class ImageResult(list):
    """The detections of one image (a ``list`` of :class:`Detection` or :class:`OrientedDetection`).

    Array views over all of them, read-only: ``xyxy`` (n, 4), ``conf`` (n,), ``cls`` (n,) int64,
    ``xywhr`` (n, 5) (angle 0 for axis-aligned boxes), ``polygons`` (n, 4, 2), ``data`` (n, 6) or
    (n, 7) (the boxes, conf, cls). Also ``task``, ``names``, ``orig_shape`` (h, w) and ``timing``.
    """

    def __init__(
        self,
        data: np.ndarray,
        task: str,
        names: Sequence[str],
        orig_shape: tuple[int, int],
        timing: Timing | None = None,
    ):
        width = 7 if task == "obb" else 6
        self.data = _frozen(np.asarray(data, np.float32).reshape(-1, width))
        self.task, self.names, self.orig_shape = task, list(names), tuple(int(v) for v in orig_shape)
        self.timing = timing or Timing()
        cls = self.data[:, -1].astype(np.int64)
        conf = self.data[:, -2]
        items: list[Detection] | list[OrientedDetection]
        if task == "obb":
            polygons = xywhr2corners(self.data[:, :5]) if len(self.data) else np.zeros((0, 4, 2), np.float32)
            items = [
                OrientedDetection(b, p, float(c), int(k), self._name(k))
                for b, p, c, k in zip(self.data[:, :5], polygons, conf, cls)
            ]
        else:
            items = [Detection(b, float(c), int(k), self._name(k)) for b, c, k in zip(self.data[:, :4], conf, cls)]
            polygons = np.stack([d.polygon for d in items]) if items else np.zeros((0, 4, 2), np.float32)
        super().__init__(items)
        self.conf, self.cls, self.polygons = _frozen(conf), _frozen(cls, np.int64), _frozen(polygons)

    def _name(self, k: int) -> str:
        return self.names[k] if 0 <= k < len(self.names) else str(k)

    @property
    def xyxy(self) -> np.ndarray:
        if self.task == "obb":
            return _frozen(np.concatenate((self.polygons.min(1), self.polygons.max(1)), 1).reshape(-1, 4))
        return self.data[:, :4]

    @property
    def xywhr(self) -> np.ndarray:
        if self.task == "obb":
            return self.data[:, :5]
        b = self.data[:, :4]
        return _frozen(
            np.stack(
                (
                    (b[:, 0] + b[:, 2]) / 2,
                    (b[:, 1] + b[:, 3]) / 2,
                    b[:, 2] - b[:, 0],
                    b[:, 3] - b[:, 1],
                    np.zeros(len(b), np.float32),
                ),
                1,
            )
        )

    def to_dicts(self) -> list[dict]:
        return [d.to_dict() for d in self]

    def __repr__(self) -> str:
        counts: dict[str, int] = {}
        for d in self:
            counts[d.name] = counts.get(d.name, 0) + 1
        summary = ", ".join(f"{n} {k}" for k, n in counts.items()) or "no detections"
        return f"ImageResult({self.orig_shape[0]}x{self.orig_shape[1]}, {self.task}: {summary})"


def build_result(
    det: np.ndarray, lb: LetterboxMap, task: str, names: Sequence[str], timing: Timing | None = None
) -> ImageResult:
    """NMS output in model-input pixels ((n, 6) xyxy or (n, 7) xywhr, then conf, cls) -> an ImageResult.

    The letterbox is undone (:mod:`uadlib.runtime.preprocess`); rows with a non-finite value are
    dropped (a NaN box is no detection).
    """
    det = np.asarray(det, np.float32)
    det = det[np.isfinite(det).all(1)] if len(det) else det
    out = det.copy()
    if task == "obb":
        out[:, :5] = unletterbox_xywhr(det[:, :5], lb)
    else:
        out[:, :4] = unletterbox_xyxy(det[:, :4], lb)
    return ImageResult(out, task, names, lb.orig_shape, timing)


@dataclass
class TimingStats:
    """Running totals of a detector's stage times; :meth:`mean` gives ms per image."""

    images: int = 0
    preprocess: float = 0.0
    inference: float = 0.0
    postprocess: float = 0.0
    batches: int = field(default=0)

    def add(self, n_images: int, pre: float, inf: float, post: float) -> Timing:
        """Record one batch (times in ms); returns the per-image share."""
        self.images += n_images
        self.batches += 1
        self.preprocess += pre
        self.inference += inf
        self.postprocess += post
        n = max(n_images, 1)
        return Timing(pre / n, inf / n, post / n)

    def mean(self) -> Timing:
        n = max(self.images, 1)
        return Timing(self.preprocess / n, self.inference / n, self.postprocess / n)

    def reset(self) -> None:
        self.images = self.batches = 0
        self.preprocess = self.inference = self.postprocess = 0.0
