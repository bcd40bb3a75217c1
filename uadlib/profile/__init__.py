"""Counting: parameters, model size, GFLOPs (two labelled conventions) and latency."""

from __future__ import annotations

import copy
import io

import torch
from torch import nn

from uadlib.profile.flops import count_flops_all, count_flops_conv_modules
from uadlib.profile.latency import measure_latency


def count_params(model: nn.Module, trainable_only: bool = False) -> int:
    return sum(p.numel() for p in model.parameters() if p.requires_grad or not trainable_only)


def model_size_mb(model: nn.Module, dtype: torch.dtype = torch.float16) -> float:
    """Size in MB (10^6 bytes) of the serialized state dict with floating tensors cast to ``dtype``."""
    state = {k: (v.to(dtype) if v.is_floating_point() else v) for k, v in model.state_dict().items()}
    buf = io.BytesIO()
    torch.save(state, buf)
    return buf.tell() / 1e6


def profile(
    model: nn.Module,
    imgsz=640,
    batch: int = 1,
    fuse: bool = True,
    latency: bool = False,
    threads: int | None = None,
    runs: int = 20,
) -> dict:
    """Parameters, size and GFLOPs of ``model`` at ``imgsz`` (batch 1 by default).

    Counting runs on a copy in eval mode; ``fuse`` folds BatchNorm first (what deployment runs),
    which changes only the all-operator count. Returns ``params``, ``gflops`` (all operators),
    ``gflops_conv`` (conv/linear modules only, the papers' convention), ``size_mb_fp16``,
    ``size_mb_fp32``, the all-operator breakdown, and ``latency_ms`` when ``latency`` is set.
    """
    params = count_params(model)
    size16, size32 = model_size_mb(model, torch.float16), model_size_mb(model, torch.float32)
    work = copy.deepcopy(model).eval()
    gflops_conv = count_flops_conv_modules(work, imgsz, batch)
    fuse_bn = getattr(work, "fuse", None)
    if fuse and callable(fuse_bn):
        fuse_bn()
    flops = count_flops_all(work, imgsz, batch)
    result = {
        "params": params,
        "gflops": flops["gflops"],
        "gflops_conv": gflops_conv,
        "size_mb_fp16": size16,
        "size_mb_fp32": size32,
        "imgsz": imgsz,
        "batch": batch,
        "gflops_matmul_conv": flops["gflops_matmul_conv"],
        "gflops_other": flops["gflops_other"],
    }
    if latency:
        result["latency_ms"] = measure_latency(work, imgsz, batch, threads=threads, runs=runs, fuse=False)
    return result


__all__ = ["count_flops_all", "count_flops_conv_modules", "count_params", "measure_latency", "model_size_mb", "profile"]
