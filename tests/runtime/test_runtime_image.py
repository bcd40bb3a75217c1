"""Images are converted to H x W x 3 uint8 BGR, or refused with one clear line."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from uadlib.runtime import RuntimeInputError, as_bgr8, read_image


def test_bgr_uint8_passes_through_untouched():
    img = np.zeros((10, 12, 3), np.uint8)
    assert as_bgr8(img) is img


def test_non_contiguous_views_are_made_contiguous():
    img = np.random.default_rng(0).integers(0, 256, (10, 12, 3), dtype=np.uint8)[:, ::-1]
    out = as_bgr8(img)
    assert out.flags.c_contiguous
    np.testing.assert_array_equal(out, img)


@pytest.mark.parametrize("shape", [(10, 12), (10, 12, 1)])
def test_gray_becomes_bgr(shape):
    img = np.arange(120, dtype=np.uint8).reshape(shape)
    out = as_bgr8(img)
    assert out.shape == (10, 12, 3)
    np.testing.assert_array_equal(out[..., 0], img.reshape(10, 12))
    np.testing.assert_array_equal(out[..., 0], out[..., 2])


def test_bgra_drops_alpha():
    img = np.random.default_rng(1).integers(0, 256, (8, 9, 4), dtype=np.uint8)
    np.testing.assert_array_equal(as_bgr8(img), img[..., :3])


def test_16_bit_is_scaled_to_8_bit():
    img = np.array([[0, 257, 65535, 32896]], np.uint16)
    out = as_bgr8(img)
    np.testing.assert_array_equal(out[0, :, 0], [0, 1, 255, 128])


def test_small_integer_types_in_range_are_accepted():
    img = np.full((4, 4, 3), 200, np.int64)
    assert as_bgr8(img).dtype == np.uint8


@pytest.mark.parametrize(
    "img,match",
    [
        (np.zeros((4, 4, 3), np.float32), "float images are not accepted"),
        (np.zeros((4, 4, 3), bool), "bool images are not accepted"),
        (np.full((4, 4, 3), 300, np.int32), "outside 0..255"),
        (np.zeros((0, 4, 3), np.uint8), "empty array"),
        (np.zeros((4, 4, 2), np.uint8), "got shape"),
        (np.zeros((2, 4, 4, 3), np.uint8), "got shape"),
        ([[1, 2], [3, 4]], "got list"),
        ("image.jpg", "got str"),
    ],
)
def test_bad_images_raise_one_clear_line(img, match):
    with pytest.raises(RuntimeInputError, match=match) as info:
        as_bgr8(img)
    assert "\n" not in str(info.value)


def test_read_image(tmp_path):
    img = np.random.default_rng(2).integers(0, 256, (20, 30, 3), dtype=np.uint8)
    cv2.imwrite(str(tmp_path / "ä.png"), img)
    np.testing.assert_array_equal(read_image(tmp_path / "ä.png"), img)
    cv2.imwrite(str(tmp_path / "deep.png"), (img.astype(np.uint16) * 257))
    np.testing.assert_array_equal(read_image(tmp_path / "deep.png"), img)  # 16-bit read as 8-bit
    (tmp_path / "bad.jpg").write_bytes(b"not an image")
    (tmp_path / "empty.jpg").write_bytes(b"")
    assert read_image(tmp_path / "bad.jpg") is None
    assert read_image(tmp_path / "empty.jpg") is None
    assert read_image(tmp_path / "missing.jpg") is None
