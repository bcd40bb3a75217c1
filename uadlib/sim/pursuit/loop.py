"""The closed pursuit loop (paper 001, Sec. 2.3): track, servo, move the follower's camera, repeat.

:func:`simulate_pursuit` renders the pursuit world, lets a tracker find the target, turns its box
into a high-level command (:func:`uadlib.track.visual_servo_command`, Eqs. 4-7) and flies the
follower with it, so the next frame is seen from where the command took the camera. It records
per frame the truth and tracked boxes, the command and the distance, and measures what the issue
asks of the loop: the share of frames with the target's true centre in the central third of the
image (both axes) while the tracker holds its lock, the losses of lock and the mean IoU.

:class:`TruthBoxDetector` is a **ground-truth stand-in** for a trained detector: the world's true
box with edge jitter and random misses, and a resolution limit: it misses a target whose shorter
side, scaled into a detector input of ``input_size`` pixels, is under ``min_input_px``. That limit
is a model of why a search-area crop helps (the crop is scaled up by the detector's letterbox);
numbers measured with the stand-in say how the loop and the tracker behave, not how a real
detector would.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uadlib.runtime.results import Detection
from uadlib.track.servo import ServoConfig, VisualServo, box_size


@dataclass
class TruthBoxDetector:
    """Ground-truth stand-in detector (see the module docstring); answers in frame pixels.

    Attributes:
        world: anything with ``target_box() -> xyxy or None`` (the pursuit world).
        recall: probability that a detectable target is reported in a frame.
        jitter: standard deviation of each box edge, as a share of the box side.
        min_input_px: the shorter side the target needs in detector-input pixels to be found.
        input_size: the detector input's (square) side; a region is letterboxed into it.
        seed: seed of the stand-in's random misses and jitter.
    """

    world: Any
    recall: float = 0.95
    jitter: float = 0.05
    min_input_px: float = 8.0
    input_size: int = 640
    seed: int = 0
    rng: np.random.Generator = field(init=False, repr=False)

    needs_images = False  # it reads the world, not the pixels: frames need not be rendered for it

    def __post_init__(self) -> None:
        if not 0 <= self.recall <= 1:
            raise ValueError(f"TruthBoxDetector.recall must be in [0, 1], got {self.recall}")
        if not (self.jitter >= 0 and self.min_input_px >= 0 and self.input_size >= 1):
            raise ValueError("TruthBoxDetector: jitter and min_input_px must be >= 0, input_size >= 1")
        self.rng = np.random.default_rng(self.seed)

    def detect_region(self, frame: np.ndarray, region) -> list[Detection]:
        """The true box if it is in ``region`` (xyxy, frame pixels) and large enough once scaled."""
        truth = self.world.target_box()
        if truth is None:
            return []
        x1, y1, x2, y2 = (float(v) for v in region)
        b = np.asarray(truth, np.float64).reshape(4)
        cx, cy = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2
        if not (x1 <= cx < x2 and y1 <= cy < y2):
            return []
        b = np.array([max(b[0], x1), max(b[1], y1), min(b[2], x2), min(b[3], y2)])
        gain = self.input_size / max(x2 - x1, y2 - y1)  # the letterbox's scale of a region
        side = min(b[2] - b[0], b[3] - b[1])
        if side * gain < self.min_input_px or self.rng.random() >= self.recall:
            return []
        size = np.array([b[2] - b[0], b[3] - b[1]] * 2)
        b = b + self.rng.normal(0.0, self.jitter, 4) * size[[0, 1, 0, 1]]
        b = np.array([min(b[0], b[2]), min(b[1], b[3]), max(b[0], b[2]), max(b[1], b[3])])
        return [Detection(b, 0.9, 0, "drone")]

    def __call__(self, image: np.ndarray) -> list[Detection]:
        """On a whole frame: the region is the frame."""
        return self.detect_region(image, (0, 0, image.shape[1], image.shape[0]))


def iou_xyxy(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise IoU of (T, 4) boxes; a row with a NaN gives 0."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    iw = np.clip(np.minimum(a[:, 2], b[:, 2]) - np.maximum(a[:, 0], b[:, 0]), 0, None)
    ih = np.clip(np.minimum(a[:, 3], b[:, 3]) - np.maximum(a[:, 1], b[:, 1]), 0, None)
    inter = iw * ih
    union = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]) + (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]) - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        out = inter / union
    return np.where(np.isfinite(out), out, 0.0)


def central_third(boxes: np.ndarray, image_size: tuple[int, int]) -> np.ndarray:
    """(T,) whether each box's centre lies in the central third of a W x H image on both axes."""
    w, h = float(image_size[0]), float(image_size[1])
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    cx, cy = (b[:, 0] + b[:, 2]) / 2, (b[:, 1] + b[:, 3]) / 2
    with np.errstate(invalid="ignore"):
        return (cx >= w / 3) & (cx <= 2 * w / 3) & (cy >= h / 3) & (cy <= 2 * h / 3)


@dataclass
class PursuitRun:
    """Per-frame record of a closed-loop pursuit and its measures.

    Attributes:
        image_size: (width, height).
        truth: (T, 4) true boxes, NaN where the target is out of view.
        boxes: (T, 4) the tracker's boxes, NaN where it is lost.
        lost: (T,) the tracker's lost flags.
        distances: (T,) target distance (m).
        actions: the servo's high-level command per frame.
        velocities: (T, 4) the velocity requests (vx, vy, vz, yaw_rate).
    """

    image_size: tuple[int, int]
    truth: np.ndarray
    boxes: np.ndarray
    lost: np.ndarray
    distances: np.ndarray
    actions: list[str]
    velocities: np.ndarray

    @property
    def frames(self) -> int:
        return len(self.lost)

    @property
    def ious(self) -> np.ndarray:
        """(T,) IoU of the tracked box with the truth (0 where either is missing)."""
        return iou_xyxy(self.boxes, self.truth)

    @property
    def centred(self) -> np.ndarray:
        """(T,) the target's true centre lies in the central third of the image."""
        return central_third(self.truth, self.image_size)

    @property
    def locked(self) -> np.ndarray:
        """(T,) the tracker holds a box that overlaps the target (IoU > 0): a lock, not a false track."""
        return ~self.lost & (self.ious > 0)

    @property
    def centred_while_locked(self) -> float:
        """Share of the locked frames with the target in the central third (the issue's >= 90 % bar)."""
        locked = self.locked
        return float(self.centred[locked].mean()) if locked.any() else 0.0

    @property
    def losses(self) -> int:
        """Times a held lock was lost (locked in one frame, not in the next)."""
        locked = self.locked
        return int(np.sum(locked[:-1] & ~locked[1:]))

    @property
    def mean_iou(self) -> float:
        """Mean IoU over the frames where the target is in view (a lost frame counts 0)."""
        visible = np.isfinite(self.truth).all(1)
        return float(self.ious[visible].mean()) if visible.any() else 0.0

    def summary(self) -> dict:
        locked = self.locked
        counts = {a: self.actions.count(a) for a in sorted(set(self.actions))}
        return {
            "frames": self.frames,
            "locked_fraction": round(float(locked.mean()), 4) if self.frames else 0.0,
            "centred_while_locked": round(self.centred_while_locked, 4),
            "centred_fraction": round(float(self.centred.mean()), 4) if self.frames else 0.0,
            "losses_of_lock": self.losses,
            "mean_iou": round(self.mean_iou, 4),
            "distance_m": [round(float(np.nanmin(self.distances)), 2), round(float(np.nanmax(self.distances)), 2)]
            if np.isfinite(self.distances).any()
            else None,
            "actions": counts,
        }


def simulate_pursuit(
    world: Any,
    tracker: Any,
    servo_config: ServoConfig | None = None,
    n_frames: int = 150,
    render: bool = True,
    reference_distance: float | None = None,
) -> PursuitRun:
    """Fly the follower of ``world`` for ``n_frames`` frames by the servo's commands on ``tracker``'s boxes.

    The tracker starts from the true box of the first frame. The servo's reference size is the
    initialisation step of the paper (which took the size of the drone 30 cm away): the first box's
    size when ``reference_distance`` is None, else the size the target has at ``reference_distance``
    metres (the first box scaled by first distance / reference distance, as a pinhole camera sees it).
    ``render=False`` hands the tracker a blank frame of the right size instead of a rendered one: for
    detectors that read the world, not the pixels (:class:`TruthBoxDetector`), it saves the rendering.
    """
    if int(n_frames) != n_frames or n_frames < 1:
        raise ValueError(f"simulate_pursuit: n_frames must be a positive integer, got {n_frames}")
    first = world.render()
    image_size = (first.shape[1], first.shape[0])
    blank = None if render else np.zeros_like(first)
    start = world.target_box()
    tracker.reset(start)
    if start is None:
        raise ValueError("simulate_pursuit: the target is not in view in the first frame")
    servo = VisualServo(servo_config)
    reference = box_size(start)
    if reference_distance is not None:
        if not reference_distance > 0:
            raise ValueError(f"simulate_pursuit: reference_distance must be > 0 m, got {reference_distance}")
        reference *= float(world.target_distance()) / float(reference_distance)
    servo.reset(reference_size=reference)
    truth, boxes = np.full((n_frames, 4), np.nan), np.full((n_frames, 4), np.nan)
    lost, distances = np.ones(n_frames, bool), np.full(n_frames, np.nan)
    velocities, actions = np.zeros((n_frames, 4)), []
    frame = first if render else blank
    for t in range(n_frames):
        if t and render:
            frame = world.render()
        box = world.target_box()
        if box is not None:
            truth[t] = box
        distances[t] = float(world.target_distance())
        state = tracker.update(frame)
        lost[t] = state.lost
        if not state.lost:
            boxes[t] = state.xyxy
        command = servo(None if state.lost else state.xyxy, image_size)
        actions.append(command.action)
        velocities[t] = command.velocity()
        world.step(command)
    return PursuitRun(image_size, truth, boxes, lost, distances, actions, velocities)
