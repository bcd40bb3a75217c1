"""Average precision per class, P / R / F1 at the F1-optimal confidence, and the curves.

Definitions (paper 000, Eqs. 16-19; paper 004, Section 4.1): at a confidence threshold, precision
P = TP / (TP + FP), recall R = TP / (TP + FN) = TP / n_gt, F1 = 2 P R / (P + R); the AP of a class
is the area under its precision-recall curve; mAP is the mean of the per-class APs (Eq. 19) over
the classes that have ground truth.

Two AP integrations are available (both use the precision envelope, p_env(r) = max p(r' >= r)):

- ``"trapezoid"`` (default, the YOLOv5/YOLOv8 convention the papers' numbers come from): the
  envelope's points, with sentinels (0, 1) before and (r_last, 0), (1, 0) after, are linearly
  interpolated at the 101 recalls 0, 0.01, ..., 1 (``numpy.interp``, which takes the last of
  duplicated recalls) and integrated with the trapezoid rule. Because the curve drops to 0 at the
  final recall, a perfect detector scores 0.995, not 1.
- ``"coco"``: COCO's 101-point rule, the mean over r in {0, 0.01, ..., 1} of the envelope at the
  first point whose recall is >= r (0 past the last recall). A perfect detector scores 1.

Detections are ranked by descending confidence; detections with exactly equal confidence are
treated as one step of the curve (the curve is only evaluated between distinct confidences, as a
threshold cannot separate them), so the result does not depend on the order they were given in.
"""

from __future__ import annotations

import numpy as np

AP_METHODS = ("trapezoid", "coco")
RECALL_GRID = np.linspace(0.0, 1.0, 101)
CONF_GRID = np.linspace(0.0, 1.0, 1000)  # confidence axis of the P / R / F1 curves
F1_SMOOTH_FRACTION = 0.1  # box filter over 10 % of the confidence axis before taking argmax


def precision_envelope(precision: np.ndarray) -> np.ndarray:
    """Running maximum from the right: p_env[i] = max(precision[i:])."""
    return np.flip(np.maximum.accumulate(np.flip(precision, 0), 0), 0)


def average_precision(recall: np.ndarray, precision: np.ndarray, method: str = "trapezoid") -> float:
    """AP of one PR curve given as cumulative (recall, precision) points in ranking order."""
    recall = np.asarray(recall, dtype=np.float64)
    precision = np.asarray(precision, dtype=np.float64)
    if recall.size == 0:
        return 0.0
    if method == "trapezoid":
        mrec = np.concatenate(([0.0], recall, [recall[-1], 1.0]))
        mpre = precision_envelope(np.concatenate(([1.0], precision, [0.0, 0.0])))
        y = np.interp(RECALL_GRID, mrec, mpre)
        return float((np.diff(RECALL_GRID) * (y[1:] + y[:-1]) / 2.0).sum())
    if method == "coco":
        env = precision_envelope(precision)
        idx = np.searchsorted(recall, RECALL_GRID, side="left")
        q = np.where(idx < env.size, env[np.minimum(idx, env.size - 1)], 0.0)
        return float(q.mean())
    raise ValueError(f"unknown AP method {method!r}; expected one of {AP_METHODS}")


def smooth(y: np.ndarray, fraction: float = F1_SMOOTH_FRACTION) -> np.ndarray:
    """Centred moving average over ``fraction`` of the samples (odd window), edges held constant."""
    window = round(len(y) * fraction * 2) // 2 + 1
    half = window // 2
    padded = np.concatenate((np.full(half, y[0]), y, np.full(half, y[-1])))
    return np.convolve(padded, np.ones(window) / window, mode="valid")


def _class_curves(correct: np.ndarray, keep: np.ndarray | None, conf: np.ndarray, n_gt: int):
    """Cumulative recall and precision (n, T) at each detection of one class, ties in conf merged."""
    if keep is None:
        tpc = np.cumsum(correct, 0, dtype=np.int64)
        seen = np.arange(1, correct.shape[0] + 1)[:, None]  # TP + FP so far
    else:
        tpc = np.cumsum(correct & keep, 0, dtype=np.int64)
        seen = np.cumsum(keep, 0, dtype=np.int64)
    neg = -conf  # ascending
    last_of_tie = np.searchsorted(neg, neg, side="right") - 1
    tpc, seen = tpc[last_of_tie], np.broadcast_to(seen[last_of_tie], tpc.shape)
    recall = tpc / (n_gt + 1e-16)
    # rows whose detections are all ignored (size buckets) have no precision yet; 0 is harmless
    # there because the envelope replaces it by the best later precision
    precision = np.divide(tpc, seen, out=np.zeros(tpc.shape), where=seen > 0)
    return recall, precision


def sort_detections(conf: np.ndarray, pred_cls: np.ndarray) -> np.ndarray:
    """Stable order by (class, descending confidence), the order :func:`ap_per_class` works in."""
    by_conf = np.argsort(-conf, kind="stable")
    return by_conf[np.argsort(pred_cls[by_conf], kind="stable")]


def ap_per_class(
    correct: np.ndarray,
    conf: np.ndarray,
    pred_cls: np.ndarray,
    n_gt: np.ndarray,
    method: str = "trapezoid",
    ignore: np.ndarray | None = None,
    with_curves: bool = True,
    presorted: bool = False,
) -> dict:
    """Per-class AP at every IoU threshold, and P / R / F1 at the F1-optimal confidence.

    Args:
        correct: (N, T) bool, detection i is a true positive at IoU threshold j.
        conf: (N,) confidences; pred_cls: (N,) integer classes in [0, nc).
        n_gt: (nc,) ground-truth count per class; classes with 0 are left out of every mean.
        ignore: optional (N, T) bool, detections that count neither as TP nor FP (size buckets).
        with_curves: also build the P / R / F1-vs-confidence and PR curves (IoU = first threshold).
        presorted: the inputs are already in :func:`sort_detections` order.
    Returns:
        dict with ``ap`` (nc, T) (NaN where a class has no ground truth), ``classes`` (K,) the
        classes with ground truth, and with curves: ``p``, ``r``, ``f1`` (nc,) at the chosen
        confidence (NaN without ground truth), ``conf_threshold``, and ``curves``.
    """
    if method not in AP_METHODS:
        raise ValueError(f"unknown AP method {method!r}; expected one of {AP_METHODS}")
    conf = np.asarray(conf, dtype=np.float64)
    pred_cls = np.asarray(pred_cls, dtype=np.int64)
    correct = np.asarray(correct, dtype=bool)
    if correct.ndim == 1:
        correct = correct[:, None]
    if correct.shape[0] != conf.shape[0] or pred_cls.shape != conf.shape:
        raise ValueError(
            f"ap_per_class: correct {correct.shape}, conf {conf.shape} and pred_cls "
            f"{pred_cls.shape} must describe the same detections"
        )
    keep = None if ignore is None else ~np.asarray(ignore, dtype=bool).reshape(correct.shape)
    if not presorted:
        order = sort_detections(conf, pred_cls)
        conf, pred_cls, correct = conf[order], pred_cls[order], correct[order]
        keep = None if keep is None else keep[order]
    n_gt = np.asarray(n_gt)
    nc, n_thr = n_gt.shape[0], correct.shape[1]
    bounds = np.searchsorted(pred_cls, np.arange(nc + 1), side="left")
    classes = np.flatnonzero(n_gt > 0)
    ap = np.full((nc, n_thr), np.nan)
    curves = np.zeros((3, classes.size, CONF_GRID.size))  # precision, recall, PR envelope
    for k, c in enumerate(classes):  # loop over classes; everything inside is vectorised
        lo, hi = bounds[c], bounds[c + 1]
        if hi == lo:
            ap[c] = 0.0
            continue
        kc = None if keep is None else keep[lo:hi]
        recall, precision = _class_curves(correct[lo:hi], kc, conf[lo:hi], int(n_gt[c]))
        ap[c] = [average_precision(recall[:, j], precision[:, j], method) for j in range(n_thr)]
        if with_curves:
            curves[:, k] = _sampled_curves(recall[:, 0], precision[:, 0], conf[lo:hi])
    out = {"ap": ap, "classes": classes}
    if with_curves:
        out.update(_f1_optimum(curves[0], curves[1], curves[2], classes, nc))
    return out


def _sampled_curves(recall: np.ndarray, precision: np.ndarray, conf: np.ndarray) -> np.ndarray:
    """Precision and recall against confidence (1000 samples) and the PR envelope against recall."""
    p = np.interp(-CONF_GRID, -conf, precision, left=1.0)  # nothing above the top confidence
    r = np.interp(-CONF_GRID, -conf, recall, left=0.0)
    mrec = np.concatenate(([0.0], recall, [recall[-1], 1.0]))
    mpre = precision_envelope(np.concatenate(([1.0], precision, [0.0, 0.0])))
    return np.stack((p, r, np.interp(CONF_GRID, mrec, mpre)))


def _f1_optimum(p_curve, r_curve, pr_curve, classes, nc) -> dict:
    """P, R, F1 per class at the confidence that maximises the (smoothed) mean F1 over classes."""
    f1_curve = 2 * p_curve * r_curve / (p_curve + r_curve + 1e-16)
    k = int(smooth(f1_curve.mean(0)).argmax()) if classes.size else 0
    p, r, f1 = (np.full(nc, np.nan) for _ in range(3))
    p[classes], r[classes], f1[classes] = p_curve[:, k], r_curve[:, k], f1_curve[:, k]
    curves = {
        "confidence": CONF_GRID,
        "precision": p_curve,
        "recall": r_curve,
        "f1": f1_curve,
        "pr_recall": CONF_GRID,  # the PR curve's recall axis (1000 points in [0, 1])
        "pr_precision": pr_curve,
        "classes": classes,
    }
    return {"p": p, "r": r, "f1": f1, "conf_threshold": float(CONF_GRID[k]), "curves": curves}
