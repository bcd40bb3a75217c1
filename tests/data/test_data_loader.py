"""build_dataloader: two worker processes, seeded augmentation, close_mosaic across workers."""

from __future__ import annotations

import pytest
import torch

from uadlib.data import YOLODataset, build_dataloader

BIG = [(5, 5, 120, 90)] * 6  # one large box per image: a mosaic sample holds several boxes


@pytest.fixture
def train_set(rect_dataset):
    return YOLODataset(
        rect_dataset(BIG),
        imgsz=64,
        augment=True,
        verbose=False,
        cache_labels=False,
        hyp=dict(mosaic=1.0, scale=0.0, translate=0.0),
    )


def _epoch(loader):
    return [(b["img"].clone(), b["bboxes"].clone(), b["batch_idx"].clone()) for b in loader]


def test_two_workers_batches_and_seeded_reproducibility(train_set):
    loader = build_dataloader(train_set, batch_size=2, workers=2, shuffle=True, seed=7)
    assert loader.num_workers == 2 and loader.persistent_workers
    assert loader.pin_memory == torch.cuda.is_available()
    first = _epoch(loader)
    assert len(first) == 3
    for img, boxes, idx in first:
        assert img.shape == (2, 3, 64, 64) and img.dtype == torch.uint8
        assert boxes.shape[0] == idx.shape[0] and set(idx.tolist()) <= {0.0, 1.0}
    again = _epoch(build_dataloader(train_set, batch_size=2, workers=2, shuffle=True, seed=7))
    assert all(torch.equal(a[0], b[0]) and torch.equal(a[1], b[1]) for a, b in zip(first, again))
    other = _epoch(build_dataloader(train_set, batch_size=2, workers=2, shuffle=True, seed=8))
    assert not all(torch.equal(a[0], b[0]) for a, b in zip(first, other))
    second_epoch = _epoch(loader)  # persistent workers continue their streams: new augmentations
    assert not all(torch.equal(a[0], b[0]) for a, b in zip(first, second_epoch))


def test_close_mosaic_reaches_persistent_workers(train_set):
    loader = build_dataloader(train_set, batch_size=3, workers=2, shuffle=False, seed=0)
    per_image = [torch.bincount(idx.long(), minlength=3) for _, _, idx in _epoch(loader)]
    assert max(int(c.max()) for c in per_image) > 1
    train_set.close_mosaic()
    for _ in range(2):  # prefetched batches may predate the switch; the epoch after is clean
        per_image = [torch.bincount(idx.long(), minlength=3) for _, _, idx in _epoch(loader)]
    assert max(int(c.max()) for c in per_image) == 1


def test_rect_dataset_refuses_shuffle(rect_dataset):
    ds = YOLODataset(rect_dataset(BIG[:2]), imgsz=64, rect=True, verbose=False, cache_labels=False)
    with pytest.raises(ValueError, match="shuffle=False"):
        build_dataloader(ds, batch_size=2, workers=0, shuffle=True)
    batches = list(build_dataloader(ds, batch_size=2, workers=0, shuffle=False))
    assert batches[0]["img"].shape[0] == 2


def test_main_process_loading_is_seeded(train_set):
    a = _epoch(build_dataloader(train_set, batch_size=2, workers=0, seed=3))
    b = _epoch(build_dataloader(train_set, batch_size=2, workers=0, seed=3))
    assert all(torch.equal(x[0], y[0]) for x, y in zip(a, b))
