"""Greedy non-maximum suppression in pure torch (axis-aligned and oriented boxes) and the
post-processing of the detection heads' eval outputs.

All NMS functions return exactly what the textbook greedy algorithm returns: visit the boxes in
descending score order; keep a box unless a box kept before it overlaps it with IoU strictly
greater than ``iou_thres``; kept boxes are returned in the order they were kept. Equal scores are
visited in their original order (a stable sort), so the lower index is kept first.

The greedy pass is vectorised. Boxes are sorted once and processed in chunks of ``chunk`` boxes:
a chunk is first tested against every box kept from earlier chunks (one IoU block) and the
suppressed ones are dropped; the greedy decisions among the remaining ones are then resolved as
the fixed point of ``keep[i] = not any(keep[j] and iou[j, i] > t for j < i)``, iterated with
whole-chunk tensor operations. On the strictly upper-triangular overlap graph this fixed point is unique and
equals the greedy result; the iteration reaches it after at most (longest chain of overlaps in a
chunk) + 1 steps, usually 2-4. Memory is O(kept x chunk + chunk^2), never O(N^2). Once
``max_keep`` boxes are kept, later chunks cannot change the answer and are skipped.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch

from uadlib.core.boxes import xywh2xyxy
from uadlib.ops.boxes import box_iou
from uadlib.ops.obb import pairwise_probiou
from uadlib.ops.polygon import pairwise_polygon_iou

PairwiseIoU = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]
_ROTATED_IOU: dict[str, PairwiseIoU] = {"probiou": pairwise_probiou, "polygon": pairwise_polygon_iou}


def _check_inputs(boxes: torch.Tensor, scores: torch.Tensor, width: int, fn: str) -> None:
    if not isinstance(boxes, torch.Tensor) or not isinstance(scores, torch.Tensor):
        raise TypeError(f"{fn}: boxes and scores must be torch tensors")
    if boxes.ndim != 2 or boxes.shape[1] != width:
        raise ValueError(f"{fn}: boxes must have shape (N, {width}), got {tuple(boxes.shape)}")
    if scores.shape != (boxes.shape[0],):
        raise ValueError(f"{fn}: scores must have shape ({boxes.shape[0]},), got {tuple(scores.shape)}")
    if not (torch.isfinite(boxes).all() and torch.isfinite(scores).all()):
        raise ValueError(f"{fn}: boxes and scores must be finite (found NaN or inf)")


def _resolve_chunk(overlap: torch.Tensor) -> torch.Tensor:
    """Greedy keep mask of boxes in score order from their (C, C) strictly upper-triangular overlaps."""
    keep = torch.ones(overlap.shape[0], dtype=torch.bool, device=overlap.device)
    if not overlap.any():
        return keep
    weights = overlap.to(torch.float32)
    for _ in range(overlap.shape[0] + 1):  # bounded by the longest overlap chain, usually 2-4 steps
        new_keep = (keep.to(torch.float32) @ weights) == 0  # not suppressed by a kept box
        if torch.equal(new_keep, keep):
            break
        keep = new_keep
    return keep


def greedy_suppression(
    boxes: torch.Tensor,
    scores: torch.Tensor,
    iou_thres: float,
    pairwise_iou: PairwiseIoU = box_iou,
    groups: torch.Tensor | None = None,
    max_keep: int | None = None,
    chunk: int = 256,
) -> torch.Tensor:
    """Exact greedy NMS with any pairwise IoU; boxes only suppress boxes of the same group.

    Args:
        boxes: (N, D) boxes in whatever format ``pairwise_iou`` takes.
        scores: (N,) scores.
        iou_thres: a box is suppressed by a kept box when their IoU is strictly greater.
        pairwise_iou: (K, D) x (C, D) -> (K, C); it is always called with the higher-scored
            boxes as its first argument.
        groups: optional (N,) integer labels (e.g. classes) for class-aware NMS.
        max_keep: stop once this many boxes are kept (the result is the first ``max_keep`` of the
            full answer).
        chunk: boxes resolved together; bounds memory at O(kept x chunk + chunk^2).
    Returns:
        (K,) int64 indices into ``boxes``, in descending score order (ties: lower index first).
    """
    order = torch.sort(scores, descending=True, stable=True).indices
    n = order.numel()
    limit = n if max_keep is None else max(int(max_keep), 0)
    sorted_boxes = boxes[order]
    sorted_groups = groups[order] if groups is not None else None
    kept: list[torch.Tensor] = []  # positions in sorted order, one tensor per chunk
    kept_boxes: torch.Tensor | None = None
    kept_groups: torch.Tensor | None = None
    n_kept = 0
    for start in range(0, n, chunk):  # a loop over chunks of boxes, not over boxes
        if n_kept >= limit:
            break
        pos = torch.arange(start, min(start + chunk, n), device=boxes.device)
        if kept_boxes is not None and kept_boxes.shape[0]:
            over = pairwise_iou(kept_boxes, sorted_boxes[pos]) > iou_thres
            if sorted_groups is not None:
                assert kept_groups is not None  # grown with kept_boxes whenever there are groups
                over &= kept_groups[:, None] == sorted_groups[pos][None, :]
            pos = pos[~over.any(0)]  # drop what the earlier chunks already suppress
        cb = sorted_boxes[pos]
        over = torch.triu(pairwise_iou(cb, cb) > iou_thres, diagonal=1)
        if sorted_groups is not None:
            cg = sorted_groups[pos]
            over &= cg[:, None] == cg[None, :]
        pos = pos[_resolve_chunk(over)]
        kept.append(pos)
        n_kept += pos.numel()
        new_boxes = sorted_boxes[pos]
        kept_boxes = new_boxes if kept_boxes is None else torch.cat((kept_boxes, new_boxes))
        if sorted_groups is not None:
            new_groups = sorted_groups[pos]
            kept_groups = new_groups if kept_groups is None else torch.cat((kept_groups, new_groups))
    if not kept:
        return torch.empty(0, dtype=torch.long, device=boxes.device)
    return order[torch.cat(kept)[:limit]]


def nms(boxes: torch.Tensor, scores: torch.Tensor, iou_thres: float) -> torch.Tensor:
    """Greedy NMS of (N, 4) xyxy boxes -> kept indices (int64), in descending score order."""
    _check_inputs(boxes, scores, 4, "nms")
    return greedy_suppression(boxes, scores, iou_thres)


def batched_nms(boxes: torch.Tensor, scores: torch.Tensor, idxs: torch.Tensor, iou_thres: float) -> torch.Tensor:
    """Class-aware greedy NMS: boxes only suppress boxes with the same ``idxs`` value.

    Equal to running :func:`nms` per class and merging the results by score. The classes are
    separated by masking the IoU matrix (not by offsetting coordinates, which would perturb the
    IoU values in float32).
    """
    _check_inputs(boxes, scores, 4, "batched_nms")
    if idxs.shape != scores.shape:
        raise ValueError(f"batched_nms: idxs must have shape {tuple(scores.shape)}, got {tuple(idxs.shape)}")
    return greedy_suppression(boxes, scores, iou_thres, groups=idxs)


def rotated_nms(
    boxes: torch.Tensor,
    scores: torch.Tensor,
    iou_thres: float,
    iou: str = "probiou",
    idxs: torch.Tensor | None = None,
) -> torch.Tensor:
    """Greedy NMS of (N, 5) xywhr boxes with ProbIoU (``"probiou"``) or exact polygon IoU.

    With ``idxs`` it is class-aware. Note: this is the exact greedy algorithm for both measures
    (a suppressed box never suppresses others), not the one-shot "fast NMS" approximation.
    """
    _check_inputs(boxes, scores, 5, "rotated_nms")
    if iou not in _ROTATED_IOU:
        raise ValueError(f"rotated_nms: iou must be one of {sorted(_ROTATED_IOU)}, got {iou!r}")
    if idxs is not None and idxs.shape != scores.shape:
        raise ValueError(f"rotated_nms: idxs must have shape {tuple(scores.shape)}, got {tuple(idxs.shape)}")
    return greedy_suppression(boxes, scores, iou_thres, _ROTATED_IOU[iou], groups=idxs)


def _candidates(x: torch.Tensor, nc: int, conf_thres: float, multi_label: bool, classes):
    """Rows of one image's (A, C) prediction -> (row index, conf, class) of every candidate."""
    cls_scores = x[:, 4 : 4 + nc]
    if multi_label:
        rows, cls = (cls_scores > conf_thres).nonzero(as_tuple=True)
        conf = cls_scores[rows, cls]
    else:
        conf, cls = cls_scores.max(1)
        rows = (conf > conf_thres).nonzero().flatten()
        conf, cls = conf[rows], cls[rows]
    if classes is not None:
        wanted = torch.as_tensor(list(classes), device=x.device, dtype=cls.dtype)
        sel = torch.isin(cls, wanted)
        rows, conf, cls = rows[sel], conf[sel], cls[sel]
    return rows, conf, cls


def _postprocess(
    prediction, n_extra, conf_thres, iou_thres, classes, agnostic, multi_label, max_det, max_nms, suppress, to_boxes, fn
):
    if not isinstance(prediction, torch.Tensor) or prediction.ndim != 3:
        raise ValueError(
            f"{fn}: prediction must be a (B, C, A) tensor, got "
            f"{getattr(prediction, 'shape', type(prediction).__name__)}"
        )
    nc = prediction.shape[1] - 4 - n_extra
    if nc < 1:
        raise ValueError(
            f"{fn}: prediction has {prediction.shape[1]} channels; expected 4 box values, "
            f"at least one class score{' and the angle' if n_extra else ''}"
        )
    if not 0 <= conf_thres <= 1 or not 0 <= iou_thres <= 1:
        raise ValueError(f"{fn}: conf_thres and iou_thres must be in [0, 1], got {conf_thres}, {iou_thres}")
    out = []
    for x in prediction.transpose(1, 2):  # loop over images; (A, C) each
        rows, conf, cls = _candidates(x, nc, conf_thres, multi_label, classes)
        if conf.numel() > max_nms:  # keep the most confident max_nms candidates
            top = torch.sort(conf, descending=True, stable=True).indices[:max_nms]
            rows, conf, cls = rows[top], conf[top], cls[top]
        boxes = to_boxes(x[rows], nc)
        groups = None if agnostic else cls
        keep = greedy_suppression(boxes, conf, iou_thres, suppress, groups=groups, max_keep=max_det)
        out.append(torch.cat((boxes[keep], conf[keep, None], cls[keep, None].to(boxes.dtype)), 1))
    return out


def non_max_suppression(
    prediction: torch.Tensor,
    conf_thres: float = 0.25,
    iou_thres: float = 0.7,
    classes: Sequence[int] | None = None,
    agnostic: bool = False,
    multi_label: bool = False,
    max_det: int = 300,
    max_nms: int = 30000,
) -> list[torch.Tensor]:
    """Detections per image from a detection head's eval output.

    Args:
        prediction: (B, 4 + nc, A): xywh boxes in input pixels, then sigmoid class scores.
        conf_thres: candidates need a class score strictly above this.
        iou_thres: greedy NMS threshold (class-aware unless ``agnostic``).
        classes: keep only these class ids.
        multi_label: one candidate per (anchor, class) above ``conf_thres`` instead of one per
            anchor (its best class).
        max_det: detections kept per image (the most confident survivors).
        max_nms: candidates entering NMS per image (the most confident).
    Returns:
        one (n, 6) tensor per image: x1, y1, x2, y2, conf, cls, in descending conf order.
    """
    return _postprocess(
        prediction,
        0,
        conf_thres,
        iou_thres,
        classes,
        agnostic,
        multi_label,
        max_det,
        max_nms,
        box_iou,
        lambda rows, nc: xywh2xyxy(rows[:, :4]),
        "non_max_suppression",
    )


def non_max_suppression_obb(
    prediction: torch.Tensor,
    conf_thres: float = 0.25,
    iou_thres: float = 0.7,
    classes: Sequence[int] | None = None,
    agnostic: bool = False,
    multi_label: bool = False,
    max_det: int = 300,
    max_nms: int = 30000,
    iou: str = "probiou",
) -> list[torch.Tensor]:
    """Oriented twin of :func:`non_max_suppression` for (B, 4 + nc + 1, A) outputs.

    The channels are xywh, the nc class scores, then the angle in radians. NMS uses ProbIoU by
    default (the convention of the YOLOv8-OBB ecosystem) or the exact polygon IoU.
    Returns one (n, 7) tensor per image: cx, cy, w, h, angle, conf, cls.
    """
    if iou not in _ROTATED_IOU:
        raise ValueError(f"non_max_suppression_obb: iou must be one of {sorted(_ROTATED_IOU)}, got {iou!r}")

    def to_boxes(rows: torch.Tensor, nc: int) -> torch.Tensor:
        return torch.cat((rows[:, :4], rows[:, 4 + nc : 5 + nc]), 1)

    return _postprocess(
        prediction,
        1,
        conf_thres,
        iou_thres,
        classes,
        agnostic,
        multi_label,
        max_det,
        max_nms,
        _ROTATED_IOU[iou],
        to_boxes,
        "non_max_suppression_obb",
    )
