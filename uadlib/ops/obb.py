"""Oriented-box geometry: corners and the Gaussian (ProbIoU) similarity.

Oriented boxes are ``xywhr``: centre, width, height and rotation in radians (counter-clockwise
in image coordinates, i.e. the angle that rotates the box's width axis from the x axis towards y).
"""

from __future__ import annotations

import torch


def xywhr2corners(boxes: torch.Tensor) -> torch.Tensor:
    """(..., 5) xywhr -> (..., 4, 2) corners in order (+w+h, -w+h, -w-h, +w-h) half-extents."""
    ctr, w, h, r = boxes[..., :2], boxes[..., 2:3], boxes[..., 3:4], boxes[..., 4:5]
    cos, sin = torch.cos(r), torch.sin(r)
    vec_w = torch.cat((w / 2 * cos, w / 2 * sin), -1)
    vec_h = torch.cat((-h / 2 * sin, h / 2 * cos), -1)
    return torch.stack((ctr + vec_w + vec_h, ctr - vec_w + vec_h, ctr - vec_w - vec_h, ctr + vec_w - vec_h), dim=-2)


def gaussian_covariance(boxes: torch.Tensor):
    """Covariance entries (a, b, c) of the box's uniform-distribution Gaussian.

    Sigma = R diag(w^2/12, h^2/12) R^T = [[a, c], [c, b]] (paper 004, Eq. 4).
    """
    var_w = boxes[..., 2].pow(2) / 12
    var_h = boxes[..., 3].pow(2) / 12
    cos, sin = torch.cos(boxes[..., 4]), torch.sin(boxes[..., 4])
    cos2, sin2 = cos.pow(2), sin.pow(2)
    return var_w * cos2 + var_h * sin2, var_w * sin2 + var_h * cos2, (var_w - var_h) * cos * sin


def _bhattacharyya(boxes1, boxes2, eps):
    """Bhattacharyya distance of the boxes' Gaussians (paper 004, Eq. 4), clamped to [eps, 100].

    sqrt(det Sigma_i) is computed as |w_i h_i| / 12, its exact value, rather than as the square root
    of a_i b_i - c_i^2, whose infinite derivative at zero would give zero-width boxes NaN gradients.
    The clamps keep the logarithm's argument positive under rounding.
    """
    a1, b1, c1 = gaussian_covariance(boxes1)
    a2, b2, c2 = gaussian_covariance(boxes2)
    a, b, c = a1 + a2, b1 + b2, c1 + c2
    det = (a * b - c.pow(2)).clamp(min=0)
    dx, dy = boxes1[..., 0] - boxes2[..., 0], boxes1[..., 1] - boxes2[..., 1]
    # 1/8 * d^T (Sigma/2)^-1 d  with Sigma = (Sigma1 + Sigma2) / 2, written for the 2x2 inverse
    mahal = (a * dy.pow(2) + b * dx.pow(2) - 2 * c * dx * dy) / (det + eps) * 0.25
    sqrt_det1 = (boxes1[..., 2] * boxes1[..., 3]).abs() / 12
    sqrt_det2 = (boxes2[..., 2] * boxes2[..., 3]).abs() / 12
    shape = 0.5 * torch.log(det / (4 * sqrt_det1 * sqrt_det2 + eps) + eps)
    return (mahal + shape).clamp(eps, 100.0)


def probiou(boxes1: torch.Tensor, boxes2: torch.Tensor, eps: float = 1e-7) -> torch.Tensor:
    """Element-wise ProbIoU = 1 - Hellinger distance of the boxes' Gaussians, (..., 5) -> (...)."""
    bd = _bhattacharyya(boxes1, boxes2, eps)
    return 1 - (1 - torch.exp(-bd) + eps).sqrt()


def pairwise_probiou(boxes1: torch.Tensor, boxes2: torch.Tensor, eps: float = 1e-7) -> torch.Tensor:
    """ProbIoU of every pair: (N, 5) x (M, 5) -> (N, M)."""
    return probiou(boxes1[:, None, :], boxes2[None, :, :], eps)
