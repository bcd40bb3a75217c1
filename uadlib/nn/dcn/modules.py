"""The deformable convolution modules, and the switch of a whole model's ONNX form."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence

import torch
from torch import Tensor, nn

from uadlib.nn.dcn.flops import deform_conv2d_extra_flops
from uadlib.nn.dcn.functional import _SAMPLINGS, deform_conv2d
from uadlib.nn.dcn.geometry import IntPair, _out_hw, _pair, _validate
from uadlib.nn.dcn.grid_sample import _conv_grid_sample_expanded
from uadlib.nn.dcn.onnx import ONNX_OPS, onnx_deform_conv2d


def deform_convs(model: nn.Module) -> list[_DeformConvNd]:
    """Every deformable conv module inside ``model``."""
    return [m for m in model.modules() if isinstance(m, _DeformConvNd)]


@contextlib.contextmanager
def onnx_export_op(model: nn.Module, op: str) -> Iterator[int]:
    """Within the block, every deformable conv of ``model`` exports as ``op`` (a key of ``ONNX_OPS``).

    Yields the number of modules switched; restores their previous setting on exit.
    """
    if op not in ONNX_OPS:
        raise ValueError(f"onnx_export_op: op must be one of {tuple(ONNX_OPS)}, got {op!r}")
    mods = deform_convs(model)
    before = [m.onnx_op for m in mods]
    for m in mods:
        m.onnx_op = op
    try:
        yield len(mods)
    finally:
        for m, old in zip(mods, before):
            m.onnx_op = old


class _DeformConvNd(nn.Module):
    """Parameters, initialisation and checks shared by DeformConv2d and ModulatedDeformConv2d."""

    modulated = True

    def __init__(
        self,
        in_chs: int,
        out_chs: int,
        kernel_size: IntPair,
        stride: IntPair = 1,
        padding: IntPair = 0,
        dilation: IntPair = 1,
        groups: int = 1,
        offset_groups: int = 1,
        bias: bool = False,
        *,
        sampling: str = "auto",
    ) -> None:
        super().__init__()
        name = type(self).__name__
        for arg, value in (
            ("in_chs", in_chs),
            ("out_chs", out_chs),
            ("groups", groups),
            ("offset_groups", offset_groups),
        ):
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}: {arg} must be a positive int, got {value!r}")
        if in_chs % groups or out_chs % groups:
            raise ValueError(f"{name}: in_chs={in_chs} and out_chs={out_chs} must be divisible by groups={groups}")
        if in_chs % offset_groups:
            raise ValueError(f"{name}: in_chs={in_chs} must be divisible by offset_groups={offset_groups}")
        if sampling not in _SAMPLINGS:
            raise ValueError(f"{name}: sampling must be one of {_SAMPLINGS}, got {sampling!r}")
        self.in_chs, self.out_chs, self.groups, self.offset_groups = in_chs, out_chs, groups, offset_groups
        self.kernel_size = _pair(kernel_size, "kernel_size", 1)
        self.stride = _pair(stride, "stride", 1)
        self.padding = _pair(padding, "padding", 0)
        self.dilation = _pair(dilation, "dilation", 1)
        self.sampling = sampling  # "grid_sample" for export; "auto" switches by itself under torch.onnx
        self.onnx_op = "GridSample"  # or "DeformConv" (opset >= 19), "GridSampleConv"; see onnx_export_op
        self.weight = nn.Parameter(torch.empty(out_chs, in_chs // groups, *self.kernel_size))
        self.bias = nn.Parameter(torch.empty(out_chs)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """The nn.Conv2d initialisation (Kaiming-uniform with a = sqrt(5), bias U(+-1/sqrt(fan_in)))."""
        nn.init.kaiming_uniform_(self.weight, a=math.sqrt(5))
        if self.bias is not None:
            fan_in = self.weight.shape[1] * self.kernel_size[0] * self.kernel_size[1]
            bound = 1 / math.sqrt(fan_in)
            nn.init.uniform_(self.bias, -bound, bound)

    def _run(self, x: Tensor, offset: Tensor, mask: Tensor | None) -> Tensor:
        taps = self.kernel_size[0] * self.kernel_size[1]
        if x.dim() == 4 and x.shape[1] != self.in_chs:
            raise ValueError(f"{type(self).__name__}: expected {self.in_chs} input channels, got x {tuple(x.shape)}")
        if offset.dim() == 4 and offset.shape[1] != 2 * self.offset_groups * taps:
            h_in, w_in = x.shape[-2:]
            ho, wo = _out_hw((h_in, w_in), self.kernel_size, self.stride, self.padding, self.dilation)
            raise ValueError(
                f"{type(self).__name__}: offset must have shape "
                f"{(x.shape[0], 2 * self.offset_groups * taps, ho, wo)} (offset_groups="
                f"{self.offset_groups}, kernel {self.kernel_size}), got {tuple(offset.shape)}"
            )
        if torch.onnx.is_in_onnx_export():
            return self._export(x, offset, mask)
        return deform_conv2d(
            x, offset, self.weight, self.bias, self.stride, self.padding, self.dilation, mask, sampling=self.sampling
        )

    def _export(self, x: Tensor, offset: Tensor, mask: Tensor | None) -> Tensor:
        """The traced form: float32 sampling (also in a half-precision graph), then ``onnx_op``."""
        if self.onnx_op not in ONNX_OPS:
            raise ValueError(f"{type(self).__name__}: onnx_op must be one of {tuple(ONNX_OPS)}, got {self.onnx_op!r}")
        dtype = x.dtype
        weight: Tensor = self.weight
        bias: Tensor | None = self.bias
        if dtype in (torch.float16, torch.bfloat16):  # sampling positions need float32 (docs/export.md)
            x, offset, weight = x.float(), offset.float(), weight.float()
            mask = None if mask is None else mask.float()
            bias = None if bias is None else bias.float()
        if self.onnx_op == "DeformConv":
            out = onnx_deform_conv2d(x, offset, weight, bias, self.stride, self.padding, self.dilation, mask)
        elif self.onnx_op == "GridSampleConv":
            groups, offset_groups, out_hw = _validate(
                x, offset, weight, bias, mask, self.stride, self.padding, self.dilation
            )
            out = _conv_grid_sample_expanded(
                x, offset, weight, bias, mask, self.stride, self.padding, self.dilation, groups, offset_groups, out_hw
            )
        else:
            out = deform_conv2d(
                x, offset, weight, bias, self.stride, self.padding, self.dilation, mask, sampling=self.sampling
            )
        return out if out.dtype == dtype else out.to(dtype)

    def extra_flops(self, x_shape: Sequence[int], out_hw: Sequence[int]) -> int:
        """Non-matmul FLOPs of one forward pass (see :func:`deform_conv2d_extra_flops`)."""
        return deform_conv2d_extra_flops(x_shape, out_hw, self.kernel_size, self.offset_groups, self.modulated)

    def extra_repr(self) -> str:
        return (
            f"{self.in_chs}, {self.out_chs}, kernel_size={self.kernel_size}, stride={self.stride}, "
            f"padding={self.padding}, dilation={self.dilation}, groups={self.groups}, "
            f"offset_groups={self.offset_groups}, bias={self.bias is not None}, sampling={self.sampling!r}"
        )


class ModulatedDeformConv2d(_DeformConvNd):
    """Modulated deformable convolution, DCNv2 (Zhu et al. 2019, Sec. 3.2, Eq. 1).

    ``forward(x, offset, mask)``: (B, C_in, H, W) -> (B, C_out, H_out, W_out), with offset
    (B, 2*G*kh*kw, H_out, W_out) and mask (B, G*kh*kw, H_out, W_out) in the torchvision layout.
    The offset/mask predictor belongs to the wrapping block (usually a zero-initialised conv);
    ``weight`` has the shape and initialisation of the equivalent ``nn.Conv2d``.
    """

    def forward(self, x: Tensor, offset: Tensor, mask: Tensor) -> Tensor:
        return self._run(x, offset, mask)


class DeformConv2d(_DeformConvNd):
    """Deformable convolution, DCNv1 (Dai et al. 2017, Eq. 2): DCNv2 with every m_k = 1.

    ``forward(x, offset)``: (B, C_in, H, W) -> (B, C_out, H_out, W_out).
    """

    modulated = False

    def forward(self, x: Tensor, offset: Tensor) -> Tensor:
        return self._run(x, offset, None)
