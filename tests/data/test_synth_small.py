"""The small-object set: the depth knobs of uad_scene and the shipped synth-uad-small.yaml."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from uadlib.core.resources import local_or_shipped
from uadlib.data.synth import uad_scene


def _sizes(n_scenes: int, imgsz: int, **kwargs) -> np.ndarray:
    out = []
    for seed in range(n_scenes):
        _, lab = uad_scene(np.random.default_rng(seed), imgsz, merge_classes=True, **kwargs)
        out.append(np.sqrt(lab[:, 3] * lab[:, 4]) * imgsz)  # COCO's size measure: sqrt of the box area
    return np.concatenate(out)


def _small_spec() -> dict:
    found = local_or_shipped("data", "synth-uad-small.yaml")
    assert found is not None
    spec = dict(yaml.safe_load(found.read_text(encoding="utf-8"))["synth"])
    assert spec.pop("kind") == "uad"
    return spec


def test_the_shipped_small_set_is_mostly_under_32_px():
    spec = _small_spec()
    imgsz = spec.pop("imgsz")
    for key in ("n_train", "n_val", "seed", "merge_classes"):
        spec.pop(key)
    small = _sizes(20, imgsz, **spec)
    default = _sizes(20, imgsz)
    assert (small < 32).mean() > 0.75  # most obstacles small, as on UAD
    assert (default < 32).mean() < 0.6  # which the default depths are not
    assert np.median(small) < 0.5 * np.median(default)


def test_nearer_limit_and_bias_move_objects_away():
    near = _sizes(15, 128, far_bias=1.0, nearest=1.0)
    far = _sizes(15, 128, far_bias=1.0, nearest=0.3)
    assert np.median(far) < np.median(near)


@pytest.mark.parametrize(("key", "value"), [("far_bias", 0.0), ("far_bias", -1.0), ("nearest", 0.0), ("nearest", 1.5)])
def test_bad_depth_knobs_are_refused(key, value):
    with pytest.raises(ValueError, match="far_bias > 0 and 0 < nearest <= 1"):
        uad_scene(np.random.default_rng(0), 64, **{key: value})
