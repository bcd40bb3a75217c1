"""CPU latency of every zoo config at 640 px (batch 1, eval, BN folded), and its ratio to yolov8n.

    python benchmarks/latency.py [--imgsz 640] [--threads 2] [--runs 10] [--configs a.yaml b.yaml]
                                 [--clock wall|cpu] [--floor] [--channels-last]

All models are measured in one run, interleaved round by round so that a change in machine load
hits every model alike; the figure per model is the median over rounds (the minimum is printed
too: on a shared machine it is the steadier estimate).  ``--clock cpu`` times process CPU time,
which ignores time the process spends descheduled (meaningful with ``--threads 1`` only).

``--floor`` adds, for every config with deformable convolutions, the same model with each
deformable conv replaced by a plain convolution with the same weights (offset/mask predictors
still run): the latency the model would have if the deformable sampling cost nothing beyond the
plain convolution, i.e. the structural floor of the layer list.  ``--channels-last`` converts every
model and the input to channels-last memory format (the same for all models).
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import torch
import torch.nn.functional as F
from torch import nn

from uadlib import build_model
from uadlib.models.zoo import zoo_files
from uadlib.nn.dcn import DeformConv2d, ModulatedDeformConv2d

DEFAULT_NC = {"obb": 5}
BASELINE = "yolov8n.yaml"


class PlainConvStandIn(nn.Module):
    """Diagnostic only: a deformable conv's weights applied as a plain convolution (offsets ignored)."""

    def __init__(self, deform: ModulatedDeformConv2d | DeformConv2d):
        super().__init__()
        self.deform = deform

    def forward(self, x: torch.Tensor, offset: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        d = self.deform
        return F.conv2d(x, d.weight, d.bias, d.stride, d.padding, d.dilation, d.groups)


def with_plain_convs(model: nn.Module) -> nn.Module | None:
    """A copy of ``model`` with every deformable conv swapped for :class:`PlainConvStandIn`; None if it has none."""
    work = copy.deepcopy(model)
    swapped = 0
    for parent in list(work.modules()):
        for name, child in list(parent.named_children()):
            if isinstance(child, ModulatedDeformConv2d | DeformConv2d):
                setattr(parent, name, PlainConvStandIn(child))
                swapped += 1
    return work if swapped else None


# Base files with several scales are timed at the scale the papers compare against.
SCALED = {
    "yolov8.yaml": None,
    "yolov8-p2.yaml": "yolov8n-p2.yaml",
    "yolov8-obb.yaml": "yolov8n-obb.yaml",
    "yolov5.yaml": "yolov5s.yaml",
}


def zoo_models(names: list[str] | None, floor: bool = False) -> dict[str, nn.Module]:
    files = names or [SCALED.get(name, name) for name in zoo_files()]
    files = [BASELINE] + [f for f in files if f and f != BASELINE]
    models = {}
    for f in files:
        nc = DEFAULT_NC["obb"] if "obb" in f else 1
        models[f] = build_model(f, nc=nc).eval().fuse()
        plain = with_plain_convs(models[f]) if floor else None
        if plain is not None:
            models[f"{f} [dcn as conv]"] = plain
    return models


def measure(models: dict[str, nn.Module], x: torch.Tensor, runs: int, clock) -> dict[str, list[float]]:
    """Milliseconds per forward of every model, interleaved round by round after one warm-up call each."""
    for m in models.values():
        m(x)
    times: dict[str, list[float]] = {k: [] for k in models}
    for _ in range(runs):
        for name, m in models.items():
            t0 = clock()
            m(x)
            times[name].append((clock() - t0) * 1e3)
    return times


@torch.inference_mode()
def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--imgsz", type=int, default=640)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--configs", nargs="*", default=None)
    ap.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="wall: latency; cpu: process CPU time (robust on a shared machine with --threads 1)",
    )
    ap.add_argument("--floor", action="store_true", help="also time deformable models with plain convs instead")
    ap.add_argument("--channels-last", action="store_true", help="run every model and the input in channels-last")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    models = zoo_models(args.configs, args.floor)
    x = torch.rand(1, 3, args.imgsz, args.imgsz)
    if args.channels_last:
        x = x.contiguous(memory_format=torch.channels_last)
        models = {k: m.to(memory_format=torch.channels_last) for k, m in models.items()}
    clock = time.perf_counter if args.clock == "wall" else time.process_time
    times = measure(models, x, args.runs, clock)
    base, base_min = statistics.median(times[BASELINE]), min(times[BASELINE])
    print(
        f"CPU latency @ {args.imgsz}, batch 1, {args.threads} threads, {args.clock} clock, {args.runs} interleaved "
        f"rounds{', channels-last' if args.channels_last else ''} (torch {torch.__version__})"
    )
    print(f"{'config':44s} {'median ms':>10s} {'x yolov8n':>10s} {'min ms':>8s} {'x yolov8n':>10s}")
    for name, ts in times.items():
        ms, low = statistics.median(ts), min(ts)
        print(f"{name:44s} {ms:10.1f} {ms / base:10.2f} {low:8.1f} {low / base_min:10.2f}")


if __name__ == "__main__":
    main()
