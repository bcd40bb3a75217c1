"""FLOPs of a deformable convolution that a matmul/conv FLOP counter does not see."""

from __future__ import annotations

from collections.abc import Sequence

from uadlib.nn.dcn.geometry import IntPair, _pair


def deform_conv2d_extra_flops(
    x_shape: Sequence[int], out_hw: Sequence[int], kernel_size: IntPair, offset_groups: int = 1, modulated: bool = True
) -> int:
    """FLOPs of the sampling and modulation that are not matmul/conv FLOPs.

    ``FlopCounterMode`` already counts the im2col GEMM, 2 * B * C_out * C_in/groups * K * H_out *
    W_out (the FLOPs of the equivalent ``nn.Conv2d``); add this for the rest.  Convention, the
    arithmetic of the bilinear formula, per sampling point (B * G * K * H_out * W_out): 2 adds for
    the position p0 + p_k + dp_k, 4 for the fractional parts and their complements, 4 multiplies
    for the corner weights and, when modulated, 2 multiplies folding the mask into the row factors;
    per sampled value (B * C_in * K * H_out * W_out): 4 multiplies and 3 adds for the bilinear
    blend.  Index arithmetic, floor and the edge handling are not counted (the counter does not
    count comparisons or elementwise ops anywhere else either).
    """
    kh, kw = _pair(kernel_size, "kernel_size", 1)
    batch, c_in = int(x_shape[0]), int(x_shape[1])
    locations = kh * kw * int(out_hw[0]) * int(out_hw[1])
    per_point = 2 + 4 + 4 + (2 if modulated else 0)
    return batch * offset_groups * locations * per_point + batch * c_in * locations * 7
