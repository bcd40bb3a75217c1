"""Per-sample seeded augmentation and the epoch-aware sampler that makes training resumable exactly.

Each training sample ``i`` of epoch ``e`` draws its augmentation (mosaic partners, affine, HSV,
flips) from ``numpy.random.default_rng([seed, e, i])``. The sample is then a pure function of
``(seed, epoch, index)``: it does not depend on which worker process builds it, on how many
workers there are, or on what was drawn before. The shuffle order of an epoch is likewise a pure
function of ``(seed, epoch)`` (``DistributedSampler``'s rule). A run resumed at epoch ``e`` therefore
sees exactly the batches the uninterrupted run would have seen, without saving any loader state.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, Protocol

import numpy as np
from torch.utils.data import Dataset, DistributedSampler


class EpochSampler(DistributedSampler):
    """A ``DistributedSampler`` (also for one process) that yields ``(index, epoch)`` pairs.

    Call :meth:`set_epoch` before every epoch, as with ``DistributedSampler``; the pairs tell
    :class:`SeededDataset` which generator to use for each sample.
    """

    def __init__(
        self,
        dataset: Dataset,
        num_replicas: int = 1,
        rank: int = 0,
        shuffle: bool = True,
        seed: int = 0,
        drop_last: bool = False,
    ):
        super().__init__(dataset, num_replicas=num_replicas, rank=rank, shuffle=shuffle, seed=seed, drop_last=drop_last)

    def __iter__(self) -> Iterator[tuple[int, int]]:
        epoch = int(self.epoch)
        for i in super().__iter__():
            yield (int(i), epoch)


class RngDataset(Protocol):
    """A map-style dataset that draws its randomness from its ``rng`` attribute (as ``YOLODataset`` does)."""

    rng: np.random.Generator

    def __len__(self) -> int: ...

    def __getitem__(self, index: int) -> Any: ...


class SeededDataset(Dataset):
    """Wraps a dataset with a numpy ``rng`` attribute; reseeds it per sample from ``(seed, epoch, index)``.

    Indexing with a plain ``int`` uses epoch 0. Attributes of the wrapped dataset (``collate_fn``,
    ``labels``, ``close_mosaic`` ...) are reachable through the wrapper.
    """

    def __init__(self, dataset: RngDataset, seed: int = 0):
        self.dataset, self.seed = dataset, int(seed)

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, key: int | tuple[int, int]) -> Any:
        index, epoch = (key, 0) if isinstance(key, (int, np.integer)) else key
        self.dataset.rng = np.random.default_rng([self.seed, int(epoch), int(index)])
        return self.dataset[int(index)]

    @property
    def collate_fn(self):
        return self.dataset.collate_fn

    def __getattr__(self, name: str) -> Any:
        if name in ("dataset", "seed"):  # not set yet (unpickling in a worker): avoid recursion
            raise AttributeError(name)
        return getattr(self.dataset, name)
