"""Dynamic Head (Dai et al., CVPR 2021) as used on YOLOv8-OBB by paper 004 (Section 2.4, Eqs. 1-3).

A DyHead block takes the L pyramid levels (all with C channels) and applies, per level l:

* spatial-aware attention pi_S (Eq. 2): one offset/mask predictor on level l drives modulated
  deformable 3x3 convolutions (uadlib's DCNv2) of level l, of the finer level l-1 (stride 2) and of
  the coarser level l+1 (bilinearly resized to level l first), each followed by GroupNorm;
* scale-aware attention pi_L (Eq. 1): each of those maps is weighted by hard_sigmoid(f(mean(F)))
  with f a 1x1 conv and hard_sigmoid(x) = max(0, min(1, (x + 1) / 2)); the weighted maps are
  averaged over the levels that exist;
* task-aware attention pi_C (Eq. 3): a dynamic ReLU max(a1 F + b1, a2 F + b2) whose per-channel
  coefficients come from global pooling, two fully connected layers and a sigmoid mapped to [-1, 1].

Deviation from the original code: the original applies the coarser level's deformable conv at its
own resolution with offsets predicted at the finer resolution and resizes afterwards; here the
coarser level is resized first so offsets and samples share one grid.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from uadlib.nn.activation import ActLike
from uadlib.nn.conv import Conv
from uadlib.nn.dcn import ModulatedDeformConv2d
from uadlib.nn.head import HEAD_SPEC, OBB, Detect, HeadSpecArgs
from uadlib.registry import BLOCKS, BlockSpec


def hard_sigmoid(x: torch.Tensor) -> torch.Tensor:
    return ((x + 1) / 2).clamp(0.0, 1.0)


class DeformGN(nn.Module):
    """3x3 modulated deformable conv (offsets given) -> GroupNorm. (B, C, H, W) -> (B, C, H/s, W/s)."""

    def __init__(self, chs: int, stride: int = 1, gn_groups: int = 16):
        super().__init__()
        self.conv = ModulatedDeformConv2d(chs, chs, 3, stride, 1, bias=False)
        self.norm = nn.GroupNorm(gn_groups, chs)

    def forward(self, x: torch.Tensor, offset: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        return self.norm(self.conv(x, offset, mask))


class ScaleAttention(nn.Module):
    """pi_L of Eq. 1: (B, C, H, W) -> (B, 1, 1, 1) weight in [0, 1]."""

    def __init__(self, chs: int):
        super().__init__()
        self.fc = nn.Conv2d(chs, 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return hard_sigmoid(self.fc(x.mean((2, 3), keepdim=True)))


class TaskAttention(nn.Module):
    """pi_C of Eq. 3, a dynamic ReLU (DyReLU-B): (B, C, H, W) -> (B, C, H, W).

    Coefficients start at the identity's neighbourhood: a1 = 1 + theta1, b1 = theta2 / 2,
    a2 = theta3, b2 = theta4 / 2 with theta in [-1, 1].
    """

    def __init__(self, chs: int, reduction: int = 4):
        super().__init__()
        self.chs = chs
        self.fc = nn.Sequential(
            nn.Linear(chs, chs // reduction), nn.ReLU(inplace=True), nn.Linear(chs // reduction, 4 * chs)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c = x.shape[:2]
        theta = 2 * torch.sigmoid(self.fc(x.mean((2, 3)))) - 1  # (B, 4C) in [-1, 1]
        t1, t2, t3, t4 = theta.view(b, 4, c, 1, 1).unbind(1)
        return torch.maximum((1 + t1) * x + 0.5 * t2, t3 * x + 0.5 * t4)


class DyHeadBlock(nn.Module):
    """One scale-, spatial- and task-aware attention block over L levels of C channels each.

    list of L tensors (B, C, H_l, W_l) -> list of L tensors of the same shapes.
    """

    def __init__(self, chs: int):
        super().__init__()
        self.offset = nn.Conv2d(chs, 27, 3, padding=1)  # 18 offsets (dy, dx per tap) + 9 mask logits
        nn.init.zeros_(self.offset.weight)
        assert self.offset.bias is not None  # a Conv2d has a bias unless built with bias=False
        nn.init.zeros_(self.offset.bias)
        self.mid = DeformGN(chs, 1)
        self.finer = DeformGN(chs, 2)
        self.coarser = DeformGN(chs, 1)
        self.scale = ScaleAttention(chs)
        self.task = TaskAttention(chs)

    def forward(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        out = []
        for level, x in enumerate(feats):
            pred = self.offset(x)
            offset, mask = pred[:, :18], pred[:, 18:].sigmoid()
            maps = [self.mid(x, offset, mask)]
            if level > 0:
                maps.append(self.finer(feats[level - 1], offset, mask))
            if level < len(feats) - 1:
                up = F.interpolate(feats[level + 1], size=x.shape[-2:], mode="bilinear", align_corners=False)
                maps.append(self.coarser(up, offset, mask))
            fused = sum(m * self.scale(m) for m in maps) / len(maps)
            out.append(self.task(fused))
        return out


class DyHeadTower(nn.Module):
    """1x1 Conv per level to ``hidden`` channels, then ``blocks`` stacked DyHead blocks."""

    def __init__(self, ch: tuple[int, ...], hidden: int, blocks: int, act: ActLike = True):
        super().__init__()
        if hidden % 16:
            raise ValueError(f"DyHead: hidden channels must be divisible by 16 (GroupNorm), got {hidden}")
        self.align = nn.ModuleList(Conv(x, hidden, 1, act=act) for x in ch)
        self.blocks = nn.Sequential(*(DyHeadBlock(hidden) for _ in range(blocks)))

    def forward(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        return self.blocks([a(x) for a, x in zip(self.align, feats)])


_DY_SPEC: HeadSpecArgs = {**HEAD_SPEC, "example_inputs": (16, 32, 64)}


@BLOCKS.register("DyDetect", BlockSpec(example=(3, 16, 1), **_DY_SPEC))
class DyDetect(Detect):
    """Detect preceded by a DyHead tower. Per level (B, ch[i], H_i, W_i) -> (B, 4 reg_max + nc, H_i, W_i)."""

    def __init__(
        self,
        nc: int = 80,
        hidden: int = 64,
        blocks: int = 1,
        ch: tuple[int, ...] = (),
        reg_max: int = 16,
        act: ActLike = True,
    ):
        super().__init__(nc, (hidden,) * len(ch), reg_max, act)
        self.tower = DyHeadTower(tuple(ch), hidden, blocks, act)

    def raw_maps(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        return super().raw_maps(self.tower(feats))


@BLOCKS.register("DyOBB", BlockSpec(example=(3, 1, 16, 1), **_DY_SPEC))
class DyOBB(OBB):
    """OBB preceded by a DyHead tower (paper 004). Per level -> (B, 4 reg_max + nc + 1, H_i, W_i)."""

    def __init__(
        self,
        nc: int = 80,
        ne: int = 1,
        hidden: int = 64,
        blocks: int = 1,
        ch: tuple[int, ...] = (),
        reg_max: int = 16,
        act: ActLike = True,
    ):
        super().__init__(nc, ne, (hidden,) * len(ch), reg_max, act)
        self.tower = DyHeadTower(tuple(ch), hidden, blocks, act)

    def raw_maps(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        return super().raw_maps(self.tower(feats))
