"""Scan a list of images and their label files into arrays (and a report), with the label cache."""

from __future__ import annotations

import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from uadlib.core.boxes import corners2xywhr

from .cache import cache_path, files_hash, load_cache, save_cache
from .dataset_yaml import img2label_paths
from .labels import read_label_file, verify_image
from .report import DatasetReport


def _scan_one(args):
    im_file, label_file, task, nc = args
    shape, why = verify_image(im_file)
    if shape is None:
        return None, None, why, []
    labels, problems = read_label_file(label_file, task, nc)
    return shape, labels, "", problems


def _obb_to_xywhr(labels: np.ndarray, shapes: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(N, 9) cls + normalised corners -> (N, 6) cls + normalised canonical xywhr.

    The rectangle is fitted in pixels (where angles are true), then x, w are divided by the image
    width and y, h by its height: the normalisation the OBB loss and validator undo.
    """
    if len(labels) == 0:
        return np.zeros((0, 6), np.float32)
    hw = np.repeat(shapes, counts, axis=0).astype(np.float64)  # (N, 2) h, w per box
    wh = hw[:, ::-1]
    corners = labels[:, 1:9].reshape(-1, 4, 2) * wh[:, None, :]
    xywhr = corners2xywhr(corners).astype(np.float64)
    xywhr[:, [0, 2]] /= wh[:, :1]
    xywhr[:, [1, 3]] /= wh[:, 1:]
    return np.concatenate((labels[:, :1], xywhr), axis=1).astype(np.float32)


def scan_images(
    im_files, task: str = "detect", nc: int | None = None, name: str = "dataset", workers: int | None = None
) -> tuple[dict[str, np.ndarray], DatasetReport]:
    """Verify every image and parse every label file (no cache).

    Returns:
        ``(records, report)``; ``records`` holds, for the usable images only, ``im_files``,
        ``label_files`` (str arrays), ``shapes`` (n, 2) original ``h, w``, ``counts`` (n,) boxes
        per image, and ``labels`` (N, 5) cls + xywh (detect) or (N, 6) cls + xywhr (obb),
        normalised, concatenated in image order.
    """
    im_files = [str(f) for f in im_files]
    label_files = [str(f) for f in img2label_paths(im_files)]
    report = DatasetReport(name=name, n_images=len(im_files))
    workers = workers or min(8, os.cpu_count() or 1)
    jobs = [(im, lb, task, nc) for im, lb in zip(im_files, label_files)]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(_scan_one, jobs))
    keep, shapes, labels = [], [], []
    for i, (shape, lab, why, problems) in enumerate(results):
        if shape is None:
            report.add("corrupt_image", im_files[i], why)
            continue
        for kind, detail in problems:
            if kind in ("missing_label", "empty_label"):
                detail = f"{detail} {im_files[i]}"
            report.add(kind, label_files[i], detail)
        keep.append(i)
        shapes.append(shape)
        labels.append(lab)
    width = 5 if task == "detect" else 9
    counts = np.array([len(x) for x in labels], dtype=np.int64)
    flat = np.concatenate(labels, axis=0) if labels else np.zeros((0, width), np.float32)
    shapes_arr = np.array(shapes, dtype=np.int64).reshape(-1, 2)
    if task == "obb":
        flat = _obb_to_xywhr(flat, shapes_arr, counts)
    report.n_valid, report.n_boxes = len(keep), int(counts.sum())
    records = {
        "im_files": np.array([im_files[i] for i in keep], dtype=np.str_),
        "label_files": np.array([label_files[i] for i in keep], dtype=np.str_),
        "shapes": shapes_arr,
        "counts": counts,
        "labels": flat.astype(np.float32),
    }
    return records, report


def scan_dataset(
    im_files, task: str = "detect", nc: int | None = None, name: str = "dataset", use_cache: bool = True
) -> tuple[dict[str, np.ndarray], DatasetReport, bool]:
    """:func:`scan_images` through the label cache; returns ``(records, report, from_cache)``."""
    im_files = [str(f) for f in im_files]
    if not im_files:
        raise ValueError(f"{name}: no images given")
    if not use_cache:
        records, report = scan_images(im_files, task, nc, name)
        _warn_class_mismatch(report)
        return records, report, False
    label_files = [str(f) for f in img2label_paths(im_files)]
    path = cache_path(label_files)
    key = files_hash(im_files, label_files, task, nc)
    cached = load_cache(path, key)
    if cached is not None:
        records, report = cached
        report.name = name
        _warn_class_mismatch(report)
        return records, report, True
    records, report = scan_images(im_files, task, nc, name)
    if Path(path).parent.is_dir():
        save_cache(path, key, records, report)
    _warn_class_mismatch(report)
    return records, report, False


def _warn_class_mismatch(report: DatasetReport) -> None:
    """One warning per scan when labels name classes beyond ``nc`` (not one per dropped line)."""
    message = report.classes_beyond_message()
    if message:
        warnings.warn(message, UserWarning, stacklevel=3)
