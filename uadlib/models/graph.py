"""LayerGraph: the layers of a YAML description, run in order with index wiring."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from uadlib.models.builder import build_layers
from uadlib.models.zoo import resolve_config


class LayerGraph(nn.Module):
    """Layers in YAML order under ``self.model`` (so keys read ``model.{i}...``), each fed by its ``from``."""

    def __init__(self, cfg: str | Path | dict, in_chs: int = 3, nc: int | None = None, activation=None):
        super().__init__()
        self.yaml, source = resolve_config(cfg)
        if nc is not None:
            self.yaml["nc"] = nc
        if activation is not None:
            self.yaml["activation"] = activation if isinstance(activation, str) else str(activation)
        self.yaml.setdefault("ch", in_chs)
        self.source = source
        self.model, self.layers, save = build_layers(self.yaml, self.yaml["ch"], source)
        self._sources = [r.source for r in self.layers]
        self._keep = [r.index in save for r in self.layers]

    def _run(self, x: torch.Tensor, stop_at: int | None = None):
        saved: dict[int, torch.Tensor] = {}
        for i, m in enumerate(self.model):
            src = self._sources[i]
            inp: torch.Tensor | list[torch.Tensor]  # one map, or a list of them (heads, Concat)
            if isinstance(src, list):
                inp = [x if j == i - 1 else saved[j] for j in src]
            elif src not in (i - 1, -1):
                inp = saved[src]
            else:
                inp = x
            if i == stop_at:
                return inp
            x = m(inp)
            if self._keep[i]:
                saved[i] = x
        return x

    def forward(self, x: torch.Tensor):
        return self._run(x)
