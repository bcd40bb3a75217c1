import pytest
import torch
from torch import nn

from uadlib import build_model
from uadlib.nn.activation import activation_factory, make_activation


@pytest.mark.parametrize(
    ("spec", "cls"),
    [
        (True, nn.SiLU),
        ("SiLU", nn.SiLU),
        ("gelu", nn.GELU),
        ("nn.ReLU()", nn.ReLU),
        ("LeakyReLU", nn.LeakyReLU),
        ("nn.LeakyReLU(0.2)", nn.LeakyReLU),
        (False, nn.Identity),
        ("Identity", nn.Identity),
        (nn.GELU, nn.GELU),
    ],
)
def test_activation_specs(spec, cls):
    assert isinstance(make_activation(spec), cls)


def test_activation_arguments_are_literals_only():
    assert make_activation("nn.LeakyReLU(negative_slope=0.3)").negative_slope == 0.3
    with pytest.raises(ValueError, match="literals"):
        activation_factory("nn.LeakyReLU(__import__('os'))")
    with pytest.raises(KeyError, match="unknown activation 'Swish'"):
        activation_factory("Swish")


def _acts(model):
    return {type(m) for m in model.modules() if isinstance(m, nn.SiLU | nn.GELU | nn.ReLU)}


def test_two_models_with_different_activations_coexist():
    silu = build_model("yolov8n.yaml", nc=1)
    gelu = build_model("yolov8n.yaml", nc=1, activation="GELU")
    yaml_relu = build_model({**silu.config(), "activation": "nn.ReLU()"})
    assert _acts(silu) == {nn.SiLU} and _acts(gelu) == {nn.GELU} and _acts(yaml_relu) == {nn.ReLU}
    x = torch.rand(1, 3, 64, 64)
    gelu.load_state_dict(silu.state_dict())
    silu.eval(), gelu.eval()
    with torch.no_grad():
        assert not torch.allclose(silu.forward_features(x)[0], gelu.forward_features(x)[0])


def test_per_layer_activation_keyword():
    cfg = build_model("yolov8n.yaml", nc=1).config()
    cfg["backbone"][0] = [-1, 1, "Conv", [64, 3, 2, {"act": "GELU"}]]
    model = build_model(cfg)
    assert isinstance(model.model[0].act, nn.GELU) and isinstance(model.model[1].act, nn.SiLU)
