"""Latency: median wall time of forward passes after warm-up."""

from __future__ import annotations

import copy
import statistics
import time

import torch
from torch import nn


@torch.inference_mode()
def measure_latency(
    model: nn.Module,
    imgsz=640,
    batch: int = 1,
    threads: int | None = None,
    runs: int = 20,
    warmup: int = 3,
    fuse: bool = True,
) -> float:
    """Median milliseconds per forward pass (eval mode; BN folded when ``fuse``; ``threads`` CPU threads)."""
    work = copy.deepcopy(model).eval()
    fuse_bn = getattr(work, "fuse", None)
    if fuse and callable(fuse_bn):
        fuse_bn()
    h, w = (imgsz, imgsz) if isinstance(imgsz, int) else imgsz
    p = next(work.parameters())
    x = torch.rand(batch, 3, h, w, dtype=p.dtype, device=p.device)
    old_threads = torch.get_num_threads()
    if threads:
        torch.set_num_threads(threads)
    try:
        for _ in range(warmup):
            work(x)
        times = []
        for _ in range(runs):
            if p.is_cuda:
                torch.cuda.synchronize()
            t0 = time.perf_counter()
            work(x)
            if p.is_cuda:
                torch.cuda.synchronize()
            times.append((time.perf_counter() - t0) * 1e3)
    finally:
        torch.set_num_threads(old_threads)
    return statistics.median(times)
