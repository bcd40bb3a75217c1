"""Export-friendly substitutes, swapped into the model copy that is exported (never into the user's).

* :class:`ExportDFL` for the heads' :class:`~uadlib.nn.head.DFL`: the same expected value of a
  softmax over the distance bins, computed with the softmax on the *last* axis and a MatMul.  The
  eager DFL's softmax over axis 1 of (B, bins, 4, A) exports to an ONNX ``Softmax`` on a middle
  axis, which onnxruntime 1.32 runs 8x slower than a last-axis softmax plus the transpose
  (67 vs 8.4 ms at V4's 33,600 anchors, 2 threads; docs/export.md).
"""

from __future__ import annotations

import torch
from torch import nn

from uadlib.nn.head import DFL


class ExportDFL(nn.Module):
    """(B, 4 * bins, A) -> (B, 4, A): sum_i i * softmax(x)_i over the bins of each box side."""

    weight: torch.Tensor  # (bins, 1) buffer of the bin values 0 .. bins-1

    def __init__(self, dfl: DFL):
        super().__init__()
        self.bins = dfl.bins
        weight = dfl.conv.weight.detach().reshape(self.bins, 1).clone()  # 0 .. bins-1
        self.register_buffer("weight", weight, persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, _, a = x.shape
        probs = x.view(b, 4, self.bins, a).transpose(2, 3).softmax(-1)  # (B, 4, A, bins)
        return (probs @ self.weight).view(b, 4, a)


def export_friendly(model: nn.Module) -> int:
    """Swap every DFL of ``model`` (in place) for :class:`ExportDFL`; returns how many were swapped."""
    swapped = 0
    for parent in list(model.modules()):
        for name, child in list(parent.named_children()):
            if isinstance(child, DFL):
                setattr(parent, name, ExportDFL(child))
                swapped += 1
    return swapped
