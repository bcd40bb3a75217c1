"""Detection confusion matrix with a background row and column.

Convention (the YOLO ecosystem's): ``matrix[predicted, true]`` of shape (nc + 1, nc + 1), index
``nc`` being background. Per image, detections with confidence > ``conf`` are matched to ground
truth regardless of class: each detection takes the ground truth it overlaps most (IoU >
``iou_thres``), each ground truth keeps the detection with the highest IoU among those. Then

- a matched pair adds 1 at ``[detected class, true class]`` (the diagonal when classes agree),
- an unmatched ground truth adds 1 at ``[background, true class]`` (a miss),
- an unmatched detection adds 1 at ``[detected class, background]`` (a false alarm).

Column sums are therefore the ground-truth counts (above the confidence cut, recall per class is
``diag / column sum``); the bottom-right cell stays 0.
"""

from __future__ import annotations

import numpy as np


class ConfusionMatrix:
    """Accumulates a (nc + 1, nc + 1) detection confusion matrix over images."""

    def __init__(self, nc: int, conf: float = 0.25, iou_thres: float = 0.45) -> None:
        if nc < 1:
            raise ValueError(f"ConfusionMatrix: nc must be >= 1, got {nc}")
        self.nc, self.conf, self.iou_thres = int(nc), float(conf), float(iou_thres)
        self.matrix = np.zeros((self.nc + 1, self.nc + 1), dtype=np.int64)

    def reset(self) -> None:
        self.matrix[:] = 0

    def process(self, iou: np.ndarray, pred_conf: np.ndarray, pred_cls: np.ndarray, gt_cls: np.ndarray) -> None:
        """Add one image, given its class-agnostic (G, D) IoU matrix and the detections' conf/class."""
        nc = self.nc
        sel = pred_conf > self.conf
        pred_cls, iou = pred_cls[sel], iou[:, sel]
        n_gt, n_det = iou.shape
        det_of_gt = np.full(n_gt, -1, dtype=np.int64)
        if n_gt and n_det:
            best_gt = iou.argmax(0)
            best_iou = iou[best_gt, np.arange(n_det)]
            ok = best_iou > self.iou_thres
            # per ground truth, the proposer with the highest IoU (ties: the lower detection index)
            score = np.full((n_gt, n_det), -1.0)
            score[best_gt[ok], np.flatnonzero(ok)] = best_iou[ok]
            cand = score.argmax(1)
            has = score[np.arange(n_gt), cand] >= 0
            det_of_gt[has] = cand[has]
        matched = det_of_gt >= 0
        rows = np.where(matched, pred_cls[np.maximum(det_of_gt, 0)] if n_det else nc, nc)
        np.add.at(self.matrix, (rows, gt_cls), 1)
        unmatched_det = np.ones(n_det, dtype=bool)
        unmatched_det[det_of_gt[matched]] = False
        np.add.at(self.matrix[:, nc], pred_cls[unmatched_det], 1)  # the background column (a view)

    def tp_fp(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-class true positives (diagonal) and false positives (row sum minus diagonal)."""
        tp = np.diag(self.matrix)[:-1]
        fp = self.matrix[:-1].sum(1) - tp
        return tp, fp

    def normalized(self) -> np.ndarray:
        """Each column divided by its sum (the fraction of each true class predicted as each row)."""
        col = self.matrix.sum(0, keepdims=True)
        return np.divide(self.matrix, col, out=np.zeros(self.matrix.shape), where=col > 0)
