"""Reference equivalence: the de-facto YOLOv8 state dicts load 1:1 and reproduce its outputs."""

import pytest
import torch

from uadlib import build_model
from uadlib.models import StateDictMismatch, import_state_dict

# The raw maps agree to 1e-4 on every CPU measured. A decoded box side is a stride (up to 32) times an
# expectation over the DFL bins, so that agreement becomes a few 1e-4 px after decoding (4-5 float32
# steps at 480 px); boxes are held to 1e-3 px, class scores (in [0, 1]) to 1e-5.
BOX_TOL_PX, SCORE_TOL = 1e-3, 1e-5


def _assert_decoded_close(out, want):
    assert (out[:, :4] - want[:, :4]).abs().max() <= BOX_TOL_PX
    assert (out[:, 4:] - want[:, 4:]).abs().max() <= SCORE_TOL


FIXTURES = [("yolov8n_nc4.pt", "yolov8n.yaml"), ("yolov8n-obb_nc2.pt", "yolov8n-obb.yaml")]


@pytest.fixture(scope="module", params=FIXTURES, ids=[f[1] for f in FIXTURES])
def loaded(request, reference):
    fname, cfg = request.param
    data = reference(fname)
    model = build_model(cfg, nc=data["nc"])
    model.load_state_dict(data["state_dict"], strict=True)  # strict keys and shapes
    return model, data


def test_eval_output_matches_reference(loaded):
    model, data = loaded
    model.eval()
    with torch.no_grad():
        out = model(data["input"])
    assert out.shape == data["eval_out"].shape
    _assert_decoded_close(out, data["eval_out"])


def test_train_output_matches_reference(loaded):
    model, data = loaded
    model.train()
    with torch.no_grad():
        maps = model(data["input"])
    assert len(maps) == len(data["train_out"])
    for got, want in zip(maps, data["train_out"]):
        assert got.shape == want.shape
        assert (got - want).abs().max() <= 1e-4


def test_import_state_dict_accepts_wrapped_and_prefixed_dicts(reference):
    data = reference("yolov8n_nc4.pt")
    model = build_model("yolov8n.yaml", nc=4)
    wrapped = {"model": {f"module.{k}": v for k, v in data["state_dict"].items()}}
    import_state_dict(model, wrapped)
    model.eval()
    with torch.no_grad():
        _assert_decoded_close(model(data["input"]), data["eval_out"])


def test_import_state_dict_lists_missing_unexpected_and_mismatched_keys(reference):
    data = reference("yolov8n_nc4.pt")
    state = dict(data["state_dict"])
    state.pop("model.0.conv.weight")
    state["model.99.extra"] = torch.zeros(1)
    model = build_model("yolov8n.yaml", nc=4)
    with pytest.raises(StateDictMismatch) as err:
        import_state_dict(model, state)
    msg = str(err.value)
    assert "1 missing keys: model.0.conv.weight" in msg and "1 unexpected keys: model.99.extra" in msg
    other = build_model("yolov8n.yaml", nc=7)  # class branch shapes differ
    with pytest.raises(StateDictMismatch, match=r"shape mismatches: model\.22\.cv3\.0\.2\.weight \(4, 64, 1, 1\)"):
        import_state_dict(other, data["state_dict"])
