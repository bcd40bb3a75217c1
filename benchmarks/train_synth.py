"""Train yolov8n and UAD-YOLOv8 on the synthetic UAD set (CPU, 320 px) and compare them side by side.

    python benchmarks/train_synth.py                       # defaults: ~10-15 min on 2 free CPU cores
    python benchmarks/train_synth.py --epochs 30 --n-train 500 --n-val 100
    python benchmarks/train_synth.py --models yolov8n.yaml --epochs 2   # a quick look
    python benchmarks/train_synth.py --sweep               # the automatic threads/workers against the others

Both models train with the same recipe, data, seed and thread count in one process, one after the
other, through ``uadlib.engine.train``: paper 000's settings (SGD, lr0 0.01, momentum 0.937,
weight decay 5e-4, batch 8) with a one-epoch warm-up, an optimizer step per batch (nbs = batch)
and the paper's single ``obstacle`` class (``--classes 4`` keeps pole/tree/car/person). It prints
per model: training images/s (the training loop only, data loading included; validation excluded),
the final epoch's mAP50 and mAP50-95 (EMA weights, the in-house validator on the val split), and
the throughput ratio. A few epochs on CPU are far too short for the accuracy the paper reports
(hundreds of epochs on GPUs); the point is the pipeline end to end and the relative speed.
On a shared machine timings move with the load: compare the ratio, and rerun on a quiet machine.

``--sweep`` measures what the trainer's automatic choice of intra-op threads and loader workers
(the ``threads`` and ``workers`` keys left at their defaults) is worth: the first model trains
``--sweep-epochs`` epochs (no validation) with the defaults and with every setting of threads 1 to
the usable cores x workers 0, 1, 2, two passes in opposite orders so that a drift in machine load
hits all settings alike; each setting's speed is the mean over the passes of its last epoch's
training images/s, and the script prints the default's speed as a fraction of the best setting's.
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

import torch

from uadlib.data.synth import default_dataset, default_root
from uadlib.engine import train
from uadlib.models import load_model
from uadlib.profile import count_params


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--models", nargs="+", default=["yolov8n.yaml", "uad-yolov8-v4.yaml"])
    p.add_argument("--epochs", type=int, default=6)
    p.add_argument("--n-train", type=int, default=200, help="synthetic training images (default set: 200)")
    p.add_argument("--n-val", type=int, default=50)
    p.add_argument("--imgsz", type=int, default=320)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--workers", type=int, default=1, help="data-loading processes (they share the CPU with training)")
    p.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's choice)")
    p.add_argument("--classes", type=int, choices=(1, 4), default=1, help="1: one 'obstacle' class as paper 000")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--project", default=None, help="where the runs go (default: a temporary folder)")
    p.add_argument("--sweep", action="store_true", help="time the automatic threads/workers against every setting")
    p.add_argument("--sweep-epochs", type=int, default=2, help="epochs per setting in --sweep (the last is timed)")
    return p.parse_args()


def run_one(model: str, data: Path, args: argparse.Namespace, project: str, **keys) -> dict:
    """Train ``model`` with the benchmark's recipe (``keys`` add or replace training keys)."""
    t0 = time.perf_counter()
    run = train(
        {
            "model": model,
            "data": str(data),
            "imgsz": args.imgsz,
            "epochs": args.epochs,
            "batch": args.batch,
            "nbs": args.batch,
            "warmup_epochs": 1.0,
            "close_mosaic": max(1, args.epochs // 5),
            "workers": args.workers,
            "single_cls": args.classes == 1,
            "seed": args.seed,
            "deterministic": False,
            "device": "cpu",
            "project": project,
            "name": Path(model).stem,
            "progress": False,
            "verbose": True,
            "plots": False,
            **keys,
        }
    )
    wall = time.perf_counter() - t0
    with open(run / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    train_s = sum(float(r["time/train"]) for r in rows)
    images = sum(float(r["speed/train_images_per_s"]) * float(r["time/train"]) for r in rows)
    last = rows[-1]
    return {
        "model": model,
        "run": run,
        "wall_s": wall,
        "train_s": train_s,
        "ips": images / train_s,
        "last_ips": float(last["speed/train_images_per_s"]),
        "map50": float(last.get("metrics/mAP50") or "nan"),
        "map50_95": float(last.get("metrics/mAP50-95") or "nan"),
    }


def sweep(data: Path, args: argparse.Namespace, project: str) -> None:
    """The automatic threads/workers against every setting (see the module docstring)."""
    from uadlib.engine.data_setup import usable_cores

    settings: list[dict] = [{}]  # the defaults: the trainer decides
    settings += [{"threads": t, "workers": w} for t in range(1, usable_cores() + 1) for w in (0, 1, 2)]
    speeds: dict[int, list[float]] = {i: [] for i in range(len(settings))}
    for pass_ in range(2):
        order = range(len(settings)) if pass_ == 0 else reversed(range(len(settings)))
        for i in order:
            keys = {"epochs": args.sweep_epochs, "close_mosaic": 0, "val": False, **settings[i]}
            keys.setdefault("workers", 8)  # the trainer's default (capped by the CPU count)
            r = run_one(args.models[0], data, args, project, name=f"sweep{pass_}-{i}", **keys)
            speeds[i].append(r["last_ips"])
            print(f"pass {pass_ + 1}: {_label(settings[i])}: {r['last_ips']:.2f} images/s", flush=True)
    mean = {i: sum(v) / len(v) for i, v in speeds.items()}
    best = max(mean, key=mean.__getitem__)
    print(f"\n{args.models[0]}, {args.imgsz} px, batch {args.batch}, last of {args.sweep_epochs} epochs, 2 passes")
    print(f"{'setting':<28}{'images/s':>10}{'of best':>9}")
    for i, v in mean.items():
        print(f"{_label(settings[i]):<28}{v:>10.2f}{v / mean[best]:>9.2f}")
    print(f"default / best ({_label(settings[best])}): {mean[0] / mean[best]:.2f}")


def _label(keys: dict) -> str:
    return "default (automatic)" if not keys else f"threads {keys['threads']}, workers {keys['workers']}"


def main() -> None:
    args = parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    spec = {"n_train": args.n_train, "n_val": args.n_val, "imgsz": args.imgsz, "seed": args.seed}
    if spec == {"n_train": 200, "n_val": 50, "imgsz": 320, "seed": 0}:
        data = default_dataset("uad")  # the default set, shared with `uad-train`
    else:  # another size gets its own folder, so the default set is not regenerated
        root = default_root("uad").with_name("synth-uad-{n_train}-{n_val}-{imgsz}-{seed}".format(**spec))
        data = default_dataset("uad", root=root, **spec)
    project = args.project or tempfile.mkdtemp(prefix="uad-train-bench-")
    if args.sweep:
        return sweep(data, args, project)
    print(
        f"data {data}; {args.epochs} epochs at {args.imgsz} px, batch {args.batch}, "
        f"{torch.get_num_threads()} torch threads, {args.workers} loader workers; runs in {project}"
    )
    results = []
    for m in args.models:
        results.append(run_one(m, data, args, project))
    print(f"\n{'model':<22}{'params':>11}{'train img/s':>13}{'mAP50':>9}{'mAP50-95':>10}{'wall s':>9}")
    for r in results:
        n = count_params(load_model(r["run"] / "weights" / "last.pt"))
        print(f"{r['model']:<22}{n:>11,}{r['ips']:>13.2f}{r['map50']:>9.4f}{r['map50_95']:>10.4f}{r['wall_s']:>9.0f}")
    if len(results) > 1:
        base = results[0]
        for r in results[1:]:
            print(f"throughput {r['model']} / {base['model']}: {r['ips'] / base['ips']:.2f}")


if __name__ == "__main__":
    main()
