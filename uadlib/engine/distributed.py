"""Process-group setup for ``torchrun`` (DistributedDataParallel) and small collective helpers.

``torchrun`` sets ``RANK``, ``LOCAL_RANK``, ``WORLD_SIZE``, ``MASTER_ADDR`` and ``MASTER_PORT``; with
``WORLD_SIZE > 1`` the trainer joins the process group (NCCL on CUDA, gloo on CPU). Nothing here
is a module-level global: the trainer holds a :class:`DistContext`.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import torch
import torch.distributed as dist

T = TypeVar("T")


@dataclass(frozen=True)
class DistContext:
    """Where this process sits: its rank, the world size and its device."""

    rank: int = 0
    local_rank: int = 0
    world_size: int = 1
    device: torch.device = torch.device("cpu")
    owns_group: bool = False  # this context initialised the process group and must destroy it

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @property
    def main(self) -> bool:
        return self.rank == 0


def select_device(device: str | None, local_rank: int = 0) -> torch.device:
    """``None``/``""``: CUDA (``cuda:LOCAL_RANK``) when available, else CPU; ``"0"`` -> ``cuda:0``."""
    if device in (None, ""):
        return torch.device(f"cuda:{local_rank}") if torch.cuda.is_available() else torch.device("cpu")
    text = str(device).strip().lower()
    if text == "cpu":
        return torch.device("cpu")
    if text.isdigit():
        text = f"cuda:{text}"
    try:
        dev = torch.device(text)
    except RuntimeError:
        raise ValueError(f"device {device!r}: not a device (expected cpu, 0, cuda:0 ...)") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device {device!r} requested but CUDA is not available (use device=cpu)")
    if dev.type == "cuda" and dev.index is not None and dev.index >= torch.cuda.device_count():
        raise ValueError(f"device {device!r} requested but only {torch.cuda.device_count()} CUDA device(s) exist")
    return dev


def setup_distributed(device: str | None = None) -> DistContext:
    """Join the process group that ``torchrun`` describes, or return a single-process context."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank, local_rank = int(os.environ.get("RANK", "0")), int(os.environ.get("LOCAL_RANK", "0"))
    if world <= 1:
        return DistContext(device=select_device(device, local_rank))
    if device not in (None, "") and str(device).strip().lower() != "cpu" and torch.cuda.is_available():
        # under torchrun every rank takes its own GPU; an explicit single device would collide
        device = None
    dev = select_device(device, local_rank)
    if dev.type == "cuda":
        torch.cuda.set_device(dev)
    owns = False
    if not dist.is_initialized():
        dist.init_process_group("nccl" if dev.type == "cuda" else "gloo")
        owns = True
    return DistContext(rank=rank, local_rank=local_rank, world_size=world, device=dev, owns_group=owns)


def barrier(ctx: DistContext) -> None:
    if ctx.distributed:
        if ctx.device.type == "cuda":
            dist.barrier(device_ids=[ctx.device.index or 0])
        else:
            dist.barrier()


def broadcast(ctx: DistContext, obj: Any) -> Any:
    """Rank 0's ``obj`` on every rank (plain picklable data)."""
    if not ctx.distributed:
        return obj
    box = [obj]
    dist.broadcast_object_list(box, src=0, device=ctx.device if ctx.device.type == "cuda" else None)
    return box[0]


def any_rank(ctx: DistContext, flag: torch.Tensor) -> torch.Tensor:
    """A boolean tensor that is true on every rank when it is true on any (all-reduce MAX)."""
    if not ctx.distributed:
        return flag
    value = flag.to(torch.int32)
    dist.all_reduce(value, op=dist.ReduceOp.MAX)
    return value.bool()


def main_first(ctx: DistContext, fn: Callable[[], T]) -> T:
    """Run ``fn`` on rank 0, then on the other ranks (e.g. dataset generation or caching)."""
    if ctx.main:
        out = fn()
        barrier(ctx)
        return out
    barrier(ctx)
    return fn()


def cleanup(ctx: DistContext) -> None:
    if ctx.owns_group and dist.is_initialized():
        dist.destroy_process_group()
