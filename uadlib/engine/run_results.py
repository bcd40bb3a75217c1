"""Results objects: what :func:`uadlib.val` and :func:`uadlib.train` return.

:class:`ValResults` holds one evaluation (the dict ``uad-val`` writes to ``metrics.json``, with its
headline numbers as attributes); :class:`TrainResults` holds one training run (its folder, its
checkpoints, its epoch count and the final validation). Both are read back from files as well, so a
finished run folder can be inspected without training again.
"""

from __future__ import annotations

import copy
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uadlib.engine.results import ResultsCSV

# per-class metrics: the key in ValResults.per_class -> the array in metrics.json
PER_CLASS_KEYS = {
    "precision": "per_class_p",
    "recall": "per_class_r",
    "ap50": "per_class_ap50",
    "ap50_95": "per_class_ap50_95",
    "instances": "instances",
}


def _number(value: Any) -> float | None:
    """A JSON number as a float; None (NaN in the metrics, null in the file) stays None."""
    if value is None:
        return None
    value = float(value)
    return None if math.isnan(value) else value


def _per_class(metrics: Mapping[str, Any]) -> dict[str, dict[str, float | int | None]]:
    """``{class name: {precision, recall, ap50, ap50_95, instances}}`` from the YOLO arrays (empty under coco)."""
    names: Sequence[str] = metrics.get("names") or []
    if not names or "per_class_ap50" not in metrics:
        return {}
    out: dict[str, dict[str, float | int | None]] = {}
    for i, name in enumerate(names):
        row: dict[str, float | int | None] = {}
        for key, source in PER_CLASS_KEYS.items():
            values = metrics.get(source) or []
            value = values[i] if i < len(values) else None
            row[key] = int(value) if key == "instances" and value is not None else _number(value)
        out[str(name)] = row
    return out


@dataclass(frozen=True)
class ValResults:
    """One evaluation of a detector on a dataset split.

    ``map50`` / ``map50_95`` are the YOLO convention's (the COCO tool's under ``protocol="coco"``);
    ``precision``, ``recall`` and ``f1`` are the mean precision, mean recall and their F1 at the
    confidence of the best mean F1 (None under ``protocol="coco"``, which has no such point);
    ``per_class`` maps each class name to its precision, recall, ap50, ap50_95 and instances
    (empty under ``"coco"``); ``speed`` is ms per image for ``preprocess``, ``inference`` and ``nms``
    (the post-processing: NMS, or the decode of an end-to-end model); ``coco`` holds the twelve COCO
    statistics under ``"coco"`` and ``"both"``. ``to_dict()`` is the dict written to ``metrics.json``.
    """

    map50: float
    map50_95: float
    precision: float | None
    recall: float | None
    f1: float | None
    per_class: dict[str, dict[str, float | int | None]]
    speed: dict[str, float]
    protocol: str
    fitness: float
    n_images: int
    coco: dict[str, float] | None = None
    save_dir: Path | None = None
    table: str = field(default="", repr=False)
    metrics: dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def from_dict(cls, metrics: Mapping[str, Any], table: str = "", save_dir: str | os.PathLike | None = None):
        """The results of a ``metrics.json`` dict (the validator's results made JSON-safe)."""
        metrics = copy.deepcopy(dict(metrics))
        protocol = str(metrics.get("protocol", "yolo"))  # the YOLO default writes no "protocol" key
        yolo = protocol != "coco"
        coco = metrics.get("coco") if protocol == "both" else None
        if protocol == "coco":
            from uadlib.metrics.coco import COCO_KEYS  # lazy: the names only, for the statistics at the top level

            coco = {k: metrics[k] for k in COCO_KEYS if k in metrics}
        return cls(
            map50=_number(metrics.get("map50")) or 0.0,
            map50_95=_number(metrics.get("map50_95")) or 0.0,
            precision=_number(metrics.get("mp")) if yolo else None,
            recall=_number(metrics.get("mr")) if yolo else None,
            f1=_number(metrics.get("f1")) if yolo else None,
            per_class=_per_class(metrics),
            speed={k: float(v) for k, v in (metrics.get("speed") or {}).items()},
            protocol=protocol,
            fitness=_number(metrics.get("fitness")) or 0.0,
            n_images=int(metrics.get("n_images") or 0),
            coco=dict(coco) if coco is not None else None,
            save_dir=Path(save_dir) if save_dir is not None else None,
            table=table,
            metrics=metrics,
        )

    @classmethod
    def read(cls, path: str | os.PathLike) -> ValResults:
        """The results saved in a ``metrics.json`` file (or the folder holding one)."""
        path = Path(path)
        file = path / "metrics.json" if path.is_dir() else path
        try:
            metrics = json.loads(file.read_text())
        except FileNotFoundError:
            raise FileNotFoundError(f"metrics file not found: {file}") from None
        except (ValueError, UnicodeDecodeError) as e:
            raise ValueError(f"{file}: not a metrics.json file ({e})") from None
        if not isinstance(metrics, dict):
            raise ValueError(f"{file}: not a metrics.json file (expected a JSON object)")
        return cls.from_dict(metrics, save_dir=file.parent)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-safe dict ``uad-val`` writes to ``metrics.json`` (a copy)."""
        return copy.deepcopy(self.metrics)


@dataclass(frozen=True)
class TrainResults:
    """One training run: its folder, best/last checkpoints (None when absent), the epochs it holds
    (rows of ``results.csv``) and the final validation of ``best`` (None without validation)."""

    save_dir: Path
    best: Path | None
    last: Path | None
    epochs: int
    metrics: ValResults | None = None

    @classmethod
    def from_run(cls, run_dir: str | os.PathLike, metrics: ValResults | None = None) -> TrainResults:
        """The results of a run folder; ``metrics`` default to its ``metrics.json`` (the trainer's final
        validation) when the folder holds one."""
        run = Path(run_dir)
        weights = run / "weights"
        best, last = weights / "best.pt", weights / "last.pt"
        if metrics is None and (run / "metrics.json").is_file():
            metrics = ValResults.read(run / "metrics.json")
        rows = ResultsCSV(run / "results.csv").read()
        epochs = int(rows[-1]["epoch"]) if rows and not math.isnan(rows[-1]["epoch"]) else 0
        return cls(
            save_dir=run,
            best=best if best.is_file() else None,
            last=last if last.is_file() else None,
            epochs=epochs,
            metrics=metrics,
        )

    def summary(self) -> str:
        """One line: the epochs and the final validation's headline numbers."""
        text = f"{self.epochs} epoch{'s' if self.epochs != 1 else ''}"
        if self.metrics is not None:
            m = self.metrics
            text += f"; {self.best.name if self.best else 'best'}: mAP50 {m.map50:.4f}, mAP50-95 {m.map50_95:.4f}"
        return text
