"""Validation: run a detector over a dataloader, apply NMS, accumulate the in-house metrics.

Predictions and ground truth are compared in the original images' pixels (the letterbox of each
sample is undone), so size-bucketed APs refer to real object sizes. The model may be a torch
detector or any callable with the same eval-mode output (e.g. :class:`OnnxDetector`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from uadlib.core.log import get_logger
from uadlib.metrics import DetectionMetrics, OBBMetrics
from uadlib.metrics.report import format_coco_table, format_table
from uadlib.ops.end2end import postprocessor
from uadlib.ops.nms import non_max_suppression, non_max_suppression_obb

LOG = get_logger(__name__)


class ClassCountMismatch(ValueError):
    """The data's class count differs from the model's (and the evaluation is not single-class)."""

    def __init__(self, model_nc: int, data_nc: int, model_label: str = "the model", data_label: str = "the data"):
        self.model_nc, self.data_nc = int(model_nc), int(data_nc)
        super().__init__(f"{model_label} predicts {_classes(model_nc)} but {data_label} has {_classes(data_nc)}")


def _classes(n: int) -> str:
    return f"{n} class" if n == 1 else f"{n} classes"


def check_class_count(
    model_nc: int, data_nc: int, single_cls: bool = False, model_label: str = "the model", data_label: str = "the data"
) -> None:
    """Raise :class:`ClassCountMismatch` unless the data's classes are the model's.

    A single-class evaluation fits any model: its predictions count as one class, like the data's
    ground truth. Anything else would compare class ids that mean different things, or drop ground
    truth whose id the model cannot predict.
    """
    if not single_cls and int(model_nc) != int(data_nc):
        raise ClassCountMismatch(model_nc, data_nc, model_label, data_label)


VAL_PROTOCOLS = ("yolo", "coco", "both")


def fitness(results: dict) -> float:
    """The single number best.pt is chosen by: 0.1 mAP50 + 0.9 mAP50-95 (the YOLO convention)."""
    return 0.1 * float(results["map50"]) + 0.9 * float(results["map50_95"])


def _unletterbox(boxes: torch.Tensor, ratio_pad, rotated: bool) -> torch.Tensor:
    """Letterboxed pixels -> original pixels; ratio_pad = ((gain_h, gain_w), (pad_left, pad_top))."""
    (gain_h, gain_w), (pad_x, pad_y) = ratio_pad
    out = boxes.clone()
    if rotated:  # cx, cy, w, h, angle: the letterbox scales both axes alike
        out[:, 0] = (boxes[:, 0] - pad_x) / gain_w
        out[:, 1] = (boxes[:, 1] - pad_y) / gain_h
        out[:, 2] = boxes[:, 2] / gain_w
        out[:, 3] = boxes[:, 3] / gain_h
    else:
        out[:, [0, 2]] = (boxes[:, [0, 2]] - pad_x) / gain_w
        out[:, [1, 3]] = (boxes[:, [1, 3]] - pad_y) / gain_h
    return out


def _gt_pixels(bboxes: torch.Tensor, h: int, w: int, rotated: bool) -> torch.Tensor:
    """Normalised labels of the batch image -> its pixels (xyxy, or xywhr for OBB)."""
    scale = bboxes.new_tensor([w, h, w, h])
    if rotated:
        return torch.cat((bboxes[:, :4] * scale, bboxes[:, 4:5]), 1)
    xy, wh = bboxes[:, :2] * scale[:2], bboxes[:, 2:4] * scale[2:]
    return torch.cat((xy - wh / 2, xy + wh / 2), 1)


def _is_obb(model) -> bool:
    task = getattr(model, "task", None)
    return task == "obb"


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


class _Timer:
    def __init__(self):
        self.totals = {"preprocess": 0.0, "inference": 0.0, "nms": 0.0}

    def add(self, key: str, start: float) -> float:
        now = time.perf_counter()
        self.totals[key] += now - start
        return now

    def per_image(self, n: int) -> dict:
        return {k: 1e3 * v / max(n, 1) for k, v in self.totals.items()}


def _coco_records(det: torch.Tensor, image_id, rotated: bool) -> list[dict]:
    rows = det.tolist()
    if rotated:
        return [
            {
                "image_id": image_id,
                "category_id": int(r[6]),
                "rbox": [round(v, 3) for v in r[:5]],
                "score": round(r[5], 5),
            }
            for r in rows
        ]
    return [
        {
            "image_id": image_id,
            "category_id": int(r[5]),
            "bbox": [round(r[0], 3), round(r[1], 3), round(r[2] - r[0], 3), round(r[3] - r[1], 3)],
            "score": round(r[4], 5),
        }
        for r in rows
    ]


@torch.no_grad()
def validate(
    model: nn.Module | Callable,
    dataloader: Iterable[dict],
    names: Sequence[str] | None = None,
    conf: float = 0.001,
    iou: float = 0.7,
    max_det: int = 300,
    device: torch.device | str | None = None,
    save_dir: str | Path | None = None,
    plots: bool = False,
    save_json: bool = False,
    verbose: bool = True,
    obb: bool | None = None,
    progress: bool = False,
    single_cls: bool = False,
    protocol: str = "yolo",
) -> dict:
    """Evaluate ``model`` on every batch of ``dataloader`` (batches of ``YOLODataset.collate_fn``).

    ``names`` are the data's class names; their count must be the model's (else
    :class:`ClassCountMismatch`) unless ``single_cls``: then every prediction and every ground-truth
    box counts as class 0 (NMS runs across classes).

    Returns the metrics of :meth:`DetectionMetrics.compute` plus ``fitness``, ``speed`` (ms per image
    for pre-processing, inference and NMS) and ``table`` (the per-class text table). With
    ``save_dir`` it writes ``metrics.json`` there, the curve and confusion-matrix PNGs with
    ``plots``, and ``predictions.json`` (COCO-style, boxes in original pixels) with ``save_json``.

    ``protocol`` picks the metrics: ``"yolo"`` (default, the YOLO convention above), ``"coco"``
    (the twelve COCO statistics of :mod:`uadlib.metrics.coco` at the top level, ``fitness`` from
    their ``map50`` and ``map50_95``, no curve plots) or ``"both"`` (the YOLO results plus the
    COCO statistics under ``"coco"``); ``table`` then holds the COCO tool's twelve lines.
    """
    if protocol not in VAL_PROTOCOLS:
        raise ValueError(f"validate: protocol must be one of {VAL_PROTOCOLS}, got {protocol!r}")
    torch_model = model if isinstance(model, nn.Module) else None
    if device is None:
        device = next(torch_model.parameters()).device if torch_model is not None else torch.device("cpu")
    device = torch.device(device)
    rotated = _is_obb(model) if obb is None else obb
    model_names = list(getattr(model, "names", []) or [])
    model_nc = getattr(model, "nc", None) or (len(names) if names is not None else len(model_names))
    if not model_nc:
        raise ValueError("validate: the class count is unknown; pass names=")
    nc = 1 if single_cls else model_nc
    if names is not None:
        check_class_count(model_nc, len(names), single_cls)
        names = list(names)
    else:
        names = model_names
    names = names if len(names) == nc else [str(i) for i in range(nc)]
    metric_cls = OBBMetrics if rotated else DetectionMetrics
    metrics = metric_cls(nc, names) if protocol != "coco" else None
    coco_metrics = metric_cls(nc, names, protocol="coco") if protocol != "yolo" else None
    nms = non_max_suppression_obb if rotated else non_max_suppression
    was_training = torch_model.training if torch_model is not None else False
    if torch_model is not None:
        torch_model.eval()
    half = torch_model is not None and next(torch_model.parameters()).dtype == torch.float16
    timer, n_images, records = _Timer(), 0, []
    batches = tqdm(dataloader, desc="val", leave=False) if progress else dataloader
    try:
        for batch in batches:
            t = time.perf_counter()
            img = batch["img"].to(device, non_blocking=True)
            img = (img.half() if half else img.float()) / 255
            _sync(device)
            t = timer.add("preprocess", t)
            out = model(img)
            out = out[0] if isinstance(out, list | tuple) else out
            _sync(device)
            t = timer.add("inference", t)
            # an exported model brings the deployment side's NMS, so uad-val X.onnx measures what a vehicle runs
            suppress = postprocessor(model, getattr(model, "postprocess", None) or nms)  # end-to-end: no NMS
            dets = suppress(
                out.float(), conf_thres=conf, iou_thres=iou, max_det=max_det, multi_label=True, agnostic=single_cls
            )
            _sync(device)
            timer.add("nms", t)
            h, w = img.shape[2:]
            batch_idx = batch["batch_idx"].to(device)
            width = 5 if rotated else 4
            for i, det in enumerate(dets):
                sel = batch_idx == i
                gt = _gt_pixels(batch["bboxes"].to(device)[sel], h, w, rotated)
                gt_cls = batch["cls"].to(device)[sel].view(-1)
                if single_cls:  # one class on both sides, whatever the model and the loader hold
                    det[:, width + 1] = 0
                    gt_cls = torch.zeros_like(gt_cls)
                rp = batch["ratio_pad"][i]
                pred_boxes = _unletterbox(det[:, :width], rp, rotated)
                image = (pred_boxes, det[:, width], det[:, width + 1], _unletterbox(gt, rp, rotated), gt_cls)
                for m in (metrics, coco_metrics):
                    if m is not None:
                        m.update(*image)
                if save_json:
                    full = torch.cat((pred_boxes, det[:, width:]), 1)
                    records += _coco_records(full.cpu(), Path(batch["im_file"][i]).stem, rotated)
            n_images += len(dets)
    finally:
        if torch_model is not None:
            torch_model.train(was_training)
    results = _results(metrics, coco_metrics, names, n_images)
    results["fitness"] = fitness(results)
    results["speed"] = timer.per_image(n_images)
    if verbose:
        sp = results["speed"]
        LOG.info(results["table"])
        LOG.info(
            f"Speed: {sp['preprocess']:.1f} ms pre-process, {sp['inference']:.1f} ms inference, "
            f"{sp['nms']:.1f} ms NMS per image"
        )
    if save_dir is not None:
        save_dir = Path(save_dir)
        save_dir.mkdir(parents=True, exist_ok=True)
        (save_dir / "metrics.json").write_text(json.dumps(to_jsonable(results), indent=2))
        if plots and metrics is not None:
            results["plots"] = [str(p) for p in metrics.plot(save_dir, results)]
        if save_json:
            (save_dir / "predictions.json").write_text(json.dumps(records))
    return results


def _results(metrics, coco_metrics, names, n_images: int) -> dict:
    """The YOLO results, the COCO statistics, or the YOLO results with the COCO ones under "coco"."""
    if coco_metrics is None:
        results = metrics.compute()
        results["table"] = format_table(results, names)
        return results
    coco = coco_metrics.compute()
    if metrics is None:
        return {**coco, "n_images": n_images, "protocol": "coco", "table": format_coco_table(coco)}
    results = metrics.compute()
    table = format_table(results, names)
    results.update(coco=coco, protocol="both", table=f"{table}\n{format_coco_table(coco)}")
    return results


def to_jsonable(results: dict) -> dict:
    """Metrics as plain JSON data: arrays become lists, NaN becomes null, curves are left out."""

    def conv(v):
        if isinstance(v, np.ndarray | torch.Tensor):
            return [conv(x) for x in np.asarray(v).tolist()] if np.ndim(v) else conv(np.asarray(v).item())
        if isinstance(v, list | tuple):
            return [conv(x) for x in v]
        if isinstance(v, float | np.floating):
            return None if np.isnan(v) else float(v)
        if isinstance(v, np.integer):
            return int(v)
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        return v

    return {k: conv(v) for k, v in results.items() if k not in ("curves", "table", "plots")}
