"""Time DetectionMetrics on a synthetic validation set (default 5,000 images x 100 detections).

    python benchmarks/metrics.py [--images 5000] [--dets 100] [--gts 20] [--classes 10] [--threads 1]

Each image gets ``--gts`` ground-truth boxes and ``--dets`` detections (noisy copies of ground
truth with 20 % wrong classes, random confidences, sorted by descending confidence as NMS output
is). The script times the ``update`` calls (per-image vectorised matching at the 10 IoU
thresholds, confusion matrix) and ``compute()`` (one sort, cumulative sums and interpolation for
every class, threshold and size bucket) separately, in wall-clock and CPU seconds. Where
pycocotools is importable it also times COCOeval (evaluate + accumulate) on the same data and
prints the ratio; otherwise it says that the comparison was skipped.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from uadlib.metrics import DetectionMetrics


def make_data(n_images: int, n_dets: int, n_gts: int, nc: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    data = []
    for _ in range(n_images):
        xy = rng.uniform(0, 600, (n_gts, 2))
        gt = np.concatenate((xy, xy + rng.uniform(4, 150, (n_gts, 2))), 1).astype(np.float32)
        gt_cls = rng.integers(0, nc, n_gts)
        src = rng.integers(0, n_gts, n_dets)
        pred = gt[src] + rng.normal(0, 5, (n_dets, 4)).astype(np.float32)
        pred[:, 2:] = np.maximum(pred[:, 2:], pred[:, :2] + 1)
        wrong = rng.random(n_dets) < 0.2
        pred_cls = np.where(wrong, rng.integers(0, nc, n_dets), gt_cls[src])
        conf = rng.random(n_dets)
        order = np.argsort(-conf, kind="stable")  # as NMS returns them: descending confidence
        data.append((pred[order], conf[order], pred_cls[order], gt, gt_cls))
    return data


def time_uadlib(data, nc: int):
    """Wall-clock and CPU seconds of the update loop and of compute()."""
    m = DetectionMetrics(nc)
    w0, c0 = time.perf_counter(), time.process_time()
    for image in data:
        m.update(*image)
    w1, c1 = time.perf_counter(), time.process_time()
    r = m.compute()
    w2, c2 = time.perf_counter(), time.process_time()
    return (w1 - w0, c1 - c0), (w2 - w1, c2 - c1), r


def time_pycocotools(data, nc: int):
    """COCOeval on the same boxes; returns seconds for evaluate + accumulate and its AP@[.5:.95]."""
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    images, anns, dets = [], [], []
    for i, (pred, conf, pred_cls, gt, gt_cls) in enumerate(data):
        images.append({"id": i, "width": 800, "height": 800})
        for box, c in zip(gt, gt_cls):
            w, h = float(box[2] - box[0]), float(box[3] - box[1])
            anns.append(
                {
                    "id": len(anns) + 1,
                    "image_id": i,
                    "category_id": int(c),
                    "iscrowd": 0,
                    "bbox": [float(box[0]), float(box[1]), w, h],
                    "area": w * h,
                }
            )
        for box, s, c in zip(pred, conf, pred_cls):
            dets.append(
                {
                    "image_id": i,
                    "category_id": int(c),
                    "score": float(s),
                    "bbox": [float(box[0]), float(box[1]), float(box[2] - box[0]), float(box[3] - box[1])],
                }
            )
    gt_api = COCO()
    gt_api.dataset = {"images": images, "annotations": anns, "categories": [{"id": c} for c in range(nc)]}
    gt_api.createIndex()
    dt_api = gt_api.loadRes(dets)
    ev = COCOeval(gt_api, dt_api, "bbox")
    ev.params.maxDets = [1, 10, max(100, max(len(d[0]) for d in data))]
    t0 = time.perf_counter()
    ev.evaluate()
    ev.accumulate()
    elapsed = time.perf_counter() - t0
    ev.summarize()
    return elapsed, float(ev.stats[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", type=int, default=5000)
    parser.add_argument("--dets", type=int, default=100)
    parser.add_argument("--gts", type=int, default=20)
    parser.add_argument("--classes", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    data = make_data(args.images, args.dets, args.gts, args.classes)
    (t_update, c_update), (t_compute, c_compute), r = time_uadlib(data, args.classes)
    n_det = args.images * args.dets
    print(
        f"{args.images} images x {args.dets} detections ({n_det} detections, {args.images * args.gts} "
        f"ground truth, {args.classes} classes), torch threads {args.threads}"
    )
    print(
        f"uadlib DetectionMetrics (wall / CPU seconds): update {t_update:.2f} / {c_update:.2f} s "
        f"({t_update / args.images * 1e3:.3f} ms/image wall), compute {t_compute:.2f} / {c_compute:.2f} s, "
        f"total {t_update + t_compute:.2f} / {c_update + c_compute:.2f} s"
    )
    print(f"  mAP50 {r['map50']:.4f}  mAP50-95 {r['map50_95']:.4f}  P {r['mp']:.4f}  R {r['mr']:.4f}")
    try:
        import pycocotools  # noqa: F401
    except ImportError:
        print("pycocotools not importable: comparison skipped")
        return
    t_coco, ap_coco = time_pycocotools(data, args.classes)
    print(
        f"pycocotools COCOeval evaluate+accumulate: {t_coco:.2f} s (AP@[.5:.95] {ap_coco:.4f}); "
        f"ratio pycocotools / uadlib total = {t_coco / (t_update + t_compute):.1f}x"
    )


if __name__ == "__main__":
    main()
