"""Argument checks and the sampling geometry shared by every strategy of ``deform_conv2d``.

The offset and mask layouts checked here are those of ``torchvision.ops.deform_conv2d`` (see the
package docstring); every error names the argument, the expected shape and the shape given.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

IntPair = int | Sequence[int]


def _pair(value: IntPair, name: str, minimum: int) -> tuple[int, int]:
    pair = (value, value) if isinstance(value, int) else tuple(value)
    if len(pair) != 2 or not all(isinstance(v, int) and v >= minimum for v in pair):
        raise ValueError(f"deform_conv2d: {name} must be an int or a pair of ints >= {minimum}, got {value!r}")
    return pair


def _out_hw(
    in_hw: tuple[int, int],
    kernel: tuple[int, int],
    stride: tuple[int, int],
    padding: tuple[int, int],
    dilation: tuple[int, int],
) -> tuple[int, int]:
    return tuple(  # type: ignore[return-value]
        (n + 2 * p - d * (k - 1) - 1) // s + 1 for n, k, s, p, d in zip(in_hw, kernel, stride, padding, dilation)
    )


def _check_shape(name: str, tensor: Tensor, expected: tuple[int, ...], why: str) -> None:
    if tuple(tensor.shape) != expected:
        raise ValueError(f"deform_conv2d: {name} must have shape {expected} ({why}), got {tuple(tensor.shape)}")


def _validate(
    x: Tensor,
    offset: Tensor,
    weight: Tensor,
    bias: Tensor | None,
    mask: Tensor | None,
    stride: tuple[int, int],
    padding: tuple[int, int],
    dilation: tuple[int, int],
) -> tuple[int, int, tuple[int, int]]:
    """Check every argument; return (groups, offset_groups, (H_out, W_out))."""
    if x.dim() != 4 or weight.dim() != 4:
        raise ValueError(
            f"deform_conv2d: x must be (B, C, H, W) and weight (C_out, C_in/groups, kh, kw), "
            f"got x {tuple(x.shape)} and weight {tuple(weight.shape)}"
        )
    b, c_in, h, w = x.shape
    c_out, c_per_group, kh, kw = weight.shape
    if c_per_group == 0 or c_in % c_per_group or c_out % (c_in // c_per_group):
        raise ValueError(
            f"deform_conv2d: x has {c_in} channels, weight expects {c_per_group} per group "
            f"and has {c_out} outputs; C_in must be a multiple of weight.shape[1] and C_out "
            f"of the group count"
        )
    groups = c_in // c_per_group
    out_hw = _out_hw((h, w), (kh, kw), stride, padding, dilation)
    if min(out_hw) < 1:
        raise ValueError(
            f"deform_conv2d: input {h}x{w} is too small for kernel {kh}x{kw} with padding "
            f"{padding} and dilation {dilation} (output would be {out_hw[0]}x{out_hw[1]})"
        )
    taps = kh * kw
    if offset.dim() != 4 or offset.shape[1] == 0 or offset.shape[1] % (2 * taps):
        raise ValueError(
            f"deform_conv2d: offset must be (B, 2*G*{kh}*{kw}, H_out, W_out) for a {kh}x{kw} "
            f"kernel, got {tuple(offset.shape)}"
        )
    offset_groups = offset.shape[1] // (2 * taps)
    if c_in % offset_groups:
        raise ValueError(
            f"deform_conv2d: {c_in} input channels are not divisible into {offset_groups} "
            f"offset groups (offset has {offset.shape[1]} channels)"
        )
    _check_shape("offset", offset, (b, 2 * offset_groups * taps, *out_hw), "B, 2*G*kh*kw, H_out, W_out")
    if mask is not None:
        _check_shape("mask", mask, (b, offset_groups * taps, *out_hw), "B, G*kh*kw, H_out, W_out")
    if bias is not None:
        _check_shape("bias", bias, (c_out,), "C_out")
    for name, t in (("offset", offset), ("weight", weight), ("mask", mask), ("bias", bias)):
        if t is not None and (t.dtype != x.dtype or t.device != x.device):
            raise ValueError(f"deform_conv2d: {name} is {t.dtype} on {t.device} but x is {x.dtype} on {x.device}")
    return groups, offset_groups, out_hw


def _base_grid(
    out_hw: tuple[int, int],
    kernel: tuple[int, int],
    stride: tuple[int, int],
    padding: tuple[int, int],
    dilation: tuple[int, int],
    like: Tensor,
) -> tuple[Tensor, Tensor]:
    """Undeformed sampling positions p0 + p_k, each (H_out, W_out, 1, K) (broadcast over groups)."""
    (ho, wo), (kh, kw) = out_hw, kernel
    dev, dt = like.device, like.dtype
    oy = torch.arange(ho, device=dev, dtype=dt) * stride[0] - padding[0]
    ox = torch.arange(wo, device=dev, dtype=dt) * stride[1] - padding[1]
    ky = (torch.arange(kh, device=dev, dtype=dt) * dilation[0]).repeat_interleave(kw)
    kx = (torch.arange(kw, device=dev, dtype=dt) * dilation[1]).repeat(kh)
    by = (oy.view(ho, 1, 1, 1) + ky.view(1, 1, 1, -1)).expand(ho, wo, 1, kh * kw)
    bx = (ox.view(1, wo, 1, 1) + kx.view(1, 1, 1, -1)).expand(ho, wo, 1, kh * kw)
    return by, bx
