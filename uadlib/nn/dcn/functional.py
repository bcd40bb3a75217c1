"""The functional deformable convolution: argument checks, then one of the sampling strategies.

Sampling strategies (``sampling=``; docs/dcn.md and docs/performance.md have the measurements that
chose them).  All build the sampled (im2col) values of every output pixel and finish with one GEMM
or convolution, so a FLOP counter sees exactly the FLOPs of the equivalent ``nn.Conv2d``:

* ``"gather"``: per sampling point, the flat rows of its four bilinear neighbours in a
  channels-last view of x and their four weights (mask folded in); one fused gather-and-blend,
  ``F.embedding_bag`` with per-sample weights, yields the im2col rows without materialising the
  four corners.  Without autograd (inference) it runs
  :func:`~uadlib.nn.dcn.gather_inference._conv_gather_inference`: a zero-padded table, exact offset
  splitting, and points ordered so that the im2col rows form an expanded image that one strided
  ``F.conv2d`` reduces (1.5-1.8x faster than the im2col path at 8 channels, 1.0-1.2x at 16-64).
  With autograd it runs :func:`~uadlib.nn.dcn.gather._conv_gather` (im2col matrix, then a GEMM;
  embedding_bag's backward is slow).  Exports to ONNX as Gather ops.
* ``"grid_sample"``: ``F.grid_sample`` samples every (tap, offset group) plane, then the mask
  multiply and the GEMM (:mod:`uadlib.nn.dcn.grid_sample`).  Faster forward + backward; exports to
  ONNX ``GridSample`` (opset 16).
* ``"auto"`` (default): gather for inference (no gradient recorded), grid_sample while autograd
  records (unless there are >= 64 channels per offset group) and under ``torch.onnx.export``.

The strategies are called through their modules (``gather._conv_gather``): a strategy replaced in
its own module (a test wrapping it to count calls, say) is the one dispatched.
"""

from __future__ import annotations

import torch
from torch import Tensor

from uadlib.nn.dcn import gather, gather_inference, grid_sample
from uadlib.nn.dcn.geometry import IntPair, _pair, _validate

_SAMPLINGS = ("auto", "gather", "grid_sample")
# With at least this many channels per offset group the gather is also the faster training path.
_GATHER_TRAIN_CHANNELS = 64


def _needs_grad(*tensors: Tensor | None) -> bool:
    return torch.is_grad_enabled() and any(t is not None and t.requires_grad for t in tensors)


def deform_conv2d(
    x: Tensor,
    offset: Tensor,
    weight: Tensor,
    bias: Tensor | None = None,
    stride: IntPair = 1,
    padding: IntPair = 0,
    dilation: IntPair = 1,
    mask: Tensor | None = None,
    *,
    sampling: str = "auto",
) -> Tensor:
    """Deformable convolution (DCNv2 when ``mask`` is given, DCNv1 otherwise).

    Args:
        x: input (B, C_in, H, W).
        offset: (B, 2*G*kh*kw, H_out, W_out), (dy, dx) per offset group and kernel tap; G is
            inferred from its channel count, as ``torchvision.ops.deform_conv2d`` does.
        weight: (C_out, C_in / groups, kh, kw); conv groups are inferred from C_in.
        bias: optional (C_out,).
        mask: optional modulation (B, G*kh*kw, H_out, W_out), already in [0, 1].
        sampling: "gather", "grid_sample" or "auto": gather when no gradient is needed (inference;
            float32/float64 inputs take the fast inference path), grid_sample when autograd records
            with fewer than 64 channels per offset group (its backward is then faster than the
            gather's) and while exporting to ONNX.  All give the same result.

    Returns:
        (B, C_out, H_out, W_out); the gather strategy returns it in channels-last memory format.
    """
    stride_, padding_ = _pair(stride, "stride", 1), _pair(padding, "padding", 0)
    dilation_ = _pair(dilation, "dilation", 1)
    groups, offset_groups, out_hw = _validate(x, offset, weight, bias, mask, stride_, padding_, dilation_)
    if sampling not in _SAMPLINGS:
        raise ValueError(f"deform_conv2d: sampling must be one of {_SAMPLINGS}, got {sampling!r}")
    exporting, grad = torch.onnx.is_in_onnx_export(), _needs_grad(x, offset, weight, bias, mask)
    if sampling == "auto":
        # Training: grid_sample's backward beats embedding_bag's below ~64 channels per offset group
        # (measured; docs/dcn.md); export: GridSample is the faster graph in onnxruntime.
        train = grad and x.shape[1] // offset_groups < _GATHER_TRAIN_CHANNELS
        sampling = "grid_sample" if exporting or train else "gather"
    if sampling == "gather" and not (grad or exporting) and x.shape[0] and x.dtype in gather_inference._FAST_DTYPES:
        return gather_inference._conv_gather_inference(
            x, offset, weight, bias, mask, stride_, padding_, dilation_, groups, offset_groups, out_hw
        )
    conv = grid_sample._conv_grid_sample if sampling == "grid_sample" or x.shape[0] == 0 else gather._conv_gather
    out = conv(x, offset, weight, mask, stride_, padding_, dilation_, groups, offset_groups, out_hw)
    return out if bias is None else out + bias.view(1, -1, 1, 1)
