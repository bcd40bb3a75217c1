"""The DataLoader for :class:`~uadlib.data.YOLODataset`: worker processes with seeded RNGs."""

from __future__ import annotations

import os
import random

import cv2
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler, get_worker_info


def _seed_worker(worker_id: int) -> None:
    """Run single-threaded, and seed Python, numpy and the dataset's RNG from the worker's torch seed.

    A worker is one of several processes loading in parallel: intra-op threads of its own (torch's
    and OpenCV's, each as many as the machine has cores by default) only oversubscribe the cores.
    OpenCV gets 0 ("run sequentially"), not 1: with its pthreads backend, 1 rebuilds the thread
    pool the fork inherited half-dead, which can deadlock the worker.

    torch gives each worker ``base_seed + worker_id`` with ``base_seed`` drawn from the loader's
    generator, so a fixed loader seed fixes every worker's augmentation stream.
    """
    torch.set_num_threads(1)
    cv2.setNumThreads(0)
    seed = torch.initial_seed() % 2**32
    random.seed(seed)
    np.random.seed(seed)
    info = get_worker_info()
    if info is not None and hasattr(info.dataset, "reseed"):
        info.dataset.reseed(seed)


def build_dataloader(
    dataset: Dataset,
    batch_size: int,
    workers: int | None = None,
    shuffle: bool = True,
    seed: int = 0,
    sampler: Sampler | None = None,
    drop_last: bool = False,
) -> DataLoader:
    """A DataLoader with the dataset's ``collate_fn``, seeded, with persistent workers.

    Args:
        dataset: usually a :class:`~uadlib.data.YOLODataset` (its ``collate_fn`` is used).
        batch_size: images per batch (per process when distributed).
        workers: worker processes (default ``min(8, cpu count)``; 0 loads in the main process).
        shuffle: reshuffle every epoch (ignored when a ``sampler`` is given; rectangular datasets
            must not be shuffled, their batch shapes follow the sorted order).
        seed: seeds the shuffle order and the workers' augmentation RNGs; distributed ranks
            (read from ``sampler.rank``) get ``seed + rank`` so their augmentations differ.
        sampler: e.g. a ``DistributedSampler``; the trainer calls its ``set_epoch`` each epoch.
        drop_last: drop the last incomplete batch.
    """
    if getattr(dataset, "rect", False) and (shuffle and sampler is None):
        raise ValueError("a rect=True dataset has per-batch shapes in sorted order: use shuffle=False")
    workers = min(8, os.cpu_count() or 1) if workers is None else max(0, int(workers))
    seed = int(seed) + int(getattr(sampler, "rank", 0))
    generator = torch.Generator()
    generator.manual_seed(seed)
    if workers == 0 and hasattr(dataset, "reseed"):
        dataset.reseed(seed)
    return DataLoader(
        dataset,
        batch_size=batch_size,
        shuffle=shuffle and sampler is None,
        sampler=sampler,
        num_workers=workers,
        collate_fn=getattr(dataset, "collate_fn", None),
        pin_memory=torch.cuda.is_available(),
        drop_last=drop_last,
        worker_init_fn=_seed_worker,
        generator=generator,
        persistent_workers=workers > 0,
    )
