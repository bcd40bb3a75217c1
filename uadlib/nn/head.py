"""Anchor-free detection heads of YOLOv8: Detect (boxes + classes) and OBB (plus an angle).

Train mode returns the raw per-level maps (what the losses consume); eval mode returns the
decoded predictions (B, 4 + nc [+ 1], A): xywh boxes in input pixels, sigmoid class scores and,
for OBB, the angle in radians. Anchors are ordered level by level, row-major within a level.
"""

from __future__ import annotations

import math
from typing import TypedDict

import torch
from torch import nn

from uadlib.nn.activation import ActLike
from uadlib.nn.conv import Conv
from uadlib.ops.anchors import dist2bbox, dist2rbox, make_anchors
from uadlib.registry import BLOCKS, BlockSpec, InRule, OutRule


class HeadSpecArgs(TypedDict):
    """The :class:`~uadlib.registry.BlockSpec` keywords every head shares (``BlockSpec(example=..., **HEAD_SPEC)``)."""

    out: OutRule
    inputs: InRule
    example_inputs: tuple[int, ...]


HEAD_SPEC: HeadSpecArgs = {"out": "none", "inputs": "list", "example_inputs": (16, 32)}


class DetectionHead(nn.Module):
    """The interface of a detection head that the model, the losses and the exporters read.

    Subclasses set ``nc`` (classes), ``nl`` (levels) and ``stride`` (per level, set by the model
    after a dry forward) and implement :meth:`bias_init`.
    """

    nc: int
    nl: int
    stride: torch.Tensor

    def bias_init(self) -> None:
        """Initialise the prediction biases to their priors (called once the strides are known)."""
        raise NotImplementedError


def _last_bias(branch: nn.Module) -> torch.Tensor:
    """The bias of a branch's final predictor (the branches are Sequentials ending in a biased 1x1 Conv2d)."""
    last = branch[-1] if isinstance(branch, (nn.Sequential, nn.ModuleList)) else None
    bias = getattr(last, "bias", None)
    if not isinstance(bias, torch.Tensor):
        raise TypeError(f"a head branch must be a Sequential whose last layer has a bias, got {branch}")
    return bias


class DFL(nn.Module):
    """Distribution focal loss integral: expected value of a softmax over ``bins`` distance bins.

    (B, 4 * bins, A) -> (B, 4, A). Implemented as a fixed 1x1 conv with weights 0..bins-1 so that
    checkpoints of the reference layout (``dfl.conv.weight``) load unchanged.
    """

    def __init__(self, bins: int = 16):
        super().__init__()
        self.bins = bins
        self.conv = nn.Conv2d(bins, 1, 1, bias=False).requires_grad_(False)
        self.conv.weight.data[:] = torch.arange(bins, dtype=torch.float).view(1, bins, 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, _, a = x.shape
        probs = x.view(b, 4, self.bins, a).transpose(2, 1).softmax(1)  # (B, bins, 4, A)
        return self.conv(probs).view(b, 4, a)


def _branch(in_chs: int, hidden: int, out_chs: int, act: ActLike) -> nn.Sequential:
    return nn.Sequential(
        Conv(in_chs, hidden, 3, act=act), Conv(hidden, hidden, 3, act=act), nn.Conv2d(hidden, out_chs, 1)
    )


@BLOCKS.register("Detect", BlockSpec(example=(3,), **HEAD_SPEC))
class Detect(DetectionHead):
    """YOLOv8 decoupled anchor-free head with DFL box regression.

    Per level i: (B, ch[i], H_i, W_i) -> box branch (B, 4 reg_max, H_i, W_i) and class branch
    (B, nc, H_i, W_i), concatenated to (B, 4 reg_max + nc, H_i, W_i).
    """

    def __init__(self, nc: int = 80, ch: tuple[int, ...] = (), reg_max: int = 16, act: ActLike = True):
        super().__init__()
        if not ch:
            raise ValueError("Detect needs the input channel counts of its levels (ch)")
        self.nc = nc
        self.nl = len(ch)
        self.reg_max = reg_max
        self.no = nc + 4 * reg_max
        self.stride = torch.zeros(self.nl)  # set by the model after a dry forward
        box_chs = max(16, ch[0] // 4, 4 * reg_max)
        cls_chs = max(ch[0], min(nc, 100))
        self.cv2 = nn.ModuleList(self.box_branch(x, box_chs, act) for x in ch)
        self.cv3 = nn.ModuleList(self.cls_branch(x, cls_chs, act) for x in ch)
        self.dfl = DFL(reg_max) if reg_max > 1 else nn.Identity()

    def box_branch(self, in_chs: int, hidden: int, act: ActLike) -> nn.Module:
        return _branch(in_chs, hidden, 4 * self.reg_max, act)

    def cls_branch(self, in_chs: int, hidden: int, act: ActLike) -> nn.Module:
        return _branch(in_chs, hidden, self.nc, act)

    def raw_maps(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        return [torch.cat((self.cv2[i](x), self.cv3[i](x)), 1) for i, x in enumerate(feats)]

    def forward(self, feats: list[torch.Tensor]):
        maps = self.raw_maps(feats)
        return maps if self.training else self.decode(maps)

    def anchors(self, maps: list[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        shapes = [(m.shape[2], m.shape[3]) for m in maps]
        return make_anchors(shapes, self.stride.tolist(), 0.5, maps[0].dtype, maps[0].device)

    def decode(self, maps: list[torch.Tensor]) -> torch.Tensor:
        """Raw maps -> (B, 4 + nc, A): xywh in input pixels and class probabilities."""
        points, strides = self.anchors(maps)
        flat = torch.cat([m.flatten(2) for m in maps], 2)  # (B, no, A)
        dist, cls = flat.split((4 * self.reg_max, self.nc), 1)
        boxes = dist2bbox(self.dfl(dist), points.T.unsqueeze(0), xywh=True, dim=1) * strides.T
        return torch.cat((boxes, cls.sigmoid()), 1)

    def bias_init(self) -> None:
        """Box logits start at 1; class logits at the prior of ~5 objects per 640 px image and level."""
        for box, cls, s in zip(self.cv2, self.cv3, self.stride.tolist()):
            _last_bias(box).data[:] = 1.0
            _last_bias(cls).data[: self.nc] = math.log(5 / self.nc / (640 / s) ** 2)


@BLOCKS.register("OBB", BlockSpec(example=(3, 1), **HEAD_SPEC))
class OBB(Detect):
    """Oriented-box head: Detect plus an angle branch (one logit per anchor).

    Per level: (B, ch[i], H_i, W_i) -> (B, 4 reg_max + nc + ne, H_i, W_i) with the angle last,
    already mapped to radians, angle = (sigmoid(logit) - 0.25) * pi in [-pi/4, 3pi/4), in train
    mode too: the loss and the decoder both work on the angle, never on its logit.
    """

    def __init__(self, nc: int = 80, ne: int = 1, ch: tuple[int, ...] = (), reg_max: int = 16, act: ActLike = True):
        super().__init__(nc, ch, reg_max, act)
        self.ne = ne
        angle_chs = max(ch[0] // 4, ne)
        self.cv4 = nn.ModuleList(_branch(x, angle_chs, ne, act) for x in ch)

    def raw_maps(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        return [
            torch.cat((self.cv2[i](x), self.cv3[i](x), (self.cv4[i](x).sigmoid() - 0.25) * math.pi), 1)
            for i, x in enumerate(feats)
        ]

    def decode(self, maps: list[torch.Tensor]) -> torch.Tensor:
        """Per-level maps -> (B, 4 + nc + 1, A): rotated xywh in input pixels, class probabilities, angle."""
        points, strides = self.anchors(maps)
        flat = torch.cat([m.flatten(2) for m in maps], 2)
        dist, cls, angle = flat.split((4 * self.reg_max, self.nc, self.ne), 1)
        boxes = dist2rbox(self.dfl(dist), angle, points.T.unsqueeze(0), dim=1) * strides.T
        return torch.cat((boxes, cls.sigmoid(), angle), 1)
