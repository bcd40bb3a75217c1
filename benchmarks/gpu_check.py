"""GPU check: a few AMP training steps of yolov8n and UAD-YOLOv8 at 640 px, batch 16; images/s and peak memory.

    python benchmarks/gpu_check.py [--steps 10] [--batch 16] [--imgsz 640]

Without CUDA it says so and exits 0. With CUDA it

1. trains yolov8n for one short epoch through ``uadlib.engine.train`` (AMP, EMA, validation,
   checkpoints) on a small synthetic UAD set at 640 px, and checks the run (finite losses, an AMP
   grad scaler in last.pt);
2. for each model, builds the trainer on the same data, takes one loaded batch and times
   ``--steps`` optimizer steps through the trainer's own step code (forward under autocast,
   float32 loss, scaled backward, unscale, clipping, the non-finite guard, optimizer, EMA) after
   3 warm-up steps, with ``torch.cuda.synchronize`` around the timed block; prints images/s and
   the peak allocated memory. Data loading is excluded there; the loader's own rate is printed
   separately.
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
import time
from pathlib import Path

import torch


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--models", nargs="+", default=["yolov8n.yaml", "uad-yolov8-v4.yaml"])
    p.add_argument("--imgsz", type=int, default=640)
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--workers", type=int, default=4)
    return p.parse_args()


def base_cfg(data: Path, project: str, args: argparse.Namespace, model: str) -> dict:
    return {
        "model": model,
        "data": str(data),
        "imgsz": args.imgsz,
        "batch": args.batch,
        "nbs": args.batch,
        "epochs": 1,
        "amp": True,
        "device": "0",
        "workers": args.workers,
        "deterministic": False,
        "warmup_epochs": 0,
        "project": project,
        "name": Path(model).stem,
        "progress": False,
        "verbose": False,
        "plots": False,
    }


def trainer_run(data: Path, project: str, args: argparse.Namespace) -> None:
    from uadlib.engine import train

    run = train({**base_cfg(data, project, args, "yolov8n.yaml"), "name": "e2e"})
    with open(run / "results.csv", newline="") as f:
        row = list(csv.DictReader(f))[-1]
    st = torch.load(run / "weights" / "last.pt", weights_only=True)["train_state"]
    losses = [float(v) for k, v in row.items() if k.startswith("train/")]
    ok = all(v == v and abs(v) < 1e4 for v in losses) and st["scaler"] is not None
    print(
        f"trainer, 1 epoch yolov8n AMP: {'OK' if ok else 'FAILED'}; losses {[round(v, 4) for v in losses]}, "
        f"mAP50 {float(row['metrics/mAP50']):.4f}, {float(row['speed/train_images_per_s']):.1f} img/s "
        f"with loading, skipped steps {row['skipped_steps']}"
    )
    if not ok:
        sys.exit(1)


def time_steps(model: str, data: Path, project: str, args: argparse.Namespace) -> dict:
    from uadlib.engine import Trainer
    from uadlib.engine.loop import EpochLoop

    tr = Trainer(base_cfg(data, project, args, model), {"val": False}).setup()
    torch.backends.cudnn.benchmark = True
    t0 = time.perf_counter()
    n_loaded = 0
    batch = None
    for b in tr.train_loader:
        batch = batch or b
        n_loaded += len(b["img"])
    loader_ips = n_loaded / (time.perf_counter() - t0)
    loop = EpochLoop(tr)
    tr.train_model.train()

    def step(i: int) -> None:
        loss, _ = loop._forward_backward(batch, sync=True)
        loop._step(~torch.isfinite(loss), 0, i)

    for i in range(3):
        step(i)
    torch.cuda.synchronize()
    torch.cuda.reset_peak_memory_stats()
    t0 = time.perf_counter()
    for i in range(args.steps):
        step(i)
    torch.cuda.synchronize()
    seconds = time.perf_counter() - t0
    return {
        "model": model,
        "ips": args.batch * args.steps / seconds,
        "ms_step": 1e3 * seconds / args.steps,
        "peak_gib": torch.cuda.max_memory_allocated() / 2**30,
        "loader_ips": loader_ips,
        "skipped": tr.guard.skipped,
    }


def main() -> int:
    args = parse_args()
    if not torch.cuda.is_available():
        print("gpu_check: CUDA is not available; the GPU check was not run.")
        return 0
    from uadlib.data.synth import make_uad_dataset

    print(f"device: {torch.cuda.get_device_name(0)}, torch {torch.__version__}")
    project = tempfile.mkdtemp(prefix="uad-gpu-check-")
    data = make_uad_dataset(
        Path(project) / "data", n_train=2 * args.batch, n_val=args.batch, imgsz=args.imgsz, merge_classes=True
    )
    trainer_run(data, project, args)
    results = [time_steps(m, data, project, args) for m in args.models]
    print(f"\nAMP training steps at {args.imgsz} px, batch {args.batch}, {args.steps} timed steps (3 warm-up):")
    print(f"{'model':<22}{'img/s':>9}{'ms/step':>10}{'peak GiB':>10}{'loader img/s':>14}{'skipped':>9}")
    for r in results:
        print(
            f"{r['model']:<22}{r['ips']:>9.1f}{r['ms_step']:>10.1f}{r['peak_gib']:>10.2f}{r['loader_ips']:>14.1f}"
            f"{r['skipped']:>9}"
        )
    if len(results) > 1:
        print(f"throughput {results[1]['model']} / {results[0]['model']}: {results[1]['ips'] / results[0]['ips']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
