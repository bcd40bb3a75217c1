"""The YOLOv5 anchor-based objective: wh-ratio anchor matching with neighbour cells, IoU box term,
IoU-valued objectness with per-level balance, BCE classes."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import torch
import torch.nn.functional as F

from uadlib.losses.targets import resolve_head, resolve_hyp
from uadlib.ops.iou import IOU_KINDS, aligned_iou

# The cell itself and its four neighbours (x-1, y-1, x+1, y+1 as offsets subtracted from the centre).
_NEIGHBOURS = ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))


def v5_scaled_gains(
    nl: int, nc: int, imgsz: int, box: float = 0.05, obj: float = 1.0, cls: float = 0.5
) -> dict[str, float]:
    """The de-facto YOLOv5 gain scaling: tuned for 3 levels, 80 classes and 640 px.

    ``box *= 3 / nl``, ``cls *= nc / 80 * 3 / nl``, ``obj *= (imgsz / 640)^2 * 3 / nl``: the
    objectness loss is a mean over all cells, so its gain follows the cell count; the class loss
    is a mean over classes, so its gain follows ``nc``. Returns a dict for :class:`AnchorLoss`.
    """
    levels = 3 / nl
    return {"box": box * levels, "obj": obj * (imgsz / 640) ** 2 * levels, "cls": cls * nc / 80 * levels}


class AnchorLoss:
    """YOLOv5 loss ``box * L_box + obj * L_obj + cls * L_cls``.

    Matching, per level with grid size (H, W) and anchors in grid units: a target of size
    ``(w, h)`` matches an anchor ``(a_w, a_h)`` when ``max(w/a_w, a_w/w, h/a_h, a_h/h) < anchor_t``;
    it is assigned to its own cell and to the two neighbouring cells whose shared edge is nearest its
    centre (within ``offset`` = 0.5 of a cell, and more than one cell from the border). Predictions
    decode as ``xy = 2 sigmoid - 0.5`` (relative to the cell) and ``wh = (2 sigmoid)^2 anchor``.

    - ``L_box``: mean of ``1 - IoU_kind`` over matches, summed over levels (CIoU by default; paper
      002's EfficiCIoU with ``iou_type="efficiciou"``),
    - ``L_obj``: per level, mean BCE of the objectness logit against ``IoU.clamp(0)`` at matched
      cells (0 elsewhere), weighted by ``balance`` (4.0, 1.0, 0.4 for P3, P4, P5) and summed; a cell
      matched twice keeps the larger IoU,
    - ``L_cls``: mean BCE of class logits against one-hot targets over matches (only when nc > 1).

    ``loss(train_out, batch) -> (loss_sum, loss_items)``: items (box, obj, cls) after the gains,
    detached; ``loss_sum`` = items x batch size, with gradient (backpropagate ``loss_sum.sum()``).
    The gains are applied as given; :func:`v5_scaled_gains` gives the de-facto scaling.

    Args:
        model: a model with ``.head`` (or the head) exposing ``nc``, ``na``, ``nl``, ``stride`` and
            ``anchors`` (nl, na, 2) in grid units; train output (B, na, H, W, 5 + nc) per level.
    """

    DEFAULTS: Mapping[str, Any] = MappingProxyType(
        {"box": 0.05, "obj": 1.0, "cls": 0.5, "anchor_t": 4.0, "balance": None, "offset": 0.5, "iou_type": "ciou"}
    )
    loss_names = ("box_loss", "obj_loss", "cls_loss")

    def __init__(self, model: Any, **hyp: Any):
        owner = type(self).__name__
        self.hyp = resolve_hyp(self.DEFAULTS, hyp, owner)
        if self.hyp["iou_type"] not in IOU_KINDS:
            raise ValueError(f"{owner}: iou_type {self.hyp['iou_type']!r} not in {IOU_KINDS}")
        self.head = resolve_head(model, ("nc", "na", "nl", "stride", "anchors"), owner)
        self.nc, self.na, self.nl = int(self.head.nc), int(self.head.na), int(self.head.nl)
        balance = self.hyp["balance"]
        if balance is None:
            balance = (4.0, 1.0, 0.4) if self.nl == 3 else (4.0, 1.0, 0.25, 0.06, 0.02)[: self.nl]
        if len(balance) != self.nl:
            raise ValueError(f"{owner}: balance has {len(balance)} entries for {self.nl} levels")
        self.balance = tuple(float(x) for x in balance)

    def _targets(self, batch: Mapping[str, torch.Tensor], bs: int, device: torch.device) -> torch.Tensor:
        owner = type(self).__name__
        for key in ("batch_idx", "cls", "bboxes"):
            if key not in batch:
                raise KeyError(f"{owner}: batch lacks {key!r}")
        n = batch["batch_idx"].shape[0]
        if tuple(batch["bboxes"].shape) != (n, 4) or batch["cls"].numel() != n:
            raise ValueError(f"{owner}: need cls (N, 1) and bboxes (N, 4) for N = {n} boxes")
        idx = batch["batch_idx"].to(device).float().view(-1, 1)
        if n and idx.device.type == "cpu" and (idx.min() < 0 or idx.max() >= bs):
            raise ValueError(f"{owner}: batch_idx must lie in [0, {bs})")
        cls = batch["cls"].to(device).float().view(-1, 1)
        return torch.cat((idx, cls, batch["bboxes"].to(device).float()), 1)

    def match(
        self, targets: torch.Tensor, anchors: torch.Tensor, grid_hw: tuple[int, int]
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Candidates of one level, dense over (5 cells, na anchors, N targets).

        Args:
            targets: (N, 6) image, class, normalised xywh; anchors: (na, 2) in grid units.
        Returns:
            valid (5, na, N) bool, cell (5, 1, N, 2) long (gi, gj) clamped to the grid,
            tbox (5, 1, N, 4) target xywh relative to the cell (unclamped cell), in grid units.
        """
        h, w = grid_hw
        # Python-scalar arithmetic throughout: no small host->device tensors in the loss path.
        gxy = torch.stack((targets[:, 2] * w, targets[:, 3] * h), -1)  # (N, 2) grid units
        gwh = torch.stack((targets[:, 4] * w, targets[:, 5] * h), -1)
        ratio = gwh[None] / anchors[:, None]  # (na, N, 2)
        fits = torch.maximum(ratio, 1 / ratio).amax(-1) < self.hyp["anchor_t"]  # (na, N)
        g = self.hyp["offset"]
        gxi = torch.stack((w - gxy[:, 0], h - gxy[:, 1]), -1)  # distance to the far border
        near_low = (gxy % 1 < g) & (gxy > 1)  # left / top neighbour
        near_high = (gxi % 1 < g) & (gxi > 1)  # right / bottom neighbour
        ones = torch.ones_like(near_low[:, 0])
        use = torch.stack((ones, near_low[:, 0], near_low[:, 1], near_high[:, 0], near_high[:, 1]))  # (5, N)
        valid = fits[None] & use[:, None]
        gx, gy = gxy.unbind(-1)
        cell = torch.stack([torch.stack((gx - dx * g, gy - dy * g), -1) for dx, dy in _NEIGHBOURS]).floor()
        tbox = torch.cat((gxy[None] - cell, gwh[None].expand(5, -1, -1)), -1)
        cell = cell.long()
        cell = torch.stack((cell[..., 0].clamp(0, w - 1), cell[..., 1].clamp(0, h - 1)), -1)
        return valid, cell[:, None], tbox[:, None]

    def _level(self, p: torch.Tensor, targets: torch.Tensor, anchors: torch.Tensor, balance: float):
        """Unweighted (box, obj x balance, cls) terms of one level's (B, na, H, W, 5 + nc) map."""
        bs, na, h, w, no = p.shape
        valid, cell, tbox = self.match(targets, anchors, (h, w))
        img = targets[:, 0].long()[None, None]  # (1, 1, N)
        a = torch.arange(na, device=p.device)[None, :, None]  # (1, na, 1)
        flat = ((img * na + a) * h + cell[..., 1]) * w + cell[..., 0]  # (5, na, N)
        pred = p[img, a, cell[..., 1], cell[..., 0]]  # (5, na, N, no); invalid candidates masked below
        pxy = pred[..., :2].sigmoid() * 2 - 0.5
        pwh = (pred[..., 2:4].sigmoid() * 2).pow(2) * anchors[None, :, None]
        iou = aligned_iou(torch.cat((pxy, pwh), -1), tbox.expand_as(pred[..., :4]), self.hyp["iou_type"], xywh=True)
        vf = valid.to(iou.dtype)
        n = vf.sum().clamp(min=1)
        box = ((1 - iou) * vf).sum() / n
        tobj = torch.zeros(bs * na * h * w, dtype=p.dtype, device=p.device)
        tobj.scatter_reduce_(0, flat.flatten(), (iou.detach().clamp(min=0) * vf).flatten(), "amax")
        obj = F.binary_cross_entropy_with_logits(p[..., 4].flatten(), tobj) * balance
        cls = p.new_zeros(())
        if self.nc > 1:
            # scatter rather than F.one_hot, which validates its input with a host sync
            cls_idx = targets[:, 1].long().clamp(0, self.nc - 1)[:, None]
            onehot = p.new_zeros(cls_idx.shape[0], self.nc).scatter_(1, cls_idx, 1.0)
            onehot = onehot[None, None].expand_as(pred[..., 5:])
            bce = F.binary_cross_entropy_with_logits(pred[..., 5:], onehot, reduction="none").sum(-1)
            cls = (bce * vf).sum() / (n * self.nc)
        return box, obj, cls

    def __call__(
        self, train_out: Sequence[torch.Tensor], batch: Mapping[str, torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        owner = type(self).__name__
        if len(train_out) != self.nl:
            raise ValueError(f"{owner}: {len(train_out)} maps for {self.nl} levels")
        for i, p in enumerate(train_out):
            if p.dim() != 5 or p.shape[1] != self.na or p.shape[-1] != 5 + self.nc:
                raise ValueError(
                    f"{owner}: level {i} must be (B, {self.na}, H, W, {5 + self.nc}), got {tuple(p.shape)}"
                )
        bs = train_out[0].shape[0]
        device = train_out[0].device
        targets = self._targets(batch, bs, device)
        anchors = self.head.anchors.to(device=device, dtype=torch.float32)
        terms = [
            self._level(p.float(), targets, anchors[i], bal) for i, (p, bal) in enumerate(zip(train_out, self.balance))
        ]
        box, obj, cls = (torch.stack(t).sum() for t in zip(*terms))
        items = torch.stack((box * self.hyp["box"], obj * self.hyp["obj"], cls * self.hyp["cls"]))
        return items * bs, items.detach()
