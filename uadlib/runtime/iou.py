"""Pairwise IoU of axis-aligned boxes and ProbIoU of oriented boxes, in numpy.

The operations follow the torch measures in :mod:`uadlib.ops` step for step and in the input's
dtype (float32 for model outputs), so the greedy NMS of both halves compares the same numbers
with its threshold: ``box_iou`` matches bit for bit; ``pairwise_probiou`` up to the last bits of
``exp``/``log``/``sqrt``, which the two libraries compute with different kernels.
"""

from __future__ import annotations

import numpy as np

EPS = 1e-7


def _float(a) -> np.ndarray:
    a = np.asarray(a)
    return a if a.dtype in (np.float32, np.float64) else a.astype(np.float32)


def box_area(boxes: np.ndarray) -> np.ndarray:
    """(..., 4) xyxy -> (...) area; negative extents count as zero."""
    return np.maximum(boxes[..., 2] - boxes[..., 0], 0) * np.maximum(boxes[..., 3] - boxes[..., 1], 0)


def box_iou(boxes1: np.ndarray, boxes2: np.ndarray) -> np.ndarray:
    """IoU of every pair of xyxy boxes: (N, 4) x (M, 4) -> (N, M)."""
    boxes1, boxes2 = _float(boxes1), _float(boxes2)
    eps = np.asarray(EPS, np.result_type(boxes1, boxes2))
    a = [np.ascontiguousarray(boxes1[:, k])[:, None] for k in range(4)]  # column by column: (N, 1)
    b = [np.ascontiguousarray(boxes2[:, k])[None, :] for k in range(4)]  # (1, M)
    inter_w = np.maximum(np.minimum(a[2], b[2]) - np.maximum(a[0], b[0]), 0)
    inter_h = np.maximum(np.minimum(a[3], b[3]) - np.maximum(a[1], b[1]), 0)
    inter = inter_w * inter_h
    union = box_area(boxes1)[:, None] + box_area(boxes2)[None, :] - inter
    return inter / (union + eps)


def _covariance(b: np.ndarray):
    """Entries (a, b, c) of R diag(w^2/12, h^2/12) R^T for (..., 5) xywhr boxes."""
    var_w = np.square(b[..., 2]) / 12
    var_h = np.square(b[..., 3]) / 12
    cos, sin = np.cos(b[..., 4]), np.sin(b[..., 4])
    cos2, sin2 = np.square(cos), np.square(sin)
    return var_w * cos2 + var_h * sin2, var_w * sin2 + var_h * cos2, (var_w - var_h) * cos * sin


def probiou(boxes1: np.ndarray, boxes2: np.ndarray) -> np.ndarray:
    """Element-wise ProbIoU (1 - Hellinger distance of the boxes' Gaussians), (..., 5) x (..., 5) -> (...).

    The Bhattacharyya distance is clamped to [eps, 100] and sqrt(det Sigma_i) is |w_i h_i| / 12, as
    in :func:`uadlib.ops.obb.probiou`.
    """
    boxes1, boxes2 = _float(boxes1), _float(boxes2)
    eps = np.asarray(EPS, np.result_type(boxes1, boxes2))
    a1, b1, c1 = _covariance(boxes1)
    a2, b2, c2 = _covariance(boxes2)
    a, b, c = a1 + a2, b1 + b2, c1 + c2
    det = np.maximum(a * b - np.square(c), 0)
    dx, dy = boxes1[..., 0] - boxes2[..., 0], boxes1[..., 1] - boxes2[..., 1]
    mahal = (a * np.square(dy) + b * np.square(dx) - 2 * c * dx * dy) / (det + eps) * 0.25
    sqrt_det1 = np.abs(boxes1[..., 2] * boxes1[..., 3]) / 12
    sqrt_det2 = np.abs(boxes2[..., 2] * boxes2[..., 3]) / 12
    shape = 0.5 * np.log(det / (4 * sqrt_det1 * sqrt_det2 + eps) + eps)
    dist = np.clip(mahal + shape, eps, 100.0)
    return 1 - np.sqrt(1 - np.exp(-dist) + eps)


def pairwise_probiou(boxes1: np.ndarray, boxes2: np.ndarray) -> np.ndarray:
    """ProbIoU of every pair: (N, 5) x (M, 5) -> (N, M)."""
    boxes1, boxes2 = _float(boxes1), _float(boxes2)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return probiou(boxes1[:, None, :], boxes2[None, :, :])
