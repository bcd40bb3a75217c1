"""Perception of the avoidance flight: what paper 000's detector and stereo ranging see in a rendered frame.

The flight loop asks a :class:`FlightPerception` for the detections and the depth map of each
:class:`~uadlib.worlds.obstacles.StereoFrame`; it combines one detector and one depth source.

Detectors:

- :class:`TruthDetector`, a stand-in built from the frame's ground-truth boxes: each visible obstacle
  of a detector class (walls are never labelled) is kept with probability ``recall``, its box edges
  jitter by ``box_jitter`` of its size, and ``false_positives`` spurious boxes per frame (on average)
  are added. It needs no image, so a flight with it can skip the shading of the frames.
- :class:`ImageDetector`, any callable ``image (H, W, 3) BGR uint8 -> detections`` run on the left
  image, e.g. :class:`uadlib.runtime.Detector` with an exported model.

Depth sources:

- :class:`TruthDepth`: the true Z-depth, optionally with disparity-domain noise: d = f·B/Z plus
  Gaussian noise of ``disparity_sigma`` px, quantised to SGBM's 1/16 px and turned back into depth
  (so the depth error grows as Z², as a stereo rig's does), and a ``dropout`` share of pixels with no
  match. Sky is invalid (NaN) as it is for SGBM: it has no texture to match.
- :class:`SGBMDepth`: SGBM on the rendered pair, depth f·B/d, exactly what the vehicle pipeline
  computes (:func:`uadlib.avoid.pipeline.stereo_depth`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uadlib.avoid.pipeline import default_sgbm, stereo_depth
from uadlib.runtime.results import Detection
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.stereo.disparity import SGBMConfig, depth_from_disparity
from uadlib.worlds.obstacles import StereoFrame, StereoRig

# Class ids of the synthetic UAD dataset (configs/data/synth-uad.yaml), the names paper 000's model outputs.
DETECTOR_CLASSES: dict[str, int] = {"pole": 0, "tree": 1, "car": 2, "person": 3}


def _check_fraction(owner: str, name: str, value: float) -> None:
    if not (np.isfinite(value) and 0 <= value <= 1):
        raise ValueError(f"{owner}.{name} must be in [0, 1], got {value}")


@dataclass(frozen=True)
class TruthDetector:
    """Ground-truth boxes made imperfect like a detector's.

    Attributes:
        recall: probability that a visible obstacle is detected in a frame (independent per frame).
        box_jitter: standard deviation of each box edge, as a share of the box's width (x edges) or
            height (y edges).
        false_positives: mean number of spurious boxes per frame (Poisson), of a random class, anywhere
            in the image, 5-30 % of its width and height.
        min_side_px: boxes whose shorter side is below this many pixels are missed.
        classes: detector class name -> id; obstacles of other kinds (walls) are never reported.
    """

    recall: float = 1.0
    box_jitter: float = 0.0
    false_positives: float = 0.0
    min_side_px: float = 0.0
    classes: dict[str, int] = field(default_factory=lambda: dict(DETECTOR_CLASSES))

    def __post_init__(self) -> None:
        _check_fraction("TruthDetector", "recall", self.recall)
        for name in ("box_jitter", "false_positives", "min_side_px"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"TruthDetector.{name} must be finite and >= 0, got {value}")
        if not self.classes:
            raise ValueError("TruthDetector.classes must name at least one class")

    needs_images = False

    @property
    def label(self) -> str:
        parts = [f"truth boxes, recall {self.recall:g}"]
        if self.box_jitter:
            parts.append(f"jitter {self.box_jitter:g}")
        if self.false_positives:
            parts.append(f"{self.false_positives:g} FP/frame")
        return ", ".join(parts)

    def detect(self, frame: StereoFrame, rng: np.random.Generator) -> list[Detection]:
        h, w = frame.depth.shape
        boxes = np.asarray(frame.boxes, np.float64).reshape(-1, 4)
        names = list(frame.kinds)
        labelled = np.array([k in self.classes for k in names], bool)
        kept = labelled & (rng.random(len(names)) < self.recall)
        boxes, names = boxes[kept], [k for k, keep in zip(names, kept) if keep]
        if self.box_jitter > 0 and len(boxes):
            size = np.repeat(boxes[:, 2:4] - boxes[:, 0:2], 2, axis=1)[:, [0, 2, 1, 3]]
            boxes = boxes + rng.normal(0.0, self.box_jitter, boxes.shape) * size
        n_fp = int(rng.poisson(self.false_positives)) if self.false_positives > 0 else 0
        if n_fp:
            kinds = sorted(self.classes)
            wh = rng.uniform(0.05, 0.3, (n_fp, 2)) * (w, h)
            centre = rng.uniform(0.0, 1.0, (n_fp, 2)) * (w, h)
            boxes = np.concatenate([boxes, np.concatenate([centre - wh / 2, centre + wh / 2], axis=1)])
            names += [kinds[i] for i in rng.integers(0, len(kinds), n_fp)]
        boxes = _clip_boxes(boxes, w, h)
        sides = np.minimum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
        keep = sides > max(self.min_side_px, 0.0)
        return [
            Detection(box, 1.0 if i < len(names) - n_fp else 0.5, self.classes[name], name)
            for i, (box, name, ok) in enumerate(zip(boxes, names, keep))
            if ok
        ]


def _clip_boxes(boxes: np.ndarray, width: int, height: int) -> np.ndarray:
    """Boxes (N, 4) with ordered corners clipped to the image (a jitter may swap or push out edges)."""
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    x1, x2 = np.minimum(b[:, 0], b[:, 2]), np.maximum(b[:, 0], b[:, 2])
    y1, y2 = np.minimum(b[:, 1], b[:, 3]), np.maximum(b[:, 1], b[:, 3])
    return np.stack([np.clip(x1, 0, width), np.clip(y1, 0, height), np.clip(x2, 0, width), np.clip(y2, 0, height)], 1)


@dataclass(frozen=True)
class ImageDetector:
    """A real detector: ``model(image BGR uint8) -> detections`` (objects with ``xyxy`` and ``name``) on
    the left image; :class:`uadlib.runtime.Detector` is called this way."""

    model: Callable[[np.ndarray], Sequence[Any]]
    name: str = "image detector"

    needs_images = True

    @property
    def label(self) -> str:
        return self.name

    def detect(self, frame: StereoFrame, rng: np.random.Generator) -> list[Any]:
        del rng  # a model is deterministic
        return list(self.model(frame.left))


@dataclass(frozen=True)
class TruthDepth:
    """True depth with stereo-like errors: disparity noise ``disparity_sigma`` px and a ``dropout`` share
    of unmatched pixels (both 0: the exact depth, NaN on the sky)."""

    disparity_sigma: float = 0.0
    dropout: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.disparity_sigma) and self.disparity_sigma >= 0):
            raise ValueError(f"TruthDepth.disparity_sigma must be finite and >= 0, got {self.disparity_sigma}")
        _check_fraction("TruthDepth", "dropout", self.dropout)

    needs_images = False

    @property
    def label(self) -> str:
        if not (self.disparity_sigma or self.dropout):
            return "true depth"
        return f"σ_d {self.disparity_sigma:g} px, dropout {self.dropout:.0%}"

    def depth(self, frame: StereoFrame, rig: StereoRig, rng: np.random.Generator) -> np.ndarray:
        return noisy_depth(frame.depth, rig.focal_px, rig.baseline_m, self.disparity_sigma, self.dropout, rng)


def noisy_depth(
    depth: np.ndarray,
    focal_px: float,
    baseline_m: float,
    disparity_sigma: float,
    dropout: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Depth (H, W) float32 seen through a stereo matcher's errors; non-finite input depth becomes NaN.

    Valid pixels: d = f·B/Z + N(0, σ_d), rounded to 1/16 px, Z' = f·B/d (NaN where d <= 0); then each
    pixel is lost with probability ``dropout``.
    """
    z = np.asarray(depth, np.float64)
    out = np.where(np.isfinite(z) & (z > 0), z, np.nan)
    if disparity_sigma > 0:
        fb = focal_px * baseline_m
        with np.errstate(divide="ignore", invalid="ignore"):
            d = fb / out + rng.normal(0.0, disparity_sigma, out.shape)
        d = np.round(d * 16.0) / 16.0
        out = depth_from_disparity(d, focal_px, baseline_m).astype(np.float64)
    if dropout > 0:
        out[rng.random(out.shape) < dropout] = np.nan
    return out.astype(np.float32)


@dataclass(frozen=True)
class SGBMDepth:
    """SGBM on the rendered pair, exactly the vehicle pipeline's depth stage
    (:func:`uadlib.avoid.pipeline.stereo_depth`). ``sgbm`` None takes the pipeline's settings for the rig
    (:func:`uadlib.avoid.pipeline.default_sgbm`: range down to 1 m, textureless blocks unmatched);
    ``min_texture`` overrides the texture threshold (0: plain SGBM, which matches the sky too);
    ``grey`` matches the grey images with the one-channel penalties (uad-avoid's ``sgbm.grey: true``)."""

    sgbm: SGBMConfig | None = None
    min_texture: float | None = None
    grey: bool = False

    needs_images = True

    @property
    def label(self) -> str:
        if self.min_texture is not None:
            return f"SGBM, texture >= {self.min_texture:g}" if self.min_texture else "SGBM, no texture mask"
        if self.sgbm is not None:
            return "SGBM (custom settings)"
        return "SGBM, grey" if self.grey else "SGBM"

    def depth(self, frame: StereoFrame, rig: StereoRig, rng: np.random.Generator) -> np.ndarray:
        del rng  # SGBM is deterministic
        calibration = rig_calibration(rig)
        config = self.sgbm or default_sgbm(calibration, grey=self.grey)
        if self.min_texture is not None:
            config = dataclasses.replace(config, min_texture=self.min_texture)
        return stereo_depth(frame.left, frame.right, calibration, config)


Detector = TruthDetector | ImageDetector
DepthSource = TruthDepth | SGBMDepth


@dataclass(frozen=True)
class FlightPerception:
    """A detector and a depth source; called once per frame."""

    detector: Detector = field(default_factory=TruthDetector)
    depth: DepthSource = field(default_factory=TruthDepth)

    @property
    def needs_images(self) -> bool:
        """Whether the frames must be shaded (a model or SGBM looks at pixels; the stand-ins do not)."""
        return bool(self.detector.needs_images or self.depth.needs_images)

    @property
    def label(self) -> str:
        return f"{self.detector.label}; {self.depth.label}"

    def __call__(self, frame: StereoFrame, rig: StereoRig, rng: np.random.Generator) -> tuple[list[Any], np.ndarray]:
        return self.detector.detect(frame, rng), self.depth.depth(frame, rig, rng)


def image_perception(model: Callable[[np.ndarray], Sequence[Any]], name: str = "image detector") -> FlightPerception:
    """A trained detector (any ``image -> detections`` callable) with SGBM depth: the vehicle's own pipeline."""
    return FlightPerception(ImageDetector(model, name), SGBMDepth())
