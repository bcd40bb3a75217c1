"""PNG plots of the metric curves and the confusion matrix.

matplotlib is an optional dependency (extra ``[plots]``), imported on first use through
:func:`uadlib.core.plotting.matplotlib_api`; only its object-oriented ``Figure`` API is used, so no
global pyplot state or GUI backend is touched. Without matplotlib every function returns None and
writes no file (one warning per process says so).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from uadlib.core.plotting import new_figure


def _figure(size: tuple[float, float] = (6.0, 4.5)):
    """A tight-layout Figure, or None without matplotlib."""
    return new_figure(size, dpi=150, layout="tight")


def _label(names: Sequence[str] | None, c: int) -> str:
    return str(names[c]) if names is not None and c < len(names) else str(c)


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def plot_pr_curve(curves: dict, ap50: np.ndarray, path: str | Path, names: Sequence[str] | None = None) -> Path | None:
    """Precision-recall curve per class (IoU 0.5 envelope) and their mean, with AP50 in the legend.

    ``curves`` is the ``"curves"`` entry of :meth:`DetectionMetrics.compute`; ``ap50`` is (nc,).
    """
    fig = _figure()
    if fig is None:
        return None
    ax = fig.add_subplot()
    x, y, classes = curves["pr_recall"], curves["pr_precision"], curves["classes"]
    few = len(classes) <= 20  # a legend entry per class only while it stays readable
    for k, c in enumerate(classes):
        label = f"{_label(names, c)} {ap50[c]:.3f}" if few else None
        ax.plot(x, y[k], linewidth=1, label=label, color=None if few else "grey")
    if len(classes):
        ax.plot(x, y.mean(0), linewidth=3, color="blue", label=f"all classes {np.nanmean(ap50[classes]):.3f} mAP@0.5")
    ax.set(xlabel="Recall", ylabel="Precision", xlim=(0, 1), ylim=(0, 1.01), title="Precision-Recall")
    ax.legend(loc="lower left", fontsize=7)
    return _save(fig, path)


def plot_metric_curve(
    curves: dict, key: str, path: str | Path, names: Sequence[str] | None = None, ylabel: str | None = None
) -> Path | None:
    """``"precision"``, ``"recall"`` or ``"f1"`` against confidence, per class and the class mean."""
    if key not in ("precision", "recall", "f1"):
        raise ValueError(f"plot_metric_curve: key must be precision, recall or f1, got {key!r}")
    fig = _figure()
    if fig is None:
        return None
    ax = fig.add_subplot()
    x, y, classes = curves["confidence"], curves[key], curves["classes"]
    few = len(classes) <= 20
    for k, c in enumerate(classes):
        ax.plot(x, y[k], linewidth=1, label=_label(names, c) if few else None, color=None if few else "grey")
    if len(classes):
        mean = y.mean(0)
        best = int(mean.argmax())
        ax.plot(x, mean, linewidth=3, color="blue", label=f"all classes {mean[best]:.2f} at {x[best]:.3f}")
    ylabel = ylabel or {"precision": "Precision", "recall": "Recall", "f1": "F1"}[key]
    ax.set(xlabel="Confidence", ylabel=ylabel, xlim=(0, 1), ylim=(0, 1.01), title=f"{ylabel}-Confidence")
    ax.legend(loc="lower left", fontsize=7)
    return _save(fig, path)


def plot_confusion_matrix(
    matrix: np.ndarray, path: str | Path, names: Sequence[str] | None = None, normalize: bool = True
) -> Path | None:
    """Heat map of a (nc + 1, nc + 1) ``[predicted, true]`` matrix; normalised per true class."""
    matrix = np.asarray(matrix, dtype=np.float64)
    nc = matrix.shape[0] - 1
    if normalize:
        col = matrix.sum(0, keepdims=True)
        matrix = np.divide(matrix, col, out=np.zeros_like(matrix), where=col > 0)
    labels = [_label(names, c) for c in range(nc)] + ["background"]
    side = min(4.0 + 0.4 * (nc + 1), 16.0)
    fig = _figure((side, side * 0.85))
    if fig is None:
        return None
    ax = fig.add_subplot()
    im = ax.imshow(matrix, cmap="Blues", vmin=0.0, vmax=1.0 if normalize else None)
    fig.colorbar(im, ax=ax, fraction=0.046)
    if nc + 1 <= 30:  # tick labels and cell values only while legible
        ax.set_xticks(range(nc + 1), labels, rotation=90, fontsize=7)
        ax.set_yticks(range(nc + 1), labels, fontsize=7)
        for i in range(nc + 1):
            for j in range(nc + 1):
                if matrix[i, j] > 0:
                    text = f"{matrix[i, j]:.2f}" if normalize else f"{int(matrix[i, j])}"
                    ax.text(
                        j,
                        i,
                        text,
                        ha="center",
                        va="center",
                        fontsize=6,
                        color="white" if matrix[i, j] > 0.5 * matrix.max() else "black",
                    )
    ax.set(
        xlabel="True",
        ylabel="Predicted",
        title="Confusion matrix" + (" (normalised per true class)" if normalize else ""),
    )
    return _save(fig, path)
