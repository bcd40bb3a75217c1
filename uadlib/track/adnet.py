"""The action-decision tracker (paper 001, Sec. 2.1; after ADNet) on an exported network, through onnxruntime.

Per frame the tracker starts from the previous frame's box, crops its patch, asks the network for
the next action and applies it, until the network says ``stop``, the last three actions oscillate
(left, right, left) or ``max_actions`` is reached. The network's confidence output (ADNet's FC7)
then decides: below ``redetect_conf`` the tracker scores Gaussian candidates around the box in one
batch and moves to the most confident one (ADNet's re-detection); below ``lost_conf`` after that
the frame is reported lost (the box is kept, so tracking can recover).

The action history starts empty on every frame, as in training (one episode per frame). The moves of
the last frame stay in ``ActionTracker.last_actions``, from which :mod:`uadlib.track.controls` derives
the follower's controls as the paper does (Sec. 2.3).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

# ACTION_NET_FORMAT: the metadata tag of an exported action network, read here (the exporter,
# uadlib.export.action, imports it from here); it lives with the other format tags in uadlib.core.compat
from uadlib.core.compat import (
    ACTION_NET,
    ACTION_NET_FORMAT,
    DETECTOR,
    kind_problem,
    onnx_kind,
    sniff_checkpoint_kind,
)
from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.metadata import parse_metadata
from uadlib.track.actions import ACTIONS, STOP, ActionHistory, apply_actions, is_oscillation
from uadlib.track.adnet_patch import crop_patches
from uadlib.track.state import TrackState

# a detector for the first frame (and nothing else): frame -> (xyxy or None, confidence)
InitialDetector = Callable[[np.ndarray], tuple[np.ndarray | None, float]]


@dataclass(frozen=True)
class ActionTrackerConfig:
    """Settings of :class:`ActionTracker`.

    Attributes:
        max_actions: most network decisions per frame (ADNet stops at 20).
        redetect_conf: re-detect when the confidence after the actions is below this.
        lost_conf: report the frame lost when the confidence is still below this after re-detection.
        candidates: boxes scored by one re-detection.
        sigma_xy: std of the candidates' centre shift, in box sizes.
        sigma_scale: std of the candidates' log-size change.
        threads: onnxruntime intra-op threads.
        seed: seed of the candidate sampler (runs repeat exactly).
    """

    max_actions: int = 20
    redetect_conf: float = 0.5
    lost_conf: float = 0.3
    candidates: int = 64
    sigma_xy: float = 0.3
    sigma_scale: float = 0.15
    threads: int = 1
    seed: int = 0

    def __post_init__(self):
        if self.max_actions < 1 or self.candidates < 1 or self.threads < 1:
            raise ValueError("ActionTrackerConfig: max_actions, candidates and threads must be >= 1")
        for name in ("redetect_conf", "lost_conf"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"ActionTrackerConfig: {name} must be in [0, 1]")
        if self.sigma_xy < 0 or self.sigma_scale < 0:
            raise ValueError("ActionTrackerConfig: sigma_xy and sigma_scale must be >= 0")


class ActionNetSession:
    """The exported network in onnxruntime plus what its metadata says (patch size, actions, alpha, history).

    Raises :class:`~uadlib.runtime.errors.RuntimeInputError` (one line naming the file) for a missing or
    unreadable file, a checkpoint (.pt) instead of its export, a detector, or another action set.
    """

    def __init__(self, onnx_path: str | os.PathLike, threads: int = 1):
        import onnxruntime

        path = os.fspath(onnx_path)
        if not os.path.isfile(path):
            raise RuntimeInputError(f"{path}: no such action-network file")
        role = "the action tracker (--method adnet --model)"
        if not path.lower().endswith(".onnx"):
            _refuse_checkpoint(path, role)
        opts = onnxruntime.SessionOptions()
        opts.intra_op_num_threads = int(threads)
        opts.inter_op_num_threads = 1
        try:
            self.session = onnxruntime.InferenceSession(path, opts, providers=["CPUExecutionProvider"])
        except Exception as e:  # onnxruntime raises its own types for missing or foreign files
            raise RuntimeInputError(f"{path}: not a readable ONNX file ({type(e).__name__})") from None
        meta = parse_metadata(self.session.get_modelmeta().custom_metadata_map)
        wrong = kind_problem(path, onnx_kind(meta), ACTION_NET, role)
        if wrong:
            raise RuntimeInputError(wrong)
        if meta.get("format") != ACTION_NET_FORMAT:
            raise RuntimeInputError(
                f"{path}: not an action-decision network (metadata format {meta.get('format')!r}); "
                "uad-track-train exports one (best.onnx in its run folder)"
            )
        if list(meta["actions"]) != list(ACTIONS):
            raise RuntimeInputError(f"{path}: action set {meta['actions']} differs from this library's {list(ACTIONS)}")
        self.meta = meta
        self.patch_size = int(meta["patch_size"])
        self.context = float(meta["context"])
        self.alpha = float(meta["alpha"])
        self.history = int(meta["history"])

    def __call__(self, frame: np.ndarray, boxes: np.ndarray, history: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 4) boxes, (N, k*A) history -> (N, A) action probabilities, (N,) confidence."""
        patches = crop_patches(frame, boxes, self.patch_size, self.context)
        probs, conf = self.session.run(None, {"patch": patches, "history": history.astype(np.float32)})
        return probs, conf


def _refuse_checkpoint(path: str, role: str) -> None:
    """A file that is not ONNX: a detector checkpoint named as such, an action-network checkpoint pointed
    to its export, anything else refused as not ONNX (always raises RuntimeInputError)."""
    kind = sniff_checkpoint_kind(path)
    if kind == DETECTOR:
        raise RuntimeInputError(kind_problem(path, DETECTOR, ACTION_NET, role))
    if kind == ACTION_NET:
        raise RuntimeInputError(
            f"{path}: an action-network training checkpoint; {role} runs its ONNX export "
            "(uad-track-train writes best.onnx beside best.pt)"
        )
    raise RuntimeInputError(f"{path}: expected an exported action network (.onnx from uad-track-train)")


def _clip_box(box: np.ndarray, width: int, height: int) -> np.ndarray:
    """Keep the box centre inside the frame and its size between 4 px and the frame size."""
    cx, cy = np.clip((box[0] + box[2]) / 2, 0, width), np.clip((box[1] + box[3]) / 2, 0, height)
    w, h = np.clip(box[2] - box[0], 4, width), np.clip(box[3] - box[1], 4, height)
    return np.array([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], dtype=np.float32)


class ActionTracker:
    """Tracker (``reset`` / ``update``) driven by the action-decision network of an ONNX file.

    Args:
        onnx_path: a network exported by ``uad-track-train``
            (:func:`uadlib.export.action.export_action_net`).
        config: :class:`ActionTrackerConfig` (None: defaults).
        detector: optional first-frame detector, used when ``reset()`` got no box.
    """

    def __init__(self, onnx_path, config: ActionTrackerConfig | None = None, detector: InitialDetector | None = None):
        self.config = config or ActionTrackerConfig()
        self.net = ActionNetSession(onnx_path, self.config.threads)
        self.detector = detector
        self._rng = np.random.default_rng(self.config.seed)
        self.box: np.ndarray | None = None
        self.frame_index = 0
        self.actions_per_frame: list[int] = []
        self.last_actions: tuple[int, ...] = ()  # the moves of the last update, in order (stop not included)
        self.seconds = 0.0

    def reset(self, box_xyxy=None) -> None:
        self.box = None if box_xyxy is None else np.asarray(box_xyxy, dtype=np.float32).reshape(4).copy()
        self.frame_index = 0
        self.actions_per_frame = []
        self.last_actions = ()
        self.seconds = 0.0
        self._rng = np.random.default_rng(self.config.seed)

    @property
    def mean_actions_per_frame(self) -> float:
        """Mean number of actions (moves, stop not counted) applied per tracked frame so far."""
        return float(np.mean(self.actions_per_frame)) if self.actions_per_frame else 0.0

    def _zero_history(self, n: int) -> np.ndarray:
        return np.zeros((n, self.net.history * len(ACTIONS)), dtype=np.float32)

    def _act(self, frame: np.ndarray, box: np.ndarray) -> tuple[np.ndarray, float, tuple[int, ...]]:
        """The action loop of one frame: the final box, its confidence and the moves taken."""
        h, w = frame.shape[:2]
        hist = ActionHistory(self.net.history, len(ACTIONS))
        taken: list[int] = []
        conf = 0.0
        for _ in range(self.config.max_actions):
            probs, c = self.net(frame, box[None], hist.vector()[None])
            conf, action = float(c[0]), int(np.argmax(probs[0]))
            if action == STOP:
                break
            box = _clip_box(apply_actions(box, action, self.net.alpha), w, h)
            taken.append(action)
            hist.push(action)
            if is_oscillation(taken):
                break
        else:  # the budget ran out after a move: score the final box
            conf = float(self.net(frame, box[None], hist.vector()[None])[1][0])
        return box, conf, tuple(taken)

    def _redetect(self, frame: np.ndarray, box: np.ndarray) -> tuple[np.ndarray, float]:
        """ADNet's re-detection: the most confident of Gaussian candidates around ``box``."""
        cfg, (h, w) = self.config, frame.shape[:2]
        n = cfg.candidates
        bw, bh = box[2] - box[0], box[3] - box[1]
        cx = (box[0] + box[2]) / 2 + self._rng.normal(0, cfg.sigma_xy, n) * bw
        cy = (box[1] + box[3]) / 2 + self._rng.normal(0, cfg.sigma_xy, n) * bh
        s = np.exp(self._rng.normal(0, cfg.sigma_scale, n))
        cand = np.stack([cx - s * bw / 2, cy - s * bh / 2, cx + s * bw / 2, cy + s * bh / 2], axis=1)
        cand[0] = box  # the current box competes too
        _, conf = self.net(frame, cand.astype(np.float32), self._zero_history(n))
        best = int(np.argmax(conf))
        return _clip_box(cand[best].astype(np.float32), w, h), float(conf[best])

    def update(self, frame: np.ndarray) -> TrackState:
        t0 = time.perf_counter()
        index = self.frame_index
        self.frame_index += 1
        self.last_actions = ()
        if self.box is None and self.detector is not None:
            found, det_conf = self.detector(frame)
            if found is not None:
                self.box = np.asarray(found, dtype=np.float32).reshape(4)
        if self.box is None:
            self.seconds += time.perf_counter() - t0
            return TrackState(None, 0.0, True, None, index)
        box, conf, moves = self._act(frame, self.box)
        self.last_actions = moves  # what uadlib.track.controls turns into the follower's controls
        self.actions_per_frame.append(len(moves))
        if conf < self.config.redetect_conf:
            cand, cand_conf = self._redetect(frame, box)
            if cand_conf > conf:
                box, conf = cand, cand_conf
        self.box = box
        crop = _crop_region(box, self.net.context)
        self.seconds += time.perf_counter() - t0
        return TrackState(box, conf, conf < self.config.lost_conf, crop, index)


def _crop_region(box: np.ndarray, context: float) -> np.ndarray:
    c = (box[:2] + box[2:]) / 2
    half = (box[2:] - box[:2]) * context / 2
    return np.concatenate([c - half, c + half]).astype(np.float32)
