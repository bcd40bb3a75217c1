"""Box regression losses: the axis-aligned IoU family and ProbIoU (+ CIoU / EIoU terms) for oriented boxes.

The geometry lives in :mod:`uadlib.ops.iou` (axis-aligned) and :mod:`uadlib.ops.obb` (ProbIoU);
this module turns similarities into losses ``1 - similarity`` and adds the penalty terms that paper
004 puts on top of ProbIoU.
"""

from __future__ import annotations

import math

import torch

from uadlib.ops.iou import IOU_KINDS, aligned_iou
from uadlib.ops.obb import probiou, xywhr2corners

ROTATED_IOU_KINDS = ("probiou", "probiou+ciou", "probiou+eiou")


def bbox_iou_loss(
    pred: torch.Tensor, target: torch.Tensor, kind: str = "ciou", xywh: bool = False, eps: float = 1e-7
) -> torch.Tensor:
    """Element-wise IoU-family loss ``1 - similarity``, ``(..., 4) x (..., 4) -> (...)``.

    ``kind`` is one of :data:`uadlib.ops.iou.IOU_KINDS`; see :func:`uadlib.ops.iou.aligned_iou` for
    the formulas (EIoU: ``1 - IoU + rho^2/c^2 + dw^2/C_w^2 + dh^2/C_h^2``; EfficiCIoU, paper 002
    Eqs. 7-9: the CIoU loss plus the same width and height terms).
    """
    return 1.0 - aligned_iou(pred, target, kind=kind, xywh=xywh, eps=eps)


def _check_rotated(boxes: torch.Tensor, name: str) -> None:
    if boxes.shape[-1] != 5:
        raise ValueError(f"rotated IoU: {name} must be (..., 5) xywhr boxes, got {tuple(boxes.shape)}")


def rotated_eiou_penalty(pred: torch.Tensor, target: torch.Tensor, eps: float = 1e-7) -> torch.Tensor:
    """EIoU's distance and size terms for oriented boxes: ``rho^2/c^2 + dw^2/C_w^2 + dh^2/C_h^2``.

    ``rho`` is the centre distance and ``dw``, ``dh`` the differences of the boxes' own widths and
    heights (paper 004, Eq. 9). For oriented boxes the smallest enclosing box is taken in the
    *target's* frame (axes along the target's width and height), so that ``C_w`` is measured along
    the same axis as the widths it normalises; ``c`` is that box's diagonal. For two axis-aligned
    boxes this is exactly the EIoU penalty.
    """
    _check_rotated(pred, "pred")
    _check_rotated(target, "target")
    corners = torch.stack(torch.broadcast_tensors(xywhr2corners(pred), xywhr2corners(target)), -3)
    cos, sin = torch.cos(target[..., 4]), torch.sin(target[..., 4])
    cos, sin = cos[..., None, None], sin[..., None, None]
    x, y = corners[..., 0], corners[..., 1]  # (..., 2 boxes, 4 corners)
    # Coordinates in the target's frame: rotate by -theta_target.
    u, v = x * cos + y * sin, -x * sin + y * cos
    cw = u.flatten(-2).amax(-1) - u.flatten(-2).amin(-1)
    ch = v.flatten(-2).amax(-1) - v.flatten(-2).amin(-1)
    rho2 = (pred[..., 0] - target[..., 0]).pow(2) + (pred[..., 1] - target[..., 1]).pow(2)
    dw2 = (pred[..., 2] - target[..., 2]).pow(2)
    dh2 = (pred[..., 3] - target[..., 3]).pow(2)
    return rho2 / (cw.pow(2) + ch.pow(2) + eps) + dw2 / (cw.pow(2) + eps) + dh2 / (ch.pow(2) + eps)


def rotated_aspect_penalty(
    pred: torch.Tensor, target: torch.Tensor, sim: torch.Tensor, eps: float = 1e-7
) -> torch.Tensor:
    """CIoU's aspect term on ProbIoU (paper 004, Eqs. 6-8): ``alpha v``, alpha a constant in backprop.

    ``v = 4/pi^2 (atan(w_t/h_t) - atan(w_p/h_p))^2`` and ``alpha = v / (v - ProbIoU + 1 + eps)``.
    """
    v = (4 / math.pi**2) * (
        torch.atan(target[..., 2] / (target[..., 3] + eps)) - torch.atan(pred[..., 2] / (pred[..., 3] + eps))
    ).pow(2)
    alpha = (v / (v - sim + (1 + eps))).detach()
    return alpha * v


def rotated_iou(pred: torch.Tensor, target: torch.Tensor, kind: str = "probiou", eps: float = 1e-7) -> torch.Tensor:
    """Similarity of paired oriented boxes ``(..., 5) x (..., 5) -> (...)``, xywhr (radians).

    ``probiou``: ``1 - sqrt(1 - exp(-D_B))`` (paper 004, Eqs. 4-5, Bhattacharyya distance ``D_B``
    and Hellinger distance); ``probiou+ciou``: minus the aspect term (Eqs. 6-8);
    ``probiou+eiou``: minus the EIoU distance and size terms (Eq. 9), see
    :func:`rotated_eiou_penalty`.
    """
    if kind not in ROTATED_IOU_KINDS:
        raise ValueError(f"rotated_iou: unknown kind {kind!r}; choose one of {ROTATED_IOU_KINDS}")
    _check_rotated(pred, "pred")
    _check_rotated(target, "target")
    sim = probiou(pred, target, eps)
    if kind == "probiou+ciou":
        return sim - rotated_aspect_penalty(pred, target, sim, eps)
    if kind == "probiou+eiou":
        return sim - rotated_eiou_penalty(pred, target, eps)
    return sim


def rotated_iou_loss(
    pred: torch.Tensor, target: torch.Tensor, kind: str = "probiou", eps: float = 1e-7
) -> torch.Tensor:
    """Element-wise ``1 - rotated_iou(pred, target, kind)``; ``probiou+eiou`` is paper 004's loss."""
    return 1.0 - rotated_iou(pred, target, kind, eps)


__all__ = [
    "IOU_KINDS",
    "ROTATED_IOU_KINDS",
    "bbox_iou_loss",
    "rotated_aspect_penalty",
    "rotated_eiou_penalty",
    "rotated_iou",
    "rotated_iou_loss",
]
