"""The action-decision network (paper 001, Fig. 2): shapes, gradients, configuration errors, ONNX parity."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from uadlib.export.action import export_action_net
from uadlib.models.action_net import ActionNet, ActionNetConfig, ActionNetProbabilities, CrossChannelLRN
from uadlib.track.actions import N_ACTIONS

SMALL = ActionNetConfig(patch_size=64, channels=(8, 16, 16), fc=32, history=4)


def _inputs(cfg: ActionNetConfig, batch: int = 3):
    g = torch.Generator().manual_seed(0)
    patch = torch.rand(batch, 3, cfg.patch_size, cfg.patch_size, generator=g) * 255
    hist = torch.zeros(batch, cfg.history * cfg.n_actions)
    hist[:, 2] = 1
    return patch, hist


def test_layers_follow_fig_2():
    net = ActionNet(SMALL)
    kinds = [type(m).__name__ for m in net.conv1] + [type(m).__name__ for m in net.conv3]
    assert kinds == ["Conv2d", "ReLU", "CrossChannelLRN", "MaxPool2d", "Conv2d", "ReLU", "CrossChannelLRN"]
    assert any(isinstance(m, torch.nn.Dropout) for m in net.fc4) and any(
        isinstance(m, torch.nn.Dropout) for m in net.fc5
    )
    # FC6 and FC7 read FC5 joined with the action history
    assert net.fc6.in_features == SMALL.fc + SMALL.history * N_ACTIONS == net.fc7.in_features
    assert net.fc6.out_features == N_ACTIONS and net.fc7.out_features == 2


@pytest.mark.parametrize("cfg", [SMALL, ActionNetConfig(), ActionNetConfig.vgg_m()])
def test_output_shapes(cfg):
    net = ActionNet(cfg).eval()
    logits, conf = net(*_inputs(cfg, 2))
    assert logits.shape == (2, cfg.n_actions) and conf.shape == (2, 2)
    probs, target = ActionNetProbabilities(net)(*_inputs(cfg, 2))
    torch.testing.assert_close(probs.sum(1), torch.ones(2))
    assert target.shape == (2,) and bool(((target >= 0) & (target <= 1)).all())


@pytest.mark.parametrize("size", [5, 4])
def test_lrn_matches_torch(size):
    x = torch.rand(2, 7, 5, 3, dtype=torch.float64) * 40
    want = torch.nn.LocalResponseNorm(size, alpha=1e-3, beta=0.75, k=2.0)(x)
    torch.testing.assert_close(CrossChannelLRN(size, alpha=1e-3, beta=0.75, k=2.0)(x), want)


def test_the_history_changes_the_decision():
    torch.manual_seed(0)
    net = ActionNet(SMALL).eval()
    patch, hist = _inputs(SMALL, 1)
    a, _ = net(patch, hist)
    b, _ = net(patch, torch.zeros_like(hist))
    assert not torch.allclose(a, b)


def test_backward_reaches_every_parameter():
    net = ActionNet(SMALL).train()
    logits, conf = net(*_inputs(SMALL))
    (logits.logsumexp(1).sum() + conf[:, 1].sum()).backward()
    missing = [n for n, p in net.named_parameters() if p.grad is None or not torch.any(p.grad != 0)]
    assert missing == []


def test_bad_configs_fail_in_one_line():
    with pytest.raises(ValueError, match="too small"):
        ActionNet(ActionNetConfig(patch_size=40))
    with pytest.raises(ValueError, match="unknown keys"):
        ActionNetConfig.from_dict({"patch": 64})
    with pytest.raises(ValueError, match="3 values"):
        ActionNetConfig.from_dict({"channels": [8, 16]})
    assert ActionNetConfig.from_dict(SMALL.to_dict()) == SMALL


def test_onnx_export_matches_torch_in_onnxruntime(tmp_path):
    import onnxruntime

    torch.manual_seed(0)
    net = ActionNet(SMALL).eval()
    path, worst = export_action_net(net, tmp_path / "a.onnx", alpha=0.05, context=1.25)
    assert worst < 1e-4
    sess = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    meta = sess.get_modelmeta().custom_metadata_map
    assert meta["patch_size"] == "64" and meta["alpha"] == "0.05" and meta["history"] == "4"
    patch, hist = _inputs(SMALL, 7)  # another batch size than the export's example: the batch is dynamic
    got_probs, got_conf = sess.run(None, {"patch": patch.numpy(), "history": hist.numpy()})
    with torch.no_grad():
        want_probs, want_conf = ActionNetProbabilities(net)(patch, hist)
    np.testing.assert_allclose(got_probs, want_probs.numpy(), atol=1e-5)
    np.testing.assert_allclose(got_conf, want_conf.numpy(), atol=1e-5)
