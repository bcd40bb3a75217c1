"""GFLOPs in two labelled conventions.

* ``all operators``: every aten op the forward pass executes is counted (via a dispatch mode):
  matrix multiplications and convolutions with PyTorch's own formulas (2 x MACs), point-wise
  ops at one FLOP per output element, reductions and soft-max per input element, pooling at
  k^2 per output element, and pure data movement (views, copies, gathers, concatenation) at zero.
  So the deformable convolution's bilinear sampling and modulation are counted, as are the
  activations and residual additions.
* ``conv/linear modules``: 2 x MACs of ``nn.Conv2d`` and ``nn.Linear`` modules only, the
  convention of the source papers' counters; it misses any operator that is not such a module
  (the deformable convolution among them), which is why a paper can report fewer GFLOPs for a
  model with deformable convolutions than for its plain baseline.
"""

from __future__ import annotations

import math
from collections import Counter

import torch
from torch import nn
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils.flop_counter import FlopCounterMode, flop_registry

_ZERO = {
    "view",
    "_unsafe_view",
    "reshape",
    "permute",
    "transpose",
    "t",
    "expand",
    "unsqueeze",
    "squeeze",
    "select",
    "slice",
    "split",
    "split_with_sizes",
    "chunk",
    "unbind",
    "cat",
    "stack",
    "clone",
    "copy",
    "_to_copy",
    "contiguous",
    "detach",
    "alias",
    "lift_fresh",
    "index",
    "index_select",
    "gather",
    "index_put",
    "scatter",
    "masked_select",
    "nonzero",
    "flip",
    "roll",
    "repeat",
    "constant_pad_nd",
    "zeros",
    "zeros_like",
    "ones",
    "ones_like",
    "empty",
    "empty_like",
    "empty_strided",
    "full",
    "full_like",
    "fill",
    "arange",
    "linspace",
    "new_zeros",
    "new_ones",
    "new_empty",
    "new_full",
    "scalar_tensor",
    "upsample_nearest2d",
    "_upsample_nearest_exact2d",
    "pixel_shuffle",
    "pixel_unshuffle",
    "as_strided",
    "unfold",
    "im2col",
    "col2im",
    "topk",
    "sort",
    "argsort",
    "max_pool2d_with_indices_backward",
    "where_self",
    "lt",
    "le",
    "gt",
    "ge",
    "eq",
    "ne",
    "logical_and",
    "logical_or",
    "logical_not",
    "bitwise_and",
    "bitwise_or",
    "floor",
    "ceil",
    "trunc",
    "round",
    "sign",
    "_local_scalar_dense",
    "item",
    "is_nonzero",
    "sym_size",
    "sym_stride",
    "resize",
    "set",
    "_reshape_alias",
    "diagonal",
    "narrow",
    "tril",
    "triu",
}
_PER_INPUT = {
    "sum": 1,
    "mean": 1,
    "amax": 1,
    "amin": 1,
    "max": 1,
    "min": 1,
    "prod": 1,
    "var": 2,
    "std": 2,
    "norm": 2,
    "logsumexp": 3,
    "_softmax": 3,
    "softmax": 3,
    "_log_softmax": 3,
    "log_softmax": 3,
    "adaptive_avg_pool2d": 1,
    "_adaptive_avg_pool2d": 1,
    "adaptive_max_pool2d": 1,
}
_PER_OUTPUT = {
    "native_batch_norm": 2,
    "_native_batch_norm_legit": 2,
    "_native_batch_norm_legit_no_training": 2,
    "grid_sampler_2d": 7,
    "upsample_bilinear2d": 7,
    "addcmul": 2,
    "addcdiv": 2,
    "lerp": 2,
    "native_layer_norm": 5,
    "native_group_norm": 5,
}


def _numel(x) -> int:
    if isinstance(x, torch.Tensor):
        return x.numel()
    if isinstance(x, list | tuple):
        return next((t.numel() for t in x if isinstance(t, torch.Tensor)), 0)
    return 0


def _embedding_bag_flops(name: str, args, out) -> int | None:
    """Weighted bag sums (the deformable conv's gather-and-blend): a multiply and an add per gathered value."""
    if name not in ("_embedding_bag", "_embedding_bag_forward_only", "embedding_bag"):
        return None
    table, indices = args[0], args[1]
    weighted = len(args) > 6 and isinstance(args[6], torch.Tensor)
    bags = _numel(out) // table.shape[1]
    per_value = 2 if weighted else 1
    return table.shape[1] * (per_value * indices.numel() - bags)


def _pool_flops(name: str, args, out) -> int | None:
    if name in ("max_pool2d_with_indices", "max_pool2d", "avg_pool2d"):
        k = args[1] if len(args) > 1 else 1
        k = k if isinstance(k, list | tuple) else [k, k]
        return _numel(out) * math.prod(k if len(k) == 2 else [k[0], k[0]])
    return None


class _OtherOpCounter(TorchDispatchMode):
    """Counts the ops FlopCounterMode has no formula for (see module docstring)."""

    def __init__(self) -> None:
        super().__init__()
        self.flops = 0
        self.fallback: Counter = Counter()

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        out = func(*args, **(kwargs or {}))
        if func.overloadpacket in flop_registry:
            return out
        name = func.overloadpacket.__name__.removesuffix("_")
        if name in _ZERO:
            return out
        special = _pool_flops(name, args, out)
        if special is None:
            special = _embedding_bag_flops(name, args, out)
        if special is not None:
            self.flops += special
        elif name in _PER_INPUT:
            self.flops += _PER_INPUT[name] * _numel(args[0] if args else out)
        elif name in _PER_OUTPUT:
            self.flops += _PER_OUTPUT[name] * _numel(out)
        else:  # point-wise arithmetic and anything unlisted: one FLOP per output element
            self.flops += _numel(out)
            self.fallback[name] += 1
        return out


def _dummy_input(model: nn.Module, imgsz, batch: int) -> torch.Tensor:
    h, w = (imgsz, imgsz) if isinstance(imgsz, int) else imgsz
    p = next(model.parameters())
    ch = getattr(model, "yaml", {}).get("ch", 3) if hasattr(model, "yaml") else 3
    return torch.zeros(batch, ch, h, w, dtype=p.dtype, device=p.device)


@torch.no_grad()
def count_flops_all(model: nn.Module, imgsz=640, batch: int = 1) -> dict:
    """All-operator FLOPs of one forward pass; returns totals and a breakdown."""
    x = _dummy_input(model, imgsz, batch)
    mm = FlopCounterMode(display=False)
    other = _OtherOpCounter()
    with mm, other:
        model(x)
    matmul = mm.get_total_flops()
    return {
        "gflops": (matmul + other.flops) / 1e9,
        "gflops_matmul_conv": matmul / 1e9,
        "gflops_other": other.flops / 1e9,
        "pointwise_ops": dict(other.fallback),
    }


@torch.no_grad()
def count_flops_conv_modules(model: nn.Module, imgsz=640, batch: int = 1) -> float:
    """GFLOPs of convolution (nn.Conv2d, nn.ConvTranspose2d) and nn.Linear modules only (2 x MACs, bias ignored)."""
    total = 0

    def hook(m, inp, out):
        nonlocal total
        if isinstance(m, nn.Conv2d):
            total += 2 * out.numel() * (m.in_channels // m.groups) * math.prod(m.kernel_size)
        elif isinstance(m, nn.ConvTranspose2d):  # every input element meets C_out / groups kernels
            total += 2 * inp[0].numel() * (m.out_channels // m.groups) * math.prod(m.kernel_size)
        else:
            total += 2 * out.numel() * m.in_features

    counted = nn.Conv2d | nn.ConvTranspose2d | nn.Linear
    handles = [m.register_forward_hook(hook) for m in model.modules() if isinstance(m, counted)]
    try:
        model(_dummy_input(model, imgsz, batch))
    finally:
        for h in handles:
            h.remove()
    return total / 1e9
