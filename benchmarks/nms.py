"""Vectorised greedy NMS against a per-box greedy loop, side by side in one run: the torch NMS of
``uadlib.ops`` (training side) and the numpy NMS of ``uadlib.runtime`` (deployment side).

    python benchmarks/nms.py [--sizes 100 1000 5000] [--repeats 5] [--rotated] [--threads 1]

Two inputs per size N: "clustered" (N candidates jittered around N / 25 objects, like a
detector's raw output, where most boxes are suppressed) and "uniform" (independent random boxes,
where most are kept, the hard case for any greedy NMS). The baseline is the textbook loop: visit
boxes in score order, skip suppressed ones, compute one IoU row against all later boxes per kept
box. All produce identical indices (checked); the reported time is the median of the repeats.
Torch runs single-threaded by default (``--threads``) so that the figure does not depend on how
busy the other cores are.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from uadlib.ops.boxes import box_iou
from uadlib.ops.nms import nms, rotated_nms
from uadlib.ops.obb import pairwise_probiou
from uadlib.ops.polygon import pairwise_polygon_iou
from uadlib.runtime import nms as numpy_nms
from uadlib.runtime import rotated_nms as numpy_rotated_nms


def loop_nms(boxes: torch.Tensor, scores: torch.Tensor, thres: float, iou=box_iou) -> torch.Tensor:
    """Greedy NMS with a Python loop over the boxes (one IoU row per kept box)."""
    order = torch.sort(scores, descending=True, stable=True).indices
    b = boxes[order]
    suppressed = torch.zeros(len(b), dtype=torch.bool)
    keep = []
    for i in range(len(b)):
        if suppressed[i]:
            continue
        keep.append(i)
        if i + 1 < len(b):
            suppressed[i + 1 :] |= iou(b[i : i + 1], b[i + 1 :])[0] > thres
    return order[torch.tensor(keep, dtype=torch.long)]


def make_boxes(n: int, kind: str, rotated: bool, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    if kind == "clustered":
        centres = torch.rand(max(n // 25, 1), 2, generator=g) * 600
        sizes = torch.rand(len(centres), 2, generator=g) * 80 + 10
        pick = torch.randint(0, len(centres), (n,), generator=g)
        xy = centres[pick] + torch.randn(n, 2, generator=g) * 4
        wh = sizes[pick] * (1 + 0.1 * torch.randn(n, 2, generator=g)).clamp(min=0.5)
    else:
        xy = torch.rand(n, 2, generator=g) * 1000
        wh = torch.rand(n, 2, generator=g) * 60 + 4
    scores = torch.rand(n, generator=g)
    if rotated:
        return torch.cat((xy, wh, torch.rand(n, 1, generator=g) * 3.14), 1), scores
    return torch.cat((xy - wh / 2, xy + wh / 2), 1), scores


def timed(repeats: int, fn, *args, **kwargs):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def run(sizes, repeats: int, rotated: bool) -> None:
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, median of {repeats}")
    cases = [("xyxy", None, box_iou)]
    if rotated:
        cases += [("probiou", "probiou", pairwise_probiou), ("polygon", "polygon", pairwise_polygon_iou)]
    print(
        f"{'iou':>8} {'input':>10} {'N':>6} {'kept':>6} {'loop ms':>9} {'torch ms':>9} {'speed-up':>9} "
        f"{'numpy ms':>9} {'speed-up':>9}"
    )
    for name, kind_arg, iou in cases:
        for kind in ("clustered", "uniform"):
            for n in sizes:
                boxes, scores = make_boxes(n, kind, kind_arg is not None)
                t_loop, ref = timed(repeats, loop_nms, boxes, scores, 0.5, iou)
                b_np, s_np = boxes.numpy(), scores.numpy()
                if kind_arg is None:
                    t_fast, got = timed(repeats, nms, boxes, scores, 0.5)
                    t_np, got_np = timed(repeats, numpy_nms, b_np, s_np, 0.5)
                else:
                    t_fast, got = timed(repeats, rotated_nms, boxes, scores, 0.5, iou=kind_arg)
                    t_np, got_np = timed(repeats, numpy_rotated_nms, b_np, s_np, 0.5, iou=kind_arg)
                assert torch.equal(ref, got), f"torch results differ for {name} {kind} N={n}"
                assert (ref.numpy() == got_np).all(), f"numpy results differ for {name} {kind} N={n}"
                print(
                    f"{name:>8} {kind:>10} {n:>6} {len(got):>6} {t_loop * 1e3:>9.2f} {t_fast * 1e3:>9.2f} "
                    f"{t_loop / t_fast:>8.1f}x {t_np * 1e3:>9.2f} {t_loop / t_np:>8.1f}x"
                )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 5000])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rotated", action="store_true", help="also ProbIoU and polygon rotated NMS")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    run(args.sizes, args.repeats, args.rotated)


if __name__ == "__main__":
    main()
