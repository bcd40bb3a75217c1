import pytest
import torch

from uadlib import build_model


def randomise_bn(model: torch.nn.Module, seed: int = 0, mean_std: float = 0.5, bias_std: float = 0.2) -> None:
    """Non-trivial BatchNorm statistics (drawn in each tensor's dtype), so that fusing has something to fold."""
    g = torch.Generator().manual_seed(seed)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            n = m.num_features
            m.running_mean.copy_(torch.randn(n, generator=g, dtype=m.running_mean.dtype) * mean_std)
            m.running_var.copy_(torch.rand(n, generator=g, dtype=m.running_var.dtype) + 0.5)
            m.weight.data.copy_(torch.rand(n, generator=g, dtype=m.weight.dtype) + 0.5)
            m.bias.data.copy_(torch.randn(n, generator=g, dtype=m.bias.dtype) * bias_std)


def fuse_error(model: torch.nn.Module, imgsz: int = 64) -> float:
    """Fuse ``model`` (eval mode, BN statistics randomised by the caller) and return the largest change
    of its output on a random image: boxes relative to the image size, scores as they are.

    Also asserts that the model had BatchNorm layers and that fusing folded every one of them."""
    x = torch.rand(1, 3, imgsz, imgsz)
    with torch.no_grad():
        before = model(x)
        n_bn = sum(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())
        after = model.fuse()(x)
    assert n_bn > 0 and not any(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())
    scale = torch.ones(before.shape[1], 1)
    scale[:4] = float(imgsz)  # boxes are in pixels
    return float(((before - after).abs() / scale).max())


def parameters_without_gradient(model: torch.nn.Module, imgsz: int = 64) -> list[str]:
    """Names of the trainable parameters that one backward pass of a training-mode forward leaves without a gradient."""
    out = model.train()(torch.rand(2, 3, imgsz, imgsz))
    sum(o.float().pow(2).mean() for o in out).backward()
    return [n for n, p in model.named_parameters() if p.requires_grad and p.grad is None]


@pytest.mark.parametrize("cfg", ["yolov8n.yaml", "yolov8n-obb.yaml", "yolov5s.yaml"])
def test_fuse_keeps_outputs(cfg):
    torch.manual_seed(0)
    model = build_model(cfg, nc=3).eval()
    randomise_bn(model)
    assert fuse_error(model, 128) <= 1e-4


def test_fuse_is_exact_in_float64():
    model = build_model("yolov8n.yaml", nc=2).double().eval()
    randomise_bn(model)
    x = torch.rand(1, 3, 64, 64, dtype=torch.float64)
    with torch.no_grad():
        before = model(x)
        after = model.fuse()(x)
    assert (before - after).abs().max() <= 1e-9
