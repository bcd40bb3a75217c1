"""Augmentation geometry: after letterbox, affine, flips and mosaic, boxes still fit the pixels.

Each test draws filled shapes of known colours, runs the real pipeline and compares the output
boxes with the pixels of those colours in the output image.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from uadlib.core.boxes import xywhr2corners
from uadlib.data import YOLODataset
from uadlib.data.augment import letterbox
from uadlib.data.augment.affine import apply_affine, crop_boxes, random_affine_matrix, warp_image
from uadlib.data.augment.photometric import augment_hsv

NO_COLOUR = dict(hsv_h=0.0, hsv_s=0.0, hsv_v=0.0)
TOL = 1.6  # px: bilinear edge pixels and rounding


def _px_boxes(sample):
    h, w = sample["img"].shape[1:]
    b = sample["bboxes"].numpy().astype(np.float64) * [w, h, w, h]
    return np.stack((b[:, 0] - b[:, 2] / 2, b[:, 1] - b[:, 3] / 2, b[:, 0] + b[:, 2] / 2, b[:, 1] + b[:, 3] / 2), 1)


def _mask_bbox(mask):
    ys, xs = np.nonzero(mask)
    return np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], np.float64)


def _check_tight(sample, mask_of, margin=2):
    """Every box of class k tightly bounds the colour-k pixels in its neighbourhood."""
    h, w = sample["img"].shape[1:]
    for (c,), box in zip(sample["cls"].numpy().astype(int), _px_boxes(sample)):
        mask = mask_of(sample["img"], c)
        x1, y1 = int(max(0, np.floor(box[0]) - margin)), int(max(0, np.floor(box[1]) - margin))
        x2, y2 = int(min(w, np.ceil(box[2]) + margin)), int(min(h, np.ceil(box[3]) + margin))
        local = np.zeros_like(mask)
        local[y1:y2, x1:x2] = mask[y1:y2, x1:x2]
        assert local.any(), f"box {box} of class {c} covers no pixels of its colour"
        np.testing.assert_allclose(_mask_bbox(local), box, atol=TOL)


def test_letterbox_maps_points_and_pads_symmetrically():
    img = np.zeros((50, 100, 3), np.uint8)
    out, (gh, gw), (left, top) = letterbox(img, 80)
    assert out.shape == (80, 80, 3)
    assert (gh, gw) == (40 / 50, 80 / 100) and (left, top) == (0.0, 20.0)
    out, (gh, gw), (left, top) = letterbox(img, (64, 96), scaleup=False)  # fits at 0.96: shrinks only
    assert out.shape == (64, 96, 3) and gw == 96 / 100 and left == 0.0 and top == (64 - 48) // 2


@pytest.mark.parametrize("imgsz", [64, 160])
def test_eval_letterbox_boxes_tight_and_ratio_pad_maps_back(rect_dataset, mask_of, imgsz):
    boxes = [(10, 20, 50, 70), (70, 5, 120, 30), (0, 60, 30, 96)]
    ds = YOLODataset(rect_dataset(boxes), imgsz=imgsz, verbose=False, cache_labels=False)
    for i, orig in enumerate(boxes):
        s = ds[i]
        assert s["img"].shape == (3, imgsz, imgsz) and s["ori_shape"] == (96, 128)
        _check_tight(s, mask_of, margin=1)
        (gh, gw), (px, py) = s["ratio_pad"]
        back = (_px_boxes(s)[0] - [px, py, px, py]) / [gw, gh, gw, gh]
        np.testing.assert_allclose(back, orig, atol=1e-3)


@pytest.mark.parametrize(
    "hyp",
    [
        dict(degrees=0.0, translate=0.2, scale=0.5, shear=0.0),
        dict(degrees=30.0, translate=0.1, scale=0.0, shear=0.0),
        dict(degrees=0.0, translate=0.1, scale=0.0, shear=8.0),
        dict(degrees=15.0, translate=0.1, scale=0.3, shear=4.0),
    ],
)
def test_random_affine_boxes_tight(rect_dataset, mask_of, hyp):
    boxes = [(30, 20, 70, 60), (5, 10, 40, 90), (90, 50, 126, 80)]
    ds = YOLODataset(
        rect_dataset(boxes),
        imgsz=128,
        augment=True,
        verbose=False,
        cache_labels=False,
        hyp=dict(mosaic=0.0, fliplr=0.0, **NO_COLOUR, **hyp),
    )
    for seed in range(6):
        ds.reseed(seed)
        for i, (x1, y1, x2, y2) in enumerate(boxes):
            s = ds[i]
            _check_tight(s, mask_of)
            if len(s["cls"]) == 0 and hyp["scale"] == 0.0:  # dropped: (almost) nothing was left visible
                assert mask_of(s["img"], i).sum() < 0.1 * (x2 - x1) * (y2 - y1) + 2 * (x2 - x1 + y2 - y1)


@pytest.mark.parametrize("flip", ["fliplr", "flipud"])
def test_flips_boxes_tight(rect_dataset, mask_of, flip):
    boxes = [(10, 20, 50, 70), (70, 5, 120, 30)]
    hyp = dict(mosaic=0.0, translate=0.0, scale=0.0, fliplr=0.0, flipud=0.0, **NO_COLOUR)
    hyp[flip] = 1.0
    ds = YOLODataset(rect_dataset(boxes), imgsz=128, augment=True, hyp=hyp, verbose=False, cache_labels=False)
    plain = YOLODataset(ds.im_files, imgsz=128, verbose=False, cache_labels=False)
    for i in range(2):
        s, p = ds[i], plain[i]
        _check_tight(s, mask_of)
        expect = p["bboxes"].clone()
        axis = 0 if flip == "fliplr" else 1
        expect[:, axis] = 1 - expect[:, axis]
        np.testing.assert_allclose(s["bboxes"].numpy(), expect.numpy(), atol=1e-5)


def test_mosaic_boxes_tight_and_from_several_images(rect_dataset, mask_of):
    boxes = [(20, 15, 100, 80), (5, 5, 60, 60), (60, 30, 125, 90), (30, 40, 90, 95)]
    ds = YOLODataset(
        rect_dataset(boxes),
        imgsz=96,
        augment=True,
        verbose=False,
        cache_labels=False,
        hyp=dict(mosaic=1.0, fliplr=0.5, degrees=10.0, **NO_COLOUR),
    )
    n_boxes = []
    for seed in range(8):
        ds.reseed(seed)
        s = ds[seed % 4]
        assert s["img"].shape == (3, 96, 96)
        _check_tight(s, mask_of)
        n_boxes.append(len(s["cls"]))
    assert max(n_boxes) >= 3  # a mosaic shows several images


def _poly_mask(xywhr_px, shape):
    mask = np.zeros(shape, np.uint8)
    pts = xywhr2corners(np.asarray(xywhr_px, np.float64)[None])[0]
    cv2.fillPoly(mask, [np.round((pts - 0.5) * 16).astype(np.int32)], 1, cv2.LINE_8, 4)  # centres at +0.5
    return mask.astype(bool)


def _obb_boxes_px(sample):
    h, w = sample["img"].shape[1:]
    return sample["bboxes"].numpy().astype(np.float64) * [w, h, w, h, 1]


@pytest.mark.parametrize(
    "hyp",
    [
        dict(mosaic=0.0, degrees=0.0, translate=0.0, scale=0.0, fliplr=0.0),
        dict(mosaic=0.0, degrees=45.0, translate=0.05, scale=0.2, fliplr=0.5, flipud=0.5),
        dict(mosaic=0.0, degrees=20.0, translate=0.05, scale=0.0, shear=6.0),
    ],
)
def test_obb_augment_box_matches_drawn_rectangle(obb_dataset, mask_of, hyp):
    rects = [(64, 64, 50, 22, 0.4), (60, 70, 36, 30, 1.2), (64, 60, 44, 16, 2.6)]
    ds = YOLODataset(
        obb_dataset(rects),
        imgsz=128,
        task="obb",
        augment=True,
        verbose=False,
        cache_labels=False,
        hyp=dict(**NO_COLOUR, **hyp),
    )
    for seed in range(4):
        ds.reseed(seed)
        for i in range(len(rects)):
            s = ds[i]
            assert s["bboxes"].shape == (1, 5)
            r = s["bboxes"][0, 4].item()
            assert 0.0 <= r < np.pi / 2
            poly = _poly_mask(_obb_boxes_px(s)[0], (128, 128))
            drawn = mask_of(s["img"], i)
            iou = (poly & drawn).sum() / (poly | drawn).sum()
            # shear turns the rectangle into a parallelogram: its best rectangle fits less well
            assert iou > (0.8 if hyp.get("shear") else 0.88), iou


def test_obb_mosaic_boxes_cover_drawn_pixels(obb_dataset, mask_of):
    rects = [(64, 64, 56, 24, 0.5), (50, 60, 40, 30, 1.0), (70, 70, 60, 20, 2.0), (64, 64, 30, 30, 0.2)]
    ds = YOLODataset(
        obb_dataset(rects),
        imgsz=128,
        task="obb",
        augment=True,
        verbose=False,
        cache_labels=False,
        hyp=dict(mosaic=1.0, degrees=10.0, **NO_COLOUR),
    )
    seen = 0
    for seed in range(6):
        ds.reseed(seed)
        s = ds[seed % 4]
        for (c,), b in zip(s["cls"].numpy().astype(int), _obb_boxes_px(s)):
            poly = _poly_mask(b, (128, 128))
            near = cv2.dilate(poly.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
            drawn = mask_of(s["img"], c) & near
            assert (poly & drawn).sum() >= 0.9 * drawn.sum()  # the box holds the object's pixels
            assert (poly & drawn).sum() >= 0.4 * poly.sum()  # kept boxes are at least half visible
            seen += 1
    assert seen >= 6


def test_warp_image_matches_point_transform():
    """A single bright pixel moves where apply_affine sends its centre (edge-coordinate matrices)."""
    rng = np.random.default_rng(3)
    img = np.full((64, 64, 3), 114, np.uint8)  # the warp's border value: only the blob has weight
    img[20:24, 40:44] = 255
    for _ in range(5):
        m = random_affine_matrix(rng, (64, 64), (64, 64), degrees=40, translate=0.1, scale=0.3, shear=5)
        out = warp_image(img, m, (64, 64)).astype(np.float64) - 114
        centre = apply_affine(np.array([[[42.0, 22.0]] * 4], np.float32), m)[0, 0]
        ys, xs = np.nonzero(out[..., 0] > 0)
        weights = out[ys, xs, 0]
        np.testing.assert_allclose(
            [np.average(xs + 0.5, weights=weights), np.average(ys + 0.5, weights=weights)], centre, atol=0.35
        )


def test_crop_boxes_rules():
    corners = np.array([[[0, 0], [10, 0], [10, 10], [0, 10]], [[8, 0], [30, 0], [30, 10], [8, 10]]], np.float32)
    area0 = np.array([100.0, 220.0], np.float32)
    keep, out = crop_boxes("detect", corners, area0, (0.0, 0.0, 10.0, 10.0))
    # box 0 is untouched; box 1 keeps a 2 x 10 strip = 20 / 220 < 0.1 of its area -> dropped
    assert keep.tolist() == [True, False]
    np.testing.assert_allclose(out[0], corners[0])
    keep, out = crop_boxes("detect", corners, area0, (0.0, 0.0, 12.0, 10.0))  # 4 x 10 = 40 / 220 kept
    assert keep.tolist() == [True, True]
    np.testing.assert_allclose(out[1, :, 0], [8, 12, 12, 8])
    keep, _ = crop_boxes("obb", corners, area0, (0.0, 0.0, 20.0, 10.0))  # OBB: 12 / 22 visible >= 0.5
    assert keep.tolist() == [True, True]
    keep, _ = crop_boxes("obb", corners, area0, (0.0, 0.0, 16.0, 10.0))  # 8 / 22 < 0.5
    assert keep.tolist() == [True, False]


def test_hsv_value_gain_by_formula():
    img = np.full((4, 4, 3), (40, 80, 200), np.uint8)
    out = augment_hsv(img, np.random.default_rng(5), hgain=0.0, sgain=0.0, vgain=0.5)
    draws = np.random.default_rng(5)
    draws.uniform(0, 0), draws.uniform(1, 1)  # the hue and saturation draws (zero range)
    gv = draws.uniform(0.5, 1.5)
    hsv_in = cv2.cvtColor(img, cv2.COLOR_BGR2HSV).astype(np.float64)
    hsv_out = cv2.cvtColor(out, cv2.COLOR_BGR2HSV).astype(np.float64)
    assert abs(hsv_out[0, 0, 2] - min(255, int(hsv_in[0, 0, 2] * gv))) <= 1
    assert abs(hsv_out[0, 0, 0] - hsv_in[0, 0, 0]) <= 1
    assert augment_hsv(img, np.random.default_rng(0), 0.0, 0.0, 0.0) is img
