"""The training / evaluation dataset of YOLO-format images and labels (a torch ``Dataset``)."""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from uadlib.core.boxes import corners2xywhr, corners2xyxy, xywh2xyxy, xywhr2corners, xyxy2corners
from uadlib.core.compat import ModelMismatch, label_task_problem
from uadlib.core.images import read_image
from uadlib.core.log import get_logger
from uadlib.data.augment.affine import random_affine
from uadlib.data.augment.defaults import merge_hyp
from uadlib.data.augment.letterbox import rect_shapes, resize_long_side
from uadlib.data.augment.mosaic import mosaic4
from uadlib.data.augment.photometric import augment_hsv, flip_ud, mixup_images

from .augment import flip_lr, letterbox
from .augment.affine import corner_area
from .dataset_yaml import resolve_images
from .labels import label_columns
from .scan import scan_dataset

LOG = get_logger(__name__)
MAX_LOAD_RETRIES = 10


class YOLODataset(Dataset):
    """YOLO detection or oriented-box data: scanning, robust label handling, augmentation.

    Args:
        images: image paths (e.g. a split of :func:`load_dataset_yaml`), or one folder / list file.
        imgsz: output size; images are resized to this long side and letterboxed to a square
            (or, with ``rect``, to a per-batch rectangle).
        task: ``"detect"`` (labels ``cls cx cy w h``) or ``"obb"`` (``cls x1 y1 ... x4 y4``).
        augment: training augmentation (mosaic, affine, mixup, HSV, flips) with ``hyp``.
        hyp: augmentation settings over :data:`~uadlib.data.augment.DEFAULT_AUG`; other keys ignored.
        cache_labels: read / write the label cache next to the labels.
        rect: rectangular batches (images sorted by aspect ratio, batch shapes a multiple of
            ``stride``); for evaluation, where it saves padding. Mosaic and affine are off with it.
        stride, batch_size, pad: rectangular-batch settings (see ``augment.rect_shapes``).
        nc: class count; label lines with ``cls >= nc`` are dropped (None: no upper bound).
        single_cls: relabel every object as class 0 (one ``obstacle`` class, as paper 000 trains).
        cache_images: keep the resized images in memory (small data sets).
        seed: seed of the augmentation RNG (worker processes reseed it, see ``build_dataloader``).
        name: shown in the report; verbose: print the report summary once.
        shape: the (h, w) each unaugmented sample outside rect mode is letterboxed to (an exported
            model's fixed rectangular input); default ``(imgsz, imgsz)``. Images are resized to the
            long side ``imgsz`` first.

    Raises:
        ValueError: no usable image; :class:`~uadlib.core.compat.ModelMismatch` (a ValueError) when the
        labels are of the other task (5-column boxes for ``obb``, 9-column corners for ``detect``).

    Attributes:
        im_files, labels (per image: ``cls`` (n, 1) and ``bboxes`` (n, 4) xywh or (n, 5) xywhr,
        normalised to the original image, plus ``im_file`` and ``ori_shape``), report
        (:class:`~uadlib.data.report.DatasetReport`), batch_shapes (rect mode).
    """

    # set by _set_records (and reordered in rect mode)
    im_files: list[str]
    shapes: np.ndarray  # (n, 2) original image shapes
    labels: list[dict[str, Any]]

    def __init__(
        self,
        images: Sequence[str | Path] | str | Path,
        imgsz: int = 640,
        task: str = "detect",
        augment: bool = False,
        hyp: dict[str, Any] | None = None,
        cache_labels: bool = True,
        rect: bool = False,
        stride: int = 32,
        batch_size: int = 16,
        pad: float = 0.5,
        nc: int | None = None,
        single_cls: bool = False,
        cache_images: bool = False,
        seed: int = 0,
        name: str | None = None,
        verbose: bool = True,
        shape: tuple[int, int] | None = None,
    ) -> None:
        if task not in ("detect", "obb"):
            raise ValueError(f"task must be 'detect' or 'obb', got {task!r}")
        if isinstance(images, (str, Path)):
            images = resolve_images(images, Path.cwd(), key="images")
        self.imgsz, self.task, self.augment, self.rect = int(imgsz), task, augment, rect
        self.hyp = merge_hyp(hyp)
        name = name or (Path(images[0]).parent.name if len(images) else "dataset")
        # single_cls keeps every class id (no upper bound) and relabels them all 0 afterwards
        scan_nc = None if single_cls else nc
        records, self.report, self.from_cache = scan_dataset(images, task, scan_nc, name, use_cache=cache_labels)
        if verbose:  # the background files one per line only at DEBUG (--verbose): the summary counts them
            LOG.info(self.report.summary("from the label cache" if self.from_cache else ""))
            if self.report.background_listing():
                LOG.debug(self.report.background_listing())
        if len(records["im_files"]) == 0:
            raise ValueError(f"{name}: none of the {len(images)} images is usable:\n{self.report.summary()}")
        problem = label_task_problem(task, label_columns(records["label_files"]), f"{name} labels")
        if problem:  # every label would be dropped (obb) or read as a polygon (detect): refuse, do not train on it
            raise ModelMismatch(problem)
        self.shape = (int(shape[0]), int(shape[1])) if shape is not None else (self.imgsz, self.imgsz)
        self._set_records(records)
        if single_cls:
            for lab in self.labels:
                lab["cls"][:] = 0
        self.batch_shapes = None
        if rect:
            order = np.argsort(self.shapes[:, 0] / self.shapes[:, 1], kind="stable")
            self.im_files = [self.im_files[i] for i in order]
            self.labels = [self.labels[i] for i in order]
            self.shapes = self.shapes[order]
            self.batch_shapes = rect_shapes(self.shapes, self.imgsz, batch_size, stride, pad)
            self.batch_size = batch_size
        # a shared-memory flag, so close_mosaic() reaches persistent worker processes too
        self._mosaic_on = torch.ones(1, dtype=torch.uint8).share_memory_()
        self.rng = np.random.default_rng(seed)
        self._images = self._cache_all() if cache_images else None

    def _set_records(self, records: dict[str, np.ndarray]) -> None:
        self.im_files = [str(f) for f in records["im_files"]]
        self.shapes = records["shapes"].astype(np.int64)
        parts = np.split(records["labels"], np.cumsum(records["counts"])[:-1])
        self.labels = [
            {"cls": p[:, :1].copy(), "bboxes": p[:, 1:].copy(), "im_file": f, "ori_shape": tuple(int(v) for v in s)}
            for p, f, s in zip(parts, self.im_files, self.shapes)
        ]

    def _cache_all(self) -> list[np.ndarray | None]:
        with ThreadPoolExecutor(max_workers=min(8, os.cpu_count() or 1)) as pool:
            return list(pool.map(self._read_resized, range(len(self))))

    def __len__(self) -> int:
        return len(self.im_files)

    # ------------------------------------------------------------------ loading
    def _read_resized(self, i: int) -> np.ndarray | None:
        img = read_image(self.im_files[i])
        return None if img is None else resize_long_side(img, self.imgsz, self.augment)[0]

    def _source(self, i: int):
        """Image ``i`` resized to the long side ``imgsz`` with its boxes as pixel corners.

        Returns ``(img, cls (n,), corners (n, 4, 2), area0 (n,), index)``; an image that fails to
        load (changed since the scan) is replaced by a random other one, with a warning.
        """
        for _ in range(MAX_LOAD_RETRIES):
            img = self._images[i] if self._images is not None else self._read_resized(i)
            if img is not None:
                break
            self.report.add("load_failed", self.im_files[i], "unreadable at load time")
            warnings.warn(f"{self.im_files[i]}: failed to load, replaced by another image", stacklevel=2)
            i = int(self.rng.integers(len(self)))
        else:
            raise RuntimeError(f"{MAX_LOAD_RETRIES} images in a row failed to load; last {self.im_files[i]}")
        h, w = img.shape[:2]
        lab = self.labels[i]
        b = lab["bboxes"].astype(np.float64)
        if self.task == "detect":
            corners = xyxy2corners(xywh2xyxy(b * [w, h, w, h]))
        else:
            corners = xywhr2corners(b * [w, h, w, h, 1.0])
        return img, lab["cls"][:, 0].copy(), corners, corner_area(self.task, corners), i

    # ------------------------------------------------------------------ samples
    def _plain(self, i: int, shape: tuple[int, int]):
        """Letterbox image ``i`` to ``shape``: ``(img, cls, corners, area0, ratio_pad, index)``."""
        img, cls, corners, area0, i = self._source(i)
        h0, w0 = (int(v) for v in self.shapes[i])
        img_lb, (gh, gw), (left, top) = letterbox(img, shape, scaleup=False)
        corners = corners * np.array([gw, gh], np.float32) + np.array([left, top], np.float32)
        # total gain from original pixels: the load resize times the letterbox resize
        ratio = (float(gh * img.shape[0] / h0), float(gw * img.shape[1] / w0))
        return img_lb, cls, corners, area0 * gw * gh, (ratio, (left, top)), i

    def _geometric(self, i: int):
        """Mosaic or letterbox, then the random affine: the geometric part of a training sample."""
        hyp, s = self.hyp, self.imgsz
        if self.mosaic_enabled and self.rng.random() < hyp["mosaic"]:
            idx = [i, *self.rng.integers(0, len(self), 3).tolist()]
            sources = [self._source(j)[:4] for j in idx]
            img, cls, corners, area0 = mosaic4(sources, s, self.rng, self.task)
            gain = s / float(self.shapes[i].max())
            ratio_pad = ((gain, gain), (0.0, 0.0))
        else:
            img, cls, corners, area0, ratio_pad, i = self._plain(i, (s, s))
        img, cls, corners, area0 = random_affine(
            img,
            cls,
            corners,
            area0,
            self.rng,
            (s, s),
            self.task,
            hyp["degrees"],
            hyp["translate"],
            hyp["scale"],
            hyp["shear"],
        )
        return img, cls, corners, ratio_pad, i

    def _train_sample(self, i: int):
        img, cls, corners, ratio_pad, i = self._geometric(i)
        if self.mosaic_enabled and self.hyp["mixup"] > 0 and self.rng.random() < self.hyp["mixup"]:
            img2, cls2, corners2, _, _ = self._geometric(int(self.rng.integers(len(self))))
            img = mixup_images(img, img2, self.rng)
            cls, corners = np.concatenate((cls, cls2)), np.concatenate((corners, corners2))
        return img, cls, corners, ratio_pad, i

    def _photometric(self, img: np.ndarray, corners: np.ndarray):
        hyp = self.hyp
        img = augment_hsv(img, self.rng, hyp["hsv_h"], hyp["hsv_s"], hyp["hsv_v"])
        if self.rng.random() < hyp["fliplr"]:
            img, corners = flip_lr(img, corners)
        if self.rng.random() < hyp["flipud"]:
            img, corners = flip_ud(img, corners)
        return img, corners

    def __getitem__(self, index: int) -> dict[str, Any]:
        if self.augment and not self.rect:
            img, cls, corners, ratio_pad, i = self._train_sample(index)
        else:
            shape = self._rect_shape(index) if self.rect else self.shape
            img, cls, corners, _, ratio_pad, i = self._plain(index, shape)
        if self.augment:
            img, corners = self._photometric(img, corners)
        return self._format(img, cls, corners, ratio_pad, i)

    def _rect_shape(self, index: int) -> tuple[int, int]:
        """The letterbox (h, w) of the batch holding ``index`` (rect mode)."""
        if self.batch_shapes is None:
            raise RuntimeError("YOLODataset: rect mode without batch shapes (built with rect=False?)")
        h, w = self.batch_shapes[index // self.batch_size]
        return h, w

    def _format(self, img, cls, corners, ratio_pad, i) -> dict[str, Any]:
        h, w = img.shape[:2]
        if self.task == "detect":
            xyxy = corners2xyxy(corners).clip(0, [w, h, w, h])
            boxes = np.concatenate(((xyxy[:, :2] + xyxy[:, 2:]) / 2, xyxy[:, 2:] - xyxy[:, :2]), 1) / [w, h, w, h]
        else:
            boxes = corners2xywhr(corners).astype(np.float64) / [w, h, w, h, 1.0]
        img = np.ascontiguousarray(img[..., ::-1].transpose(2, 0, 1))  # BGR HWC -> RGB CHW
        return {
            "img": torch.from_numpy(img),
            "cls": torch.from_numpy(np.asarray(cls, np.float32).reshape(-1, 1)),
            "bboxes": torch.from_numpy(np.asarray(boxes, np.float32).reshape(-1, 4 if self.task == "detect" else 5)),
            "im_file": self.im_files[i],
            "ori_shape": tuple(int(v) for v in self.shapes[i]),
            "ratio_pad": ratio_pad,
        }

    # ------------------------------------------------------------------ batching and control
    @staticmethod
    def collate_fn(batch: list[dict[str, Any]]) -> dict[str, Any]:
        """Stack images; concatenate boxes with ``batch_idx`` telling which image each belongs to."""
        counts = [len(b["cls"]) for b in batch]
        return {
            "img": torch.stack([b["img"] for b in batch]),
            "batch_idx": torch.repeat_interleave(
                torch.arange(len(batch), dtype=torch.float32), torch.tensor(counts, dtype=torch.long)
            ),
            "cls": torch.cat([b["cls"] for b in batch]),
            "bboxes": torch.cat([b["bboxes"] for b in batch]),
            "im_file": [b["im_file"] for b in batch],
            "ori_shape": [b["ori_shape"] for b in batch],
            "ratio_pad": [b["ratio_pad"] for b in batch],
        }

    @property
    def mosaic_enabled(self) -> bool:
        return bool(self._mosaic_on.item())

    def close_mosaic(self) -> None:
        """Turn mosaic and mixup off (for the last ``close_mosaic`` epochs).

        The flag lives in shared memory, so persistent worker processes see it from the next
        sample they build; batches already prefetched keep their mosaics.
        """
        self._mosaic_on.fill_(0)

    def reseed(self, seed: int) -> None:
        """Restart the augmentation RNG (called in each worker process)."""
        self.rng = np.random.default_rng(seed)

    def __repr__(self) -> str:
        return (
            f"YOLODataset({self.report.name!r}, {len(self)} images, task={self.task}, imgsz={self.imgsz}, "
            f"augment={self.augment}, rect={self.rect})"
        )
