"""The runtime letterboxes exactly as validation did, and maps boxes back to the original pixels."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import torch

import uadlib.core.letterbox as core_lb
from uadlib.engine.validator import _unletterbox
from uadlib.runtime.preprocess import letterbox_to, to_input, unletterbox_points, unletterbox_xywhr, unletterbox_xyxy

# the module itself: the package binds the name "letterbox" to the function
augment = importlib.import_module("uadlib.data.augment.letterbox")


def test_data_augment_reexports_the_core_letterbox():
    assert augment.letterbox is core_lb.letterbox
    assert augment.resize_long_side is core_lb.resize_long_side
    assert augment.PAD_VALUE == core_lb.PAD_VALUE


@pytest.mark.parametrize("hw", [(200, 300), (240, 180), (160, 160), (90, 130), (641, 17)])
def test_square_letterbox_is_the_evaluation_datasets(images, hw):
    """The evaluation dataset: resize_long_side(imgsz) (no augment) then letterbox(scaleup=False)."""
    img = np.random.default_rng(sum(hw)).integers(0, 256, (*hw, 3), dtype=np.uint8)
    resized, _ = augment.resize_long_side(img, 160, augment=False)
    want, (gh, gw), (left, top) = augment.letterbox(resized, (160, 160), scaleup=False)
    got, lb = letterbox_to(img, (160, 160))
    np.testing.assert_array_equal(got, want)
    assert lb.gain == (gh * resized.shape[0] / hw[0], gw * resized.shape[1] / hw[1])
    assert lb.pad == (left, top) and lb.orig_shape == hw


@pytest.mark.parametrize("hw", [(200, 300), (300, 200), (100, 700), (50, 60)])
def test_rectangular_letterbox_fits_centres_and_pads(hw):
    img = np.full((*hw, 3), 7, np.uint8)
    out, lb = letterbox_to(img, (160, 224))
    assert out.shape == (160, 224, 3)
    r = min(160 / hw[0], 224 / hw[1])
    h1, w1 = round(hw[0] * r), round(hw[1] * r)
    ys, xs = np.nonzero((out != core_lb.PAD_VALUE).any(-1))
    assert (ys.max() - ys.min() + 1, xs.max() - xs.min() + 1) == (h1, w1)
    assert (xs.min(), ys.min()) == ((224 - w1) // 2, (160 - h1) // 2) == lb.pad
    np.testing.assert_allclose(lb.gain, (h1 / hw[0], w1 / hw[1]))


def test_input_tensor_is_rgb_over_255_like_validation():
    img = np.random.default_rng(0).integers(0, 256, (2, 32, 48, 3), dtype=np.uint8)
    x = to_input(list(img))
    want = torch.from_numpy(np.ascontiguousarray(img[..., ::-1].transpose(0, 3, 1, 2))).float() / 255
    assert x.dtype == np.float32 and x.flags.c_contiguous
    np.testing.assert_array_equal(x, want.numpy())


def test_inverse_maps_are_the_validators(images):
    img = images[0]  # 200 x 300
    _, lb = letterbox_to(img, (160, 160))
    rp = (lb.gain, lb.pad)
    xyxy = np.array([[10, 30, 90, 100], [0, 25, 160, 135]], np.float32)
    np.testing.assert_array_equal(
        unletterbox_xyxy(xyxy, lb, clip=False), _unletterbox(torch.from_numpy(xyxy), rp, False).numpy()
    )
    clipped = unletterbox_xyxy(np.array([[-5, 0, 170, 170]], np.float32), lb)
    assert clipped.min() >= 0 and clipped[0, 2] <= 300 and clipped[0, 3] <= 200
    xywhr = np.array([[80, 80, 40, 10, 0.7]], np.float32)
    np.testing.assert_array_equal(unletterbox_xywhr(xywhr, lb), _unletterbox(torch.from_numpy(xywhr), rp, True).numpy())


def test_points_round_trip(images):
    img = images[1]
    _, lb = letterbox_to(img, (160, 160))
    pts = np.random.default_rng(1).uniform(0, 180, (10, 2)).astype(np.float64)
    fwd = pts * [lb.gain[1], lb.gain[0]] + lb.pad
    np.testing.assert_allclose(unletterbox_points(fwd, lb), pts, atol=1e-9)
