"""Dataset-level detection metrics: mAP50, mAP50-95, P, R, F1, size-bucket AP, confusion matrix.

Usage::

    m = DetectionMetrics(nc=4, names=["car", "person", "tree", "pole"])
    for pred, gt in results:                       # one call per image
        m.update(pred_boxes, pred_conf, pred_cls, gt_boxes, gt_cls)
    r = m.compute()                                # r["map50"], r["map50_95"], r["mp"], ...
    m.plot("runs/val")                             # PR / P / R / F1 curves, confusion matrices

``update`` matches the image's detections to its ground truth at every IoU threshold (vectorised,
see :mod:`uadlib.metrics.matching`) and stores only per-detection results; ``compute`` sorts,
accumulates and integrates once (:mod:`uadlib.metrics.ap`). Definitions: paper 000, Eqs. 16-19
(P, R, F1, mAP) and paper 004, Section 4.1 (AP as the area under the PR curve, mAP@0.5:0.95).

``protocol="coco"`` replaces all of this by the COCO evaluation tool's protocol
(:mod:`uadlib.metrics.coco`): ``update`` also takes ``gt_iscrowd`` and ``compute`` returns the
twelve COCO statistics (``map50_95``, ``map50``, ``map75``, ``map_small`` ... ``ar_large``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from uadlib.metrics.ap import AP_METHODS, ap_per_class, sort_detections
from uadlib.metrics.coco import CocoEvaluator, xyxy_pair_overlap
from uadlib.metrics.confusion import ConfusionMatrix
from uadlib.metrics.matching import MATCHING_METHODS, match_detections
from uadlib.metrics.plots import plot_confusion_matrix, plot_metric_curve, plot_pr_curve
from uadlib.ops.boxes import box_iou
from uadlib.ops.obb import pairwise_probiou
from uadlib.ops.polygon import obb_intersection_area, pairwise_polygon_iou

SIZE_BUCKETS = ("small", "medium", "large")
PROTOCOLS = ("yolo", "coco")


def _array(x, name: str, where: str, dtype=None) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    out = np.asarray(x) if dtype is None else np.asarray(x, dtype=dtype)
    if out.dtype == object:
        raise TypeError(f"{where}: {name} must be numeric, got an object array")
    return out


class DetectionMetrics:
    """Accumulates per-image matches of axis-aligned detections; ``compute`` gives the metrics.

    Args:
        nc: number of classes; class ids must be in [0, nc).
        names: optional class names (for tables and plots).
        iou_thresholds: matching thresholds, default 0.50:0.05:0.95; the first is "AP50".
        matching: ``"yolo"`` (default, the papers' convention) or ``"greedy"``; see
            :mod:`uadlib.metrics.matching`. ``"yolo"`` resolves duplicates by input order, so
            pass each image's detections sorted by descending confidence (as NMS returns them).
        ap_method: ``"trapezoid"`` (default, the papers' convention) or ``"coco"``; see
            :mod:`uadlib.metrics.ap`.
        cm_conf, cm_iou: confidence and IoU cuts of the confusion matrix (0.25, 0.45).
        area_bounds: ground-truth areas (pixels) separating small / medium / large (32², 96²).
        protocol: ``"yolo"`` (default, everything above) or ``"coco"``: the COCO evaluation
            tool's protocol and twelve statistics (:mod:`uadlib.metrics.coco`), which fixes the
            thresholds, the matching and the AP rule, so those three arguments must stay unset.
    """

    box_width = 4
    box_format = "xyxy"

    def __init__(
        self,
        nc: int,
        names: Sequence[str] | None = None,
        iou_thresholds: torch.Tensor | np.ndarray | Sequence[float] | None = None,
        matching: str = "yolo",
        ap_method: str = "trapezoid",
        cm_conf: float = 0.25,
        cm_iou: float = 0.45,
        area_bounds: tuple[float, float] = (32.0**2, 96.0**2),
        protocol: str = "yolo",
    ) -> None:
        name = type(self).__name__
        if protocol not in PROTOCOLS:
            raise ValueError(f"{name}: protocol must be one of {PROTOCOLS}, got {protocol!r}")
        if protocol == "coco" and (iou_thresholds is not None or matching != "yolo" or ap_method != "trapezoid"):
            raise ValueError(f"{name}: protocol='coco' fixes iou_thresholds, matching and ap_method; leave them unset")
        if int(nc) < 1:
            raise ValueError(f"{name}: nc must be >= 1, got {nc}")
        if names is not None and len(names) != nc:
            raise ValueError(f"{name}: got {len(names)} names for nc={nc}")
        if matching not in MATCHING_METHODS:
            raise ValueError(f"{name}: matching must be one of {MATCHING_METHODS}, got {matching!r}")
        if ap_method not in AP_METHODS:
            raise ValueError(f"{name}: ap_method must be one of {AP_METHODS}, got {ap_method!r}")
        thr = np.linspace(0.5, 0.95, 10) if iou_thresholds is None else iou_thresholds
        # kept as decimals (a float32 0.55 becomes 0.55) and cast to each image's IoU dtype, so that
        # an IoU of exactly 0.55 passes 0.55 in float32 and in float64 alike
        thr = np.round(_array(thr, "iou_thresholds", name).astype(np.float64).reshape(-1), 6)
        if thr.size == 0 or (thr <= 0).any() or (thr > 1).any():
            raise ValueError(f"{name}: iou_thresholds must be non-empty and in (0, 1], got {thr}")
        self.nc, self.names = int(nc), list(names) if names is not None else None
        self.iou_thresholds, self.matching, self.ap_method = thr, matching, ap_method
        self.area_bounds = (float(area_bounds[0]), float(area_bounds[1]))
        self.confusion = ConfusionMatrix(self.nc, cm_conf, cm_iou)
        self.protocol = protocol
        self._coco = (
            CocoEvaluator(self.nc, self._pair_overlap, self._area, self.area_bounds) if protocol == "coco" else None
        )
        self.reset()

    def reset(self) -> None:
        """Forget every image seen so far."""
        self._det: list[tuple[np.ndarray, ...]] = []  # (conf, cls, matched bucket (D, T), own bucket)
        self._gt_cls: list[np.ndarray] = []
        self._gt_bucket: list[np.ndarray] = []
        self._images_per_class = np.zeros(self.nc, dtype=np.int64)
        self.n_images = 0
        self.confusion.reset()
        if self._coco is not None:
            self._coco.reset()

    # -- geometry, overridden by OBBMetrics -------------------------------------------------------
    def _pairwise_iou(self, gt: np.ndarray, pred: np.ndarray) -> np.ndarray:
        return box_iou(torch.from_numpy(gt), torch.from_numpy(pred)).numpy()

    def _area(self, boxes: np.ndarray) -> np.ndarray:
        return np.clip(boxes[:, 2] - boxes[:, 0], 0, None) * np.clip(boxes[:, 3] - boxes[:, 1], 0, None)

    def _pair_overlap(self, det: np.ndarray, gt: np.ndarray, crowd: np.ndarray) -> np.ndarray:
        """COCO protocol: IoU of paired boxes, intersection / detection area for crowd regions."""
        return xyxy_pair_overlap(det, gt, crowd)

    def _check_coco_boxes(self, boxes: np.ndarray, name: str) -> None:
        if (boxes[:, 2] < boxes[:, 0]).any() or (boxes[:, 3] < boxes[:, 1]).any():
            raise ValueError(f"{type(self).__name__}.update: {name} has boxes with x2 < x1 or y2 < y1")

    # -- accumulation -----------------------------------------------------------------------------
    def _boxes(self, x, name: str) -> np.ndarray:
        where = f"{type(self).__name__}.update"
        a = _array(x, name, where)
        if a.size == 0:
            a = a.reshape(0, self.box_width)
        if a.ndim != 2 or a.shape[1] != self.box_width:
            raise ValueError(
                f"{where}: {name} must have shape (N, {self.box_width}) ({self.box_format}), got {a.shape}"
            )
        if not np.issubdtype(a.dtype, np.floating):
            a = a.astype(np.float32)
        if not np.isfinite(a).all():
            raise ValueError(f"{where}: {name} contains NaN or inf")
        return np.ascontiguousarray(a)

    def _classes(self, x, name: str, n: int) -> np.ndarray:
        where = f"{type(self).__name__}.update"
        c = _array(x, name, where).reshape(-1)
        if c.shape[0] != n:
            raise ValueError(f"{where}: {name} has {c.shape[0]} entries for {n} boxes")
        if c.size and (np.any(c != np.round(c)) or c.min() < 0 or c.max() >= self.nc):
            raise ValueError(
                f"{where}: {name} must hold integer class ids in [0, {self.nc}), got values in [{c.min()}, {c.max()}]"
            )
        return c.astype(np.int64)

    def _bucket(self, area: np.ndarray) -> np.ndarray:
        return np.digitize(area, self.area_bounds).astype(np.int8)  # 0 small, 1 medium, 2 large

    def update(self, pred_boxes, pred_conf, pred_cls, gt_boxes, gt_cls, gt_iscrowd=None) -> None:
        """Add one image: (D, 4) detections with (D,) conf and class, (G, 4) ground truth with (G,) class.

        Tensors or arrays; boxes in pixels (xyxy here, xywhr in :class:`OBBMetrics`), in the
        original image for the COCO area ranges. ``gt_iscrowd`` (G,) marks crowd regions; only
        the COCO protocol knows them (the YOLO convention refuses a set flag).
        """
        pb, gb = self._boxes(pred_boxes, "pred_boxes"), self._boxes(gt_boxes, "gt_boxes")
        pc, gc = self._classes(pred_cls, "pred_cls", len(pb)), self._classes(gt_cls, "gt_cls", len(gb))
        conf = _array(pred_conf, "pred_conf", f"{type(self).__name__}.update", np.float64).reshape(-1)
        if conf.shape[0] != len(pb) or not np.isfinite(conf).all():
            raise ValueError(
                f"{type(self).__name__}.update: pred_conf has {conf.shape[0]} entries "
                f"for {len(pb)} boxes, all of them must be finite"
            )
        crowd = self._crowd(gt_iscrowd, len(gb))
        if self._coco is not None:
            self._check_coco_boxes(pb, "pred_boxes")
            self._check_coco_boxes(gb, "gt_boxes")
            self._coco.add_image(pb, conf, pc, gb, gc, crowd)
            self.n_images += 1
            return
        if crowd.any():
            raise ValueError(
                f"{type(self).__name__}.update: gt_iscrowd needs protocol='coco' "
                "(the YOLO convention has no crowd regions)"
            )
        if len(pb) and len(gb) and pb.dtype != gb.dtype:
            pb, gb = pb.astype(np.float64), gb.astype(np.float64)
        iou = self._pairwise_iou(gb, pb) if len(pb) and len(gb) else np.zeros((len(gb), len(pb)), np.float32)
        thr = self.iou_thresholds.astype(iou.dtype)
        matched = match_detections(iou, gc, pc, thr, self.matching)
        gt_bucket = self._bucket(self._area(gb))
        matched_bucket = np.where(matched >= 0, gt_bucket[np.maximum(matched, 0)] if len(gb) else -1, -1)
        self._det.append((conf, pc, matched_bucket.astype(np.int8), self._bucket(self._area(pb))))
        self._gt_cls.append(gc)
        self._gt_bucket.append(gt_bucket)
        self._images_per_class += np.bincount(gc, minlength=self.nc) > 0
        self.n_images += 1
        self.confusion.process(iou, conf, pc, gc)

    def _crowd(self, gt_iscrowd, n: int) -> np.ndarray:
        where = f"{type(self).__name__}.update"
        if gt_iscrowd is None:
            return np.zeros(n, bool)
        c = _array(gt_iscrowd, "gt_iscrowd", where).reshape(-1)
        if c.shape[0] != n or (c.size and not np.isin(c, (0, 1)).all()):
            raise ValueError(
                f"{where}: gt_iscrowd must hold {n} flags (0 / 1 or bool), got {c.shape[0]} values {c[:5]}"
            )
        return c.astype(bool)

    # -- results ----------------------------------------------------------------------------------
    def _stacked(self):
        n_thr = self.iou_thresholds.size
        if self._det:
            conf, cls, mb, pbk = (np.concatenate(x) for x in zip(*self._det))
            mb = mb.reshape(-1, n_thr)
        else:
            conf, cls = np.zeros(0), np.zeros(0, np.int64)
            mb, pbk = np.zeros((0, n_thr), np.int8), np.zeros(0, np.int8)
        gt_cls = np.concatenate(self._gt_cls) if self._gt_cls else np.zeros(0, np.int64)
        gt_bucket = np.concatenate(self._gt_bucket) if self._gt_bucket else np.zeros(0, np.int8)
        return conf, cls, mb, pbk, gt_cls, gt_bucket

    def compute(self) -> dict:
        """All metrics over the images seen so far (see docs/metrics.md for each definition).

        Returns a dict with floats ``map50``, ``map50_95``, ``mp``, ``mr``, ``f1`` (Eq. 18 of the
        mean P and R), ``mean_f1`` (mean of the per-class F1), ``conf_threshold``, ``ap_small``,
        ``ap_medium``, ``ap_large`` (mAP50-95 over ground truth of that size; NaN when there is
        none); arrays of length nc ``per_class_ap50``, ``per_class_ap50_95``, ``per_class_p``,
        ``per_class_r``, ``per_class_f1`` (NaN for classes without ground truth, which are left
        out of every mean), ``per_class_ap`` (nc, T), ``instances`` and ``images`` (ground-truth
        boxes and images containing the class); ``iou_thresholds``, ``n_images``,
        ``confusion_matrix`` and ``curves``.

        With ``protocol="coco"``: a dict of the twelve COCO statistics (floats, -1 where the COCO
        tool gives -1, e.g. no ground truth in an area range), keys
        :data:`uadlib.metrics.coco.COCO_KEYS`.
        """
        if self._coco is not None:
            return self._coco.compute()
        conf, cls, mb, pbk, gt_cls, gt_bucket = self._stacked()
        order = sort_detections(conf, cls)  # sorted once, shared by all the AP computations
        conf, cls, mb, pbk = conf[order], cls[order], mb[order], pbk[order]
        n_gt = np.bincount(gt_cls, minlength=self.nc)
        res = ap_per_class(mb >= 0, conf, cls, n_gt, self.ap_method, presorted=True)
        k = res["classes"]
        ap = res["ap"]

        def mean(v: np.ndarray) -> float:
            return float(np.mean(v)) if k.size else 0.0

        mp, mr = mean(res["p"][k]), mean(res["r"][k])
        out = {
            "map50": mean(ap[k, 0]),
            "map50_95": mean(ap[k]),
            "mp": mp,
            "mr": mr,
            "f1": 2 * mp * mr / (mp + mr) if mp + mr > 0 else 0.0,
            "mean_f1": mean(res["f1"][k]),
            "conf_threshold": res["conf_threshold"],
            "per_class_ap50": ap[:, 0],
            "per_class_ap50_95": ap.mean(1),
            "per_class_ap": ap,
            "per_class_p": res["p"],
            "per_class_r": res["r"],
            "per_class_f1": res["f1"],
            "instances": n_gt,
            "images": self._images_per_class.copy(),
            "n_images": self.n_images,
            "iou_thresholds": self.iou_thresholds.copy(),
            "confusion_matrix": self.confusion.matrix.copy(),
            "curves": res["curves"],
            "names": self.names,
        }
        for b, bucket in enumerate(SIZE_BUCKETS):
            out[f"ap_{bucket}"] = self._bucket_ap(b, conf, cls, mb, pbk, gt_cls, gt_bucket)
        return out

    def _bucket_ap(self, b, conf, cls, mb, pbk, gt_cls, gt_bucket) -> float:
        """COCO-style AP of one size bucket, averaged over IoU thresholds and classes.

        Ground truth outside the bucket is ignored, so are detections matched to it and unmatched
        detections whose own area is outside the bucket; the matching is the one used for mAP.
        """
        n_gt = np.bincount(gt_cls[gt_bucket == b], minlength=self.nc)
        if not n_gt.any():
            return float("nan")
        ignore = np.where(mb >= 0, mb != b, (pbk != b)[:, None])
        rows = ~ignore.all(1)  # detections irrelevant to this bucket at every threshold
        res = ap_per_class(
            mb[rows] == b,
            conf[rows],
            cls[rows],
            n_gt,
            self.ap_method,
            ignore=ignore[rows],
            with_curves=False,
            presorted=True,
        )
        return float(res["ap"][res["classes"]].mean())

    def plot(self, save_dir: str | Path, results: dict | None = None) -> list[Path]:
        """Write PR_curve.png, F1/P/R_curve.png and confusion_matrix(_normalized).png; return paths."""
        if self._coco is not None:
            raise ValueError(f"{type(self).__name__}.plot: the curves and confusion matrix belong to protocol='yolo'")
        r = self.compute() if results is None else results
        d = Path(save_dir)
        paths = [plot_pr_curve(r["curves"], r["per_class_ap50"], d / "PR_curve.png", self.names)]
        for key, fname in (("f1", "F1_curve.png"), ("precision", "P_curve.png"), ("recall", "R_curve.png")):
            paths.append(plot_metric_curve(r["curves"], key, d / fname, self.names))
        paths.append(plot_confusion_matrix(r["confusion_matrix"], d / "confusion_matrix.png", self.names, False))
        paths.append(
            plot_confusion_matrix(r["confusion_matrix"], d / "confusion_matrix_normalized.png", self.names, True)
        )
        return [p for p in paths if p is not None]  # None: skipped, matplotlib is not installed


class OBBMetrics(DetectionMetrics):
    """:class:`DetectionMetrics` for oriented boxes (xywhr, angle in radians).

    ``iou="polygon"`` (default) matches with the exact rotated-polygon IoU; ``iou="probiou"`` with
    ProbIoU (paper 004, Eqs. 4-9), the YOLOv8-OBB validator's convention. Size buckets use w * h.
    ``protocol="coco"`` applies the COCO tool's protocol with the polygon IoU in place of the box
    IoU (the tool itself has no oriented boxes), area = w * h.
    """

    box_width = 5
    box_format = "xywhr"

    def __init__(
        self, nc: int, names: Sequence[str] | None = None, iou_thresholds=None, iou: str = "polygon", **kwargs
    ) -> None:
        if iou not in ("polygon", "probiou"):
            raise ValueError(f"OBBMetrics: iou must be 'polygon' or 'probiou', got {iou!r}")
        if iou == "probiou" and kwargs.get("protocol") == "coco":
            # ProbIoU is no area ratio: it has no crowd form (intersection / detection area)
            raise ValueError("OBBMetrics: protocol='coco' needs iou='polygon' (ProbIoU is not an area ratio)")
        self.iou = iou
        super().__init__(nc, names, iou_thresholds, **kwargs)

    def _pairwise_iou(self, gt: np.ndarray, pred: np.ndarray) -> np.ndarray:
        fn = pairwise_polygon_iou if self.iou == "polygon" else pairwise_probiou
        return fn(torch.from_numpy(gt), torch.from_numpy(pred)).numpy()

    def _area(self, boxes: np.ndarray) -> np.ndarray:
        return np.abs(boxes[:, 2] * boxes[:, 3])

    def _pair_overlap(self, det: np.ndarray, gt: np.ndarray, crowd: np.ndarray) -> np.ndarray:
        """COCO protocol on oriented boxes: exact polygon IoU (crowd: intersection / detection area)."""
        d, g = torch.from_numpy(det.astype(np.float64)), torch.from_numpy(gt.astype(np.float64))
        inter = obb_intersection_area(d, g).numpy()
        det_area, gt_area = self._area(det).astype(np.float64), self._area(gt).astype(np.float64)
        union = np.where(crowd, det_area, det_area + gt_area - inter)
        return np.divide(inter, union, out=np.zeros_like(inter), where=inter > 0)

    def _check_coco_boxes(self, boxes: np.ndarray, name: str) -> None:
        pass  # any w, h: the area is |w h|
