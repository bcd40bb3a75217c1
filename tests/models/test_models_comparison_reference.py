"""The comparison-zoo models that share the de-facto YOLOv8 key layout load its state dicts 1:1.

``comparison_reference.pt`` was made once with the de-facto implementation (release 8.4.190, not a
dependency of uadlib): YOLO11n, YOLOv6n, YOLOv9t and YOLOv10n built there from their published
YAMLs at nc=1, every floating-point tensor filled by :func:`fill` below (the DFL projection kept),
and each model run in eval mode on one seeded 64 x 64 input (YOLOv10n with its NMS-free
one-to-one output switched on). It holds each model's state-dict keys with their shapes and the
output, no weights: the test rebuilds the same weights from the keys alone, loads them into the
zoo model strictly (every key, every shape) and compares the outputs.
"""

from __future__ import annotations

import math
import zlib
from pathlib import Path

import pytest
import torch

from uadlib import build_model
from uadlib.models import import_state_dict

REFERENCE = torch.load(Path(__file__).parent / "comparison_reference.pt", weights_only=True)


def fill(key: str, shape: tuple[int, ...]) -> torch.Tensor:
    """A tensor for ``key`` that depends on its name and shape only: BN scales and variances in
    [0.5, 1.5), weights ~ N(0, 1 / fan_in), other vectors ~ N(0, 0.01)."""
    g = torch.Generator().manual_seed(zlib.crc32(key.encode()))
    if key.endswith("running_var") or (key.endswith("weight") and len(shape) == 1):
        return 0.5 + torch.rand(shape, generator=g)
    if len(shape) >= 2:
        return torch.randn(shape, generator=g) / math.sqrt(math.prod(shape[1:]))
    return 0.1 * torch.randn(shape, generator=g)


@pytest.mark.parametrize("name", sorted(REFERENCE["models"]))
def test_reference_state_dict_loads_key_for_key_and_reproduces_the_output(name):
    ref = REFERENCE["models"][name]
    model = build_model(name, nc=REFERENCE["nc"])
    own = model.state_dict()
    shapes = {k: tuple(s) for k, s in ref["keys"]}
    assert {k: tuple(v.shape) for k, v in own.items()} == shapes  # the same keys, the same shapes
    state = {k: v if not v.is_floating_point() or "dfl" in k else fill(k, shapes[k]) for k, v in own.items()}
    import_state_dict(model, state, strict=True)
    x = torch.rand(1, 3, REFERENCE["imgsz"], REFERENCE["imgsz"], generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        y = model.eval()(x)
    y = y[0] if isinstance(y, list | tuple) else y
    expected = ref["output"]
    assert y.shape == expected.shape
    scale = expected.abs().amax()  # boxes in pixels, scores in [0, 1]
    assert (y - expected).abs().max() <= 1e-5 * scale, float((y - expected).abs().max())
