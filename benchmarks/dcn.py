"""Deformable conv (DCNv2) vs nn.Conv2d of the same shape, for each sampling strategy.

Shapes are the 3x3 c -> c convs of the UAD-YOLOv8 C2f-DCNv2 bottlenecks at 640 px input.  Every
timing of one shape is interleaved (conv, inference, im2col, grid_sample, conv, ...) and the median
is kept, so the ratios compare runs made under the same machine load.  Forward columns: "infer" is
the default inference path (no autograd: expanded-image gather + strided conv), "im2col" the
forward of the differentiable gather (embedding_bag im2col + GEMM, the inference path before the
fast path existed), "grid" the grid_sample strategy.

    python benchmarks/dcn.py [--quick] [--threads N] [--batches 1 8] [--clock wall|cpu] [--forward-only]
    python benchmarks/dcn.py --v4 [--imgsz 320 640] [--rounds 15] [--out-dir DIR]

``--v4``: the deployment side instead (benchmarks/dcn_v4.py): V4 exported with each deformable-conv
ONNX form against yolov8n-p2, in onnxruntime and (where installed) OpenVINO, fp32, one thread, one
interleaved run, with the deformable convs' share of V4's time and each form's parity.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable

import torch

from uadlib.nn import dcn
from uadlib.nn.dcn import _GATHER_TRAIN_CHANNELS, ModulatedDeformConv2d

SHAPES = ((8, 320), (16, 160), (32, 80), (64, 40))  # (channels, feature size)
_BUDGET_S = 6.0  # rounds are capped so one shape and mode measures about this long (>= 3 rounds)


def _inputs(batch: int, c: int, size: int, grad: bool) -> tuple[torch.Tensor, ...]:
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(batch, c, size, size, generator=gen)
    offset = torch.randn(batch, 18, size, size, generator=gen)  # offsets of about a pixel
    mask = torch.rand(batch, 9, size, size, generator=gen)
    return tuple(t.requires_grad_(grad) for t in (x, offset, mask))


def _runner(c: int, size: int, batch: int, kind: str, backward: bool) -> Callable[[], None]:
    conv = torch.nn.Conv2d(c, c, 3, padding=1, bias=False)
    sampling = {"conv": "auto", "infer": "gather", "im2col": "gather"}.get(kind, kind)
    dcn_mod = ModulatedDeformConv2d(c, c, 3, padding=1, sampling=sampling)
    x, offset, mask = _inputs(batch, c, size, backward)
    geometry = ((1, 1), (1, 1), (1, 1), 1, 1, (size, size))

    def run() -> None:
        with torch.set_grad_enabled(backward):
            if kind == "conv":
                out = conv(x)
            elif kind == "im2col" and not backward:  # the differentiable gather, forward only
                out = dcn._conv_gather(x, offset, dcn_mod.weight, mask, *geometry)
            else:
                out = dcn_mod(x, offset, mask)
            if backward:
                out.sum().backward()

    return run


def _interleaved(runs: dict[str, Callable[[], None]], reps: int, clock: Callable[[], float]) -> dict[str, float]:
    """Median milliseconds of each runner, measured round-robin after one warm-up call each.

    Slow shapes get fewer rounds (at least 3) so the whole run stays within a few minutes.
    """
    start = clock()
    for run in runs.values():
        run()
    warm_up = clock() - start
    reps = max(3, min(reps, int(_BUDGET_S / max(warm_up, 1e-9))))
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(reps):
        for name, run in runs.items():
            start = clock()
            run()
            times[name].append((clock() - start) * 1e3)
    return {name: statistics.median(t) for name, t in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="3 rounds instead of up to 7")
    parser.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 8])
    parser.add_argument("--forward-only", action="store_true", help="skip the forward + backward columns")
    parser.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="wall: latency; cpu: process CPU time, robust on a shared machine with --threads 1",
    )
    parser.add_argument("--v4", action="store_true", help="V4's export forms against yolov8n-p2 (benchmarks/dcn_v4.py)")
    parser.add_argument("--imgsz", type=int, nargs="+", default=[320, 640], help="--v4: input sizes")
    parser.add_argument("--rounds", type=int, default=15, help="--v4: interleaved rounds")
    parser.add_argument("--out-dir", default=None, help="--v4: keep the exported files here")
    args = parser.parse_args()
    if args.v4:
        from dcn_v4 import report  # benchmarks/ is on sys.path when this file runs as a script

        print("\n".join(report(args.imgsz, args.rounds, args.out_dir)), flush=True)
        return
    clock = time.perf_counter if args.clock == "wall" else time.process_time
    if args.threads:
        torch.set_num_threads(args.threads)
    reps = 3 if args.quick else 7
    print(
        f"torch {torch.__version__}, {platform.machine()}, {torch.get_num_threads()} threads, median of "
        f"3-{reps} interleaved rounds, {args.clock} clock; ms and (x) = ratio to nn.Conv2d of the same shape"
    )
    header = (
        f"{'batch':>5} {'c':>3} {'HxW':>7} | {'conv fwd':>8} {'infer fwd':>14} {'im2col fwd':>14} "
        f"{'grid fwd':>14} | {'conv f+b':>8} {'gather f+b':>15} {'grid f+b':>15}"
    )
    print(header)
    print("-" * len(header))
    fwd_kinds, both_kinds = ("conv", "infer", "im2col", "grid_sample"), ("conv", "gather", "grid_sample")
    summary = []
    for batch in args.batches:
        for c, size in SHAPES:
            fwd = _interleaved({k: _runner(c, size, batch, k, False) for k in fwd_kinds}, reps, clock)
            both = (
                {k: float("nan") for k in both_kinds}
                if args.forward_only
                else _interleaved({k: _runner(c, size, batch, k, True) for k in both_kinds}, reps, clock)
            )
            r_fwd = {k: fwd[k] / fwd["conv"] for k in fwd_kinds}
            r_both = {k: both[k] / both["conv"] for k in both_kinds}
            train_default = "gather" if c >= _GATHER_TRAIN_CHANNELS else "grid_sample"  # sampling="auto"
            summary.append((r_fwd["infer"], r_both[train_default]))
            cells = " ".join(f"{fwd[k]:8.2f} ({r_fwd[k]:4.1f})" for k in fwd_kinds[1:])
            cells_b = " ".join(f"{both[k]:9.2f} ({r_both[k]:4.1f})" for k in both_kinds[1:])
            print(
                f"{batch:>5} {c:>3} {size:>3}x{size:<3} | {fwd['conv']:8.2f} {cells} | {both['conv']:8.2f} {cells_b}",
                flush=True,
            )
    print("infer = the default without autograd (padded-table gather laid out as an expanded image, then a strided")
    print("conv); im2col = the differentiable gather's forward; grid = F.grid_sample im2col (the default when")
    print(
        f"autograd records with < {_GATHER_TRAIN_CHANNELS} channels per offset group, and the ONNX export path).  "
        "f+b = forward + backward."
    )
    worst_fwd, worst_both = max(r[0] for r in summary), max(r[1] for r in summary)
    print(
        f"default strategy, worst ratio to conv: forward {worst_fwd:.1f}x"
        + ("" if args.forward_only else f", forward+backward {worst_both:.1f}x")
    )


if __name__ == "__main__":
    main()
