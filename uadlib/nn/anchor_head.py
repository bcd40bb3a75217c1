"""The anchor-based YOLOv5 detection head."""

from __future__ import annotations

import math

import torch
from torch import nn

from uadlib.nn.head import DetectionHead
from uadlib.registry import BLOCKS, BlockSpec

V5_ANCHORS = ((10, 13, 16, 30, 33, 23), (30, 61, 62, 45, 59, 119), (116, 90, 156, 198, 373, 326))


@BLOCKS.register(
    "AnchorDetect",
    BlockSpec(out="none", inputs="list", example=(3, [[10, 13, 16, 30], [30, 61, 62, 45]]), example_inputs=(16, 32)),
)
class AnchorDetect(DetectionHead):
    """YOLOv5 head: one 1x1 conv per level predicting na anchors x (x, y, w, h, obj, classes).

    Train mode: per level (B, ch[i], H, W) -> (B, na, H, W, 5 + nc) raw logits. Eval mode:
    (B, 4 + nc, A) with xywh in input pixels and class score = objectness x class probability,
    the same layout as the anchor-free heads so post-processing is shared.

    ``anchors`` is given in pixels (one flat (w, h, w, h, ...) row per level) and stored as a buffer
    in grid units of each level once the strides are known (:meth:`set_stride`).
    """

    anchors: torch.Tensor  # (nl, na, 2) buffer, registered in __init__

    def __init__(self, nc: int = 80, anchors=V5_ANCHORS, ch: tuple[int, ...] = ()):
        super().__init__()
        if len(anchors) != len(ch):
            raise ValueError(f"AnchorDetect: {len(anchors)} anchor rows for {len(ch)} input levels")
        self.nc = nc
        self.no = nc + 5
        self.nl = len(anchors)
        self.na = len(anchors[0]) // 2
        self.register_buffer("anchors", torch.tensor(anchors, dtype=torch.float32).view(self.nl, -1, 2))
        self.stride = torch.zeros(self.nl)
        self.m = nn.ModuleList(nn.Conv2d(x, self.no * self.na, 1) for x in ch)

    def set_stride(self, stride: torch.Tensor) -> None:
        """Record strides; convert pixel anchors to grid units, ordered like the strides."""
        self.stride = stride
        area = self.anchors.prod(-1).mean(-1)
        if (area[-1] - area[0]).sign() != (stride[-1] - stride[0]).sign():
            self.anchors.data = self.anchors.flip(0)
        self.anchors.data = self.anchors / stride.view(-1, 1, 1)

    def forward(self, feats: list[torch.Tensor]):
        maps = []
        for conv, x in zip(self.m, feats):
            b, _, h, w = x.shape
            maps.append(conv(x).view(b, self.na, self.no, h, w).permute(0, 1, 3, 4, 2).contiguous())
        return maps if self.training else self.decode(maps)

    def decode(self, maps: list[torch.Tensor]) -> torch.Tensor:
        out = []
        for i, p in enumerate(maps):
            b, _, h, w, _ = p.shape
            s = float(self.stride[i])
            gy, gx = torch.meshgrid(
                torch.arange(h, device=p.device, dtype=p.dtype),
                torch.arange(w, device=p.device, dtype=p.dtype),
                indexing="ij",
            )
            grid = torch.stack((gx, gy), -1).view(1, 1, h, w, 2) - 0.5
            anchor_px = (self.anchors[i] * s).view(1, self.na, 1, 1, 2)
            xy, wh, obj, cls = p.sigmoid().split((2, 2, 1, self.nc), -1)
            xy = (xy * 2 + grid) * s
            wh = (wh * 2) ** 2 * anchor_px
            out.append(torch.cat((xy, wh, obj * cls), -1).view(b, -1, 4 + self.nc))
        return torch.cat(out, 1).transpose(1, 2)

    def bias_init(self) -> None:
        """Objectness prior of ~8 objects per 640 px image and level; class prior 0.6 / nc."""
        for conv, s in zip(self.m, self.stride.tolist()):
            bias = conv.bias
            if not isinstance(bias, torch.Tensor):
                raise TypeError(f"AnchorDetect: the per-level predictor must have a bias, got {conv}")
            b = bias.view(self.na, -1)
            b.data[:, 4] += math.log(8 / (640 / s) ** 2)
            b.data[:, 5 : 5 + self.nc] += math.log(0.6 / (self.nc - 0.99999))
