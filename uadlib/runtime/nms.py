"""Greedy non-maximum suppression in numpy: axis-aligned and rotated, class-aware or agnostic.

The result is the textbook greedy one, the same as :mod:`uadlib.ops.nms` returns: visit the
boxes in descending score order (equal scores in their original order); keep a box unless a box
kept before it overlaps it with IoU strictly above the threshold (and, class-aware, has its
class); kept boxes come out in the order they were kept.

The only Python loop over boxes is the greedy pass itself, and it works on rows of an IoU
matrix: the sorted boxes are taken in chunks of ``CHUNK``; a chunk is first tested against all
boxes kept so far in one IoU block (the suppressed ones drop out), then the IoU matrix of the
rest is computed at once and the pass ORs the overlap row of each box it keeps into a
suppression mask. Memory is O(kept x chunk + chunk^2); once ``max_keep`` boxes are kept the
remaining chunks are skipped.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from uadlib.runtime.decode import candidate_boxes, candidates
from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.iou import box_iou, pairwise_probiou
from uadlib.runtime.polygon import pairwise_polygon_iou

PairwiseIoU = Callable[[np.ndarray, np.ndarray], np.ndarray]
ROTATED_IOU: dict[str, PairwiseIoU] = {"probiou": pairwise_probiou, "polygon": pairwise_polygon_iou}
CHUNK = 512


def _sorted_order(scores: np.ndarray) -> np.ndarray:
    """Indices by descending score, ties in index order (a stable sort of the negated scores)."""
    return np.argsort(-scores, kind="stable")


def _greedy_pass(over: np.ndarray, limit: int) -> np.ndarray:
    """Greedy keep positions from the (C, C) overlap matrix of score-sorted boxes, at most ``limit``."""
    suppressed = np.zeros(len(over), bool)
    keep: list[int] = []
    for i in range(len(over)):  # the greedy pass: ORs the overlap row of each kept box
        if suppressed[i]:
            continue
        keep.append(i)
        if len(keep) >= limit:
            break
        suppressed |= over[i]
    return np.asarray(keep, np.int64)


def _overlaps(pairwise_iou, first, second, iou_thres, groups1, groups2) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        over = pairwise_iou(first, second) > iou_thres
    if groups1 is not None:
        over &= groups1[:, None] == groups2[None, :]
    return over


def greedy_nms(
    boxes: np.ndarray,
    scores: np.ndarray,
    iou_thres: float,
    pairwise_iou: PairwiseIoU = box_iou,
    groups: np.ndarray | None = None,
    max_keep: int | None = None,
    chunk: int = CHUNK,
) -> np.ndarray:
    """Exact greedy NMS with any pairwise IoU; boxes suppress only boxes of their own group.

    Args:
        boxes: (N, D) boxes in the format ``pairwise_iou`` takes (always called with the
            higher-scored boxes as its first argument).
        scores: (N,) scores.
        iou_thres: a kept box suppresses a box whose IoU with it is strictly greater.
        groups: optional (N,) integer labels (classes) for class-aware NMS.
        max_keep: stop once this many boxes are kept.
        chunk: boxes resolved together; memory is O(kept x chunk + chunk^2).
    Returns:
        (K,) int64 indices into ``boxes`` in descending score order (ties: lower index first).
    """
    n = len(scores)
    limit = n if max_keep is None else max(int(max_keep), 0)
    order = _sorted_order(scores)
    sboxes = boxes[order]
    sgroups = None if groups is None else np.asarray(groups)[order]
    kept = np.zeros(0, np.int64)  # positions in the sorted order
    for start in range(0, n, chunk):  # a loop over chunks of boxes
        if len(kept) >= limit:
            break
        pos = np.arange(start, min(start + chunk, n))
        if len(kept):  # drop what the boxes kept from earlier chunks suppress
            g_kept, g_pos = (None, None) if sgroups is None else (sgroups[kept], sgroups[pos])
            pos = pos[~_overlaps(pairwise_iou, sboxes[kept], sboxes[pos], iou_thres, g_kept, g_pos).any(0)]
        g = None if sgroups is None else sgroups[pos]
        over = _overlaps(pairwise_iou, sboxes[pos], sboxes[pos], iou_thres, g, g)
        kept = np.concatenate((kept, pos[_greedy_pass(over, limit - len(kept))]))
    return order[kept]


def _check(boxes, scores, width: int, fn: str) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(boxes, np.ndarray) or not isinstance(scores, np.ndarray):
        raise RuntimeInputError(f"{fn}: boxes and scores must be numpy arrays")
    if boxes.ndim != 2 or boxes.shape[1] != width:
        raise RuntimeInputError(f"{fn}: boxes must have shape (N, {width}), got {boxes.shape}")
    if scores.shape != (len(boxes),):
        raise RuntimeInputError(f"{fn}: scores must have shape ({len(boxes)},), got {scores.shape}")
    if not (np.isfinite(boxes).all() and np.isfinite(scores).all()):
        raise RuntimeInputError(f"{fn}: boxes and scores must be finite (found NaN or inf)")
    return boxes, scores


def _check_groups(idxs, scores: np.ndarray, fn: str) -> np.ndarray | None:
    if idxs is None:
        return None
    idxs = np.asarray(idxs)
    if idxs.shape != scores.shape:
        raise RuntimeInputError(f"{fn}: idxs must have shape {scores.shape}, got {idxs.shape}")
    return idxs


def nms(boxes: np.ndarray, scores: np.ndarray, iou_thres: float) -> np.ndarray:
    """Greedy NMS of (N, 4) xyxy boxes -> kept indices (int64), in descending score order."""
    boxes, scores = _check(boxes, scores, 4, "nms")
    return greedy_nms(boxes, scores, iou_thres)


def batched_nms(boxes: np.ndarray, scores: np.ndarray, idxs: np.ndarray, iou_thres: float) -> np.ndarray:
    """Class-aware greedy NMS: boxes only suppress boxes with the same ``idxs`` value."""
    boxes, scores = _check(boxes, scores, 4, "batched_nms")
    return greedy_nms(boxes, scores, iou_thres, groups=_check_groups(idxs, scores, "batched_nms"))


def _rotated_measure(iou: str, fn: str) -> PairwiseIoU:
    if iou not in ROTATED_IOU:
        raise RuntimeInputError(f"{fn}: iou must be one of {sorted(ROTATED_IOU)}, got {iou!r}")
    return ROTATED_IOU[iou]


def rotated_nms(
    boxes: np.ndarray, scores: np.ndarray, iou_thres: float, iou: str = "probiou", idxs: np.ndarray | None = None
) -> np.ndarray:
    """Greedy NMS of (N, 5) xywhr boxes with ProbIoU (``"probiou"``) or the exact polygon IoU."""
    boxes, scores = _check(boxes, scores, 5, "rotated_nms")
    measure = _rotated_measure(iou, "rotated_nms")
    return greedy_nms(boxes, scores, iou_thres, measure, groups=_check_groups(idxs, scores, "rotated_nms"))


def _postprocess(
    prediction, task, conf_thres, iou_thres, classes, agnostic, multi_label, max_det, max_nms, measure, fn
) -> list[np.ndarray]:
    if not isinstance(prediction, np.ndarray) or prediction.ndim != 3:
        raise RuntimeInputError(
            f"{fn}: prediction must be a (B, C, A) numpy array, got "
            f"{getattr(prediction, 'shape', type(prediction).__name__)}"
        )
    nc = prediction.shape[1] - 4 - (task == "obb")
    if nc < 1:
        raise RuntimeInputError(
            f"{fn}: prediction has {prediction.shape[1]} channels; expected 4 box values, at "
            f"least one class score{' and the angle' if task == 'obb' else ''}"
        )
    if not (0 <= conf_thres <= 1 and 0 <= iou_thres <= 1):
        raise RuntimeInputError(f"{fn}: conf_thres and iou_thres must be in [0, 1], got {conf_thres}, {iou_thres}")
    width = 5 if task == "obb" else 4
    out = []
    for x in prediction.transpose(0, 2, 1):  # loop over images; (A, C) each
        rows, conf, cls = candidates(x, nc, conf_thres, multi_label, classes)
        if len(conf) > max_nms:  # the most confident max_nms candidates
            top = _sorted_order(conf)[:max_nms]
            rows, conf, cls = rows[top], conf[top], cls[top]
        boxes = candidate_boxes(x[rows], task, nc)
        keep = greedy_nms(boxes, conf, iou_thres, measure, groups=None if agnostic else cls, max_keep=max_det)
        det = np.concatenate((boxes[keep], conf[keep, None], cls[keep, None].astype(boxes.dtype)), 1)
        out.append(det.reshape(-1, width + 2).astype(np.float32, copy=False))
    return out


def non_max_suppression(
    prediction: np.ndarray,
    conf_thres: float = 0.25,
    iou_thres: float = 0.7,
    classes: Sequence[int] | None = None,
    agnostic: bool = False,
    multi_label: bool = False,
    max_det: int = 300,
    max_nms: int = 30000,
) -> list[np.ndarray]:
    """Detections per image from a canonical (B, 4 + nc, A) output (see :mod:`uadlib.runtime.decode`).

    The arguments mean what they mean in :func:`uadlib.ops.non_max_suppression`. Returns one
    (n, 6) float32 array per image: x1, y1, x2, y2, conf, cls, in descending conf order.
    """
    return _postprocess(
        prediction,
        "detect",
        conf_thres,
        iou_thres,
        classes,
        agnostic,
        multi_label,
        max_det,
        max_nms,
        box_iou,
        "non_max_suppression",
    )


def non_max_suppression_obb(
    prediction: np.ndarray,
    conf_thres: float = 0.25,
    iou_thres: float = 0.7,
    classes: Sequence[int] | None = None,
    agnostic: bool = False,
    multi_label: bool = False,
    max_det: int = 300,
    max_nms: int = 30000,
    iou: str = "probiou",
) -> list[np.ndarray]:
    """Oriented twin for (B, 4 + nc + 1, A) outputs; one (n, 7) array per image: cx, cy, w, h, angle, conf, cls."""
    measure = _rotated_measure(iou, "non_max_suppression_obb")
    return _postprocess(
        prediction,
        "obb",
        conf_thres,
        iou_thres,
        classes,
        agnostic,
        multi_label,
        max_det,
        max_nms,
        measure,
        "non_max_suppression_obb",
    )
