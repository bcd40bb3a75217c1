"""The standard ONNX ``DeformConv`` form: a custom op whose ONNX symbolic is registered on first use.

The other export forms are traced graphs: ``GridSample``, the grid_sample sampling strategy itself
(:mod:`uadlib.nn.dcn.functional`: GridSample, mask, MatMul), and ``GridSampleConv``, one GridSample
laid out as an expanded image and a strided Conv (:func:`~uadlib.nn.dcn.grid_sample._conv_grid_sample_expanded`).
Modules choose by their ``onnx_op`` attribute (:mod:`uadlib.nn.dcn.modules`).
"""

from __future__ import annotations

import functools

import torch
from torch import Tensor

from uadlib.nn.dcn.functional import deform_conv2d
from uadlib.nn.dcn.geometry import IntPair, _pair, _validate

# What a deformable conv becomes in an ONNX graph, and the opset each needs.
ONNX_OPS = {"GridSample": 16, "DeformConv": 19, "GridSampleConv": 16}


@functools.cache
def _deform_conv_op():
    """``torch.ops.uadlib.onnx_deform_conv2d`` and its ONNX symbolic (``DeformConv``), registered once.

    The op computes :func:`deform_conv2d` (so tracing it gives correct values); the TorchScript
    exporter replaces it by one ``DeformConv`` node.  Registered lazily, on the first export that
    asks for it, so that importing uadlib registers nothing with torch.
    """
    from torch.onnx import symbolic_helper

    @torch.library.custom_op("uadlib::onnx_deform_conv2d", mutates_args=())
    def op(
        x: Tensor,
        weight: Tensor,
        offset: Tensor,
        mask: Tensor,
        bias: Tensor,
        stride: list[int],
        padding: list[int],
        dilation: list[int],
        groups: int,
        offset_groups: int,
    ) -> Tensor:
        return deform_conv2d(x, offset, weight, bias, stride, padding, dilation, mask).contiguous()

    @op.register_fake
    def _(x, weight, offset, mask, bias, stride, padding, dilation, groups, offset_groups):
        return x.new_empty(x.shape[0], weight.shape[0], offset.shape[2], offset.shape[3])

    @symbolic_helper.parse_args("v", "v", "v", "v", "v", "is", "is", "is", "i", "i")
    def symbolic(g, x, weight, offset, mask, bias, stride, padding, dilation, groups, offset_groups):
        # ONNX inputs (X, W, offset, B, mask); pads are (top, left, bottom, right).
        kernel = symbolic_helper._get_tensor_sizes(weight)[2:]
        return g.op(
            "DeformConv",
            x,
            weight,
            offset,
            bias,
            mask,
            dilations_i=dilation,
            group_i=groups,
            kernel_shape_i=kernel,
            offset_group_i=offset_groups,
            pads_i=padding + padding,
            strides_i=stride,
        )

    torch.onnx.register_custom_op_symbolic("uadlib::onnx_deform_conv2d", symbolic, ONNX_OPS["DeformConv"])
    return torch.ops.uadlib.onnx_deform_conv2d


def onnx_deform_conv2d(
    x: Tensor,
    offset: Tensor,
    weight: Tensor,
    bias: Tensor | None = None,
    stride: IntPair = 1,
    padding: IntPair = 0,
    dilation: IntPair = 1,
    mask: Tensor | None = None,
) -> Tensor:
    """:func:`deform_conv2d` as one op that exports to the standard ONNX ``DeformConv`` (opset >= 19).

    Same arguments and result as :func:`deform_conv2d` (no autograd: an export path); a missing
    mask is exported as ones (DCNv1), a missing bias as zeros.  The ONNX operator has the
    torchvision offset layout and boundary rule, so onnxruntime matches PyTorch (tests/nn/test_dcn.py).
    """
    stride_, padding_ = _pair(stride, "stride", 1), _pair(padding, "padding", 0)
    dilation_ = _pair(dilation, "dilation", 1)
    groups, offset_groups, out_hw = _validate(x, offset, weight, bias, mask, stride_, padding_, dilation_)
    taps = weight.shape[2] * weight.shape[3]
    if mask is None:
        mask = x.new_ones(x.shape[0], offset_groups * taps, *out_hw)
    if bias is None:
        bias = x.new_zeros(weight.shape[0])
    return _deform_conv_op()(
        x, weight, offset, mask, bias, list(stride_), list(padding_), list(dilation_), groups, offset_groups
    )
