"""Deformable convolution, v1 and modulated v2, in pure PyTorch (no compiled extension).

Definition (Dai et al. 2017, "Deformable Convolutional Networks", Eqs. 2-4; Zhu et al. 2019,
"Deformable ConvNets v2", Sec. 3.2, Eq. 1)::

    y(p) = sum_k  w_k * x(p0 + p_k + dp_k) * m_k

with p0 = (i * stride - padding) the top-left tap of output pixel p, p_k the dilated kernel
tap k (row-major over kh, kw), dp_k = (dy, dx) the learned offset and m_k in [0, 1] the modulation
(DCNv1: m_k = 1).  x(.) at fractional positions is bilinear interpolation with zeros outside the
input: each of the four neighbours that lies outside the image contributes zero, so a sample with
y <= -1, y >= H, x <= -1 or x >= W is zero (the ``torchvision.ops.deform_conv2d`` rule).

Tensor layout (identical to ``torchvision.ops.deform_conv2d``, so offsets and weights carry over):
offset (B, 2*G*kh*kw, H_out, W_out) with channel 2*(g*K + k) = dy and 2*(g*K + k) + 1 = dx for
offset group g and kernel tap k; mask (B, G*kh*kw, H_out, W_out), already passed through a
sigmoid by the caller; input channel c belongs to offset group c // (C_in / G).

ONNX export (module attribute ``onnx_op``, switched for a whole model by :func:`onnx_export_op`):
``"GridSample"`` (default) traces the sampling strategy (GridSample, opset >= 16);
``"DeformConv"`` emits the standard ONNX ``DeformConv`` operator (opset >= 19) through a custom op
whose ONNX symbolic is registered on first use (:func:`onnx_deform_conv2d`); ``"GridSampleConv"``
traces one GridSample laid out as an expanded image and a strided Conv (opset >= 16, export only).  Both only act under
``torch.onnx.export``; eager results never depend on ``onnx_op``.

Modules, each of one job (a module imports only those above it in this list):

* ``geometry``: argument checks and the undeformed sampling positions;
* ``gather``, ``gather_inference``, ``grid_sample``: the sampling strategies (differentiable
  gather, inference gather, grid_sample);
* ``functional``: :func:`deform_conv2d`, which checks its arguments and picks a strategy;
* ``flops``: :func:`deform_conv2d_extra_flops`, the FLOPs a matmul/conv counter does not see;
* ``onnx``: :func:`onnx_deform_conv2d` and its ``DeformConv`` symbolic, ``ONNX_OPS``;
* ``modules``: :class:`ModulatedDeformConv2d`, :class:`DeformConv2d`, :func:`deform_convs` and
  :func:`onnx_export_op`.
"""

from uadlib.nn.dcn.flops import deform_conv2d_extra_flops
from uadlib.nn.dcn.functional import _GATHER_TRAIN_CHANNELS as _GATHER_TRAIN_CHANNELS
from uadlib.nn.dcn.functional import deform_conv2d
from uadlib.nn.dcn.gather import _conv_gather as _conv_gather
from uadlib.nn.dcn.modules import DeformConv2d, ModulatedDeformConv2d, deform_convs, onnx_export_op
from uadlib.nn.dcn.onnx import ONNX_OPS, onnx_deform_conv2d

__all__ = [
    "ONNX_OPS",
    "DeformConv2d",
    "ModulatedDeformConv2d",
    "deform_conv2d",
    "deform_conv2d_extra_flops",
    "deform_convs",
    "onnx_deform_conv2d",
    "onnx_export_op",
]
