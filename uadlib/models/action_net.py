"""The action-decision network of paper 001 (Sec. 2.1, Fig. 2; after ADNet).

Three convolutions, each followed by ReLU, local response normalisation and max-pooling (the first
layers of VGG-M), then two fully connected layers with ReLU and dropout (FC4, FC5). FC5's output is
concatenated with the action history (the last ``k`` actions, one-hot) and two heads read it: the
action layer (FC6, a softmax over the actions) and, as in ADNet, a confidence layer (FC7, a softmax
over background / target) that the tracker uses to decide when to re-detect.

The paper initialises the convolutions from a pretrained VGG-M; none is available offline, so every
layer starts from scratch (Kaiming-uniform convolutions, PyTorch's default linear initialisation).

Shapes: patch (B, 3, P, P) float in 0..255, history (B, k * A) -> action logits (B, A), confidence
logits (B, 2). The patch is scaled to [-0.5, 0.5] inside the network so the deployment side feeds
raw pixels.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import torch
from torch import nn

# the seam: the action set is defined once, beside the tracker that reads the exported file
from uadlib.track.actions import DEFAULT_HISTORY, N_ACTIONS


@dataclass(frozen=True)
class ActionNetConfig:
    """Layer sizes. ``vgg_m()`` gives ADNet's (112 px, 96-256-512 channels); the default is a CPU-sized version."""

    patch_size: int = 64
    channels: tuple[int, int, int] = (16, 32, 64)
    kernels: tuple[int, int, int] = (7, 5, 3)
    strides: tuple[int, int, int] = (2, 1, 1)
    fc: int = 128
    dropout: float = 0.5
    n_actions: int = N_ACTIONS
    history: int = DEFAULT_HISTORY

    @classmethod
    def vgg_m(cls) -> ActionNetConfig:
        return cls(patch_size=112, channels=(96, 256, 512), strides=(2, 2, 1), fc=512)

    @classmethod
    def from_dict(cls, d: dict) -> ActionNetConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"action net: unknown keys {unknown} (known: {sorted(known)})")
        out = dict(d)
        for key in ("channels", "kernels", "strides"):
            if key in out:
                out[key] = tuple(int(v) for v in out[key])
                if len(out[key]) != 3:
                    raise ValueError(f"action net: {key} needs 3 values, got {d[key]!r}")
        cfg = cls(**out)
        if cfg.patch_size < 16 or cfg.fc < 1 or not 0 <= cfg.dropout < 1 or cfg.history < 0:
            raise ValueError(f"action net: bad sizes {asdict(cfg)}")
        return cfg

    def to_dict(self) -> dict:
        d = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


class CrossChannelLRN(nn.Module):
    """Local response normalisation across channels, ``x / (k + alpha / n * sum_window x^2) ** beta``.

    The same numbers as ``nn.LocalResponseNorm`` (window of ``n`` channels, zero-padded ``n // 2``
    before and ``(n - 1) // 2`` after), computed as a sum of ``n`` shifted slices: about twice as fast
    on a CPU as torch's pooling-based version, and exported as plain ONNX arithmetic.
    Shape: (B, C, H, W) -> (B, C, H, W).
    """

    def __init__(self, size: int = 5, alpha: float = 1e-4, beta: float = 0.75, k: float = 2.0):
        super().__init__()
        self.size, self.alpha, self.beta, self.k = size, alpha, beta, k

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        c = x.shape[1]
        sq = nn.functional.pad(x * x, (0, 0, 0, 0, self.size // 2, (self.size - 1) // 2))
        window = sq[:, 0:c]
        for i in range(1, self.size):
            window = window + sq[:, i : i + c]
        return x / (self.k + self.alpha / self.size * window).pow(self.beta)


def _conv_block(c_in: int, c_out: int, k: int, s: int, pool: bool) -> nn.Sequential:
    layers: list[nn.Module] = [nn.Conv2d(c_in, c_out, k, s), nn.ReLU(inplace=True)]
    layers.append(CrossChannelLRN(size=5, alpha=1e-4, beta=0.75, k=2.0))  # VGG-M's LRN settings
    if pool:
        layers.append(nn.MaxPool2d(3, 2))
    return nn.Sequential(*layers)


class ActionNet(nn.Module):
    """(B, 3, P, P) patch, (B, k*A) history -> (B, A) action logits, (B, 2) confidence logits."""

    def __init__(self, config: ActionNetConfig | None = None):
        super().__init__()
        self.config = cfg = config or ActionNetConfig()
        c1, c2, c3 = cfg.channels
        k1, k2, k3 = cfg.kernels
        s1, s2, s3 = cfg.strides
        # VGG-M: conv1 and conv2 pool, conv3 is followed by the (here also pooled when large) flatten
        self.conv1 = _conv_block(3, c1, k1, s1, pool=True)
        self.conv2 = _conv_block(c1, c2, k2, s2, pool=True)
        self.conv3 = _conv_block(c2, c3, k3, s3, pool=False)
        try:
            with torch.no_grad():
                flat = self._features(torch.zeros(1, 3, cfg.patch_size, cfg.patch_size)).shape[1]
        except RuntimeError:
            raise ValueError(
                f"action net: a {cfg.patch_size} px patch is too small for kernels {cfg.kernels} "
                f"and strides {cfg.strides}"
            ) from None
        self.fc4 = nn.Sequential(nn.Linear(flat, cfg.fc), nn.ReLU(inplace=True), nn.Dropout(cfg.dropout))
        self.fc5 = nn.Sequential(nn.Linear(cfg.fc, cfg.fc), nn.ReLU(inplace=True), nn.Dropout(cfg.dropout))
        hist = cfg.history * cfg.n_actions
        self.fc6 = nn.Linear(cfg.fc + hist, cfg.n_actions)  # action layer
        self.fc7 = nn.Linear(cfg.fc + hist, 2)  # confidence: background / target

    def _features(self, patch: torch.Tensor) -> torch.Tensor:
        x = patch / 255.0 - 0.5
        return self.conv3(self.conv2(self.conv1(x))).flatten(1)

    def forward(self, patch: torch.Tensor, history: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = self.fc5(self.fc4(self._features(patch)))  # (B, fc)
        x = torch.cat([x, history], dim=1)  # (B, fc + k*A): FC5 joined with the action history
        return self.fc6(x), self.fc7(x)


class ActionNetProbabilities(nn.Module):
    """The exported form: softmax over the actions (B, A) and the target probability (B,)."""

    def __init__(self, net: ActionNet):
        super().__init__()
        self.net = net

    def forward(self, patch: torch.Tensor, history: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        logits, conf = self.net(patch, history)
        return torch.softmax(logits, dim=1), torch.softmax(conf, dim=1)[:, 1]
