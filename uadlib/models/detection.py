"""DetectionModel: the layer graph of a YAML config with a detection head at the end."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import cast

import torch
from torch import nn

from uadlib.core.log import get_logger
from uadlib.models.builder import ConfigError
from uadlib.models.graph import LayerGraph
from uadlib.models.summary import model_summary
from uadlib.nn.head import DetectionHead

LOG = get_logger(__name__)


class DetectionModel(LayerGraph):
    """A detector built from a YAML description whose last layer is a detection head.

    State-dict keys follow the reference layout (``model.{i}.conv.weight`` ...). Train mode
    returns the head's raw per-level maps; eval mode returns decoded predictions
    (B, 4 + nc [+ 1], A).
    """

    def __init__(
        self, cfg: str | Path | dict = "yolov8n.yaml", in_chs: int = 3, nc: int | None = None, activation=None
    ):
        super().__init__(cfg, in_chs, nc, activation)
        if self.layers[-1].out_channels is not None:
            raise ConfigError(f"{self.source}: the last layer must be a detection head, got {self.layers[-1].module}")
        if not isinstance(self._sources[-1], list):  # heads always take a list of levels
            self._sources[-1] = [self._sources[-1]]
        names = list(self.yaml.get("names") or [])
        # a YAML's names describe its own class count: with nc changed they no longer name the classes
        self.names = names if len(names) == self.yaml["nc"] else [str(i) for i in range(self.yaml["nc"])]
        self._init_head()

    @property
    def head(self) -> DetectionHead:
        # The last layer is the head (__init__ checks it ends the graph). The registered heads derive from
        # DetectionHead; any other head must expose the same attributes (nc, nl, stride, bias_init).
        return cast(DetectionHead, self.model[-1])

    @property
    def nc(self) -> int:
        return self.head.nc

    @property
    def stride(self) -> torch.Tensor:
        return self.head.stride

    @property
    def task(self) -> str:
        return "obb" if hasattr(self.head, "ne") else "detect"

    def _init_head(self) -> None:
        """YOLO BatchNorm settings everywhere, strides from a dry run, then the head's bias priors."""
        for m in self.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.eps, m.momentum = 1e-3, 0.03
        size = 256
        was_training = self.training
        self.eval()
        with torch.no_grad():
            feats = self._dry_run(size)
        self.train(was_training)
        stride = torch.tensor([size / f.shape[-2] for f in feats])
        head = self.head
        set_stride = getattr(head, "set_stride", None)
        if set_stride is not None:
            set_stride(stride)
        else:
            head.stride = stride
        head.bias_init()

    def _dry_run(self, size: int) -> list[torch.Tensor]:
        """The head's inputs for a blank image; a layer whose inputs do not fit is named with their shapes.

        Channel counts are checked while building; what only a forward shows (a Concat of maps of
        different sizes, a head fed levels it cannot take) is caught here, at build time, as a
        ConfigError naming the file, the layer and the shapes instead of a bare torch error mid-epoch.
        """
        entered: list[tuple[int, tuple]] = []
        hooks = [
            m.register_forward_pre_hook(lambda _m, args, i=i: entered.append((i, args)))
            for i, m in enumerate(self.model)
        ]
        try:
            return self.forward_features(torch.zeros(1, self.yaml["ch"], size, size))
        except RuntimeError as e:
            if not entered:
                raise
            i, args = entered[-1]
            rec = self.layers[i]
            first = (str(e).strip().splitlines() or [""])[0]
            raise ConfigError(
                f"{self.source}: layer {i} ({rec.module}, from {rec.source}) cannot take inputs of shapes "
                f"{_shapes(args[0] if len(args) == 1 else args)} in a {size}x{size} dry run: {first}"
            ) from None
        finally:
            for h in hooks:
                h.remove()

    def forward_features(self, x: torch.Tensor) -> list[torch.Tensor]:
        """The head's input feature maps (all layers but the head)."""
        return self._run(x, stop_at=len(self.model) - 1)

    def fuse(self) -> DetectionModel:
        """Fold BatchNorm into the preceding convolutions (in place); outputs are unchanged."""
        for m in self.modules():
            fuse = getattr(m, "fuse", None)
            if m is not self and callable(fuse):
                fuse()
        return self

    def info(self, imgsz: int = 640, verbose: bool = True) -> str:
        text = model_summary(self, imgsz)
        if verbose:
            LOG.info(text)
        return text

    def config(self) -> dict:
        """A copy of the model's YAML description (what checkpoints store)."""
        return copy.deepcopy(self.yaml)


def _shapes(x) -> str:
    """``(1, 64, 32, 32)`` for a tensor, ``[(...), (...)]`` for a list of them (batch dimension kept)."""
    if isinstance(x, torch.Tensor):
        return str(tuple(x.shape))
    return "[" + ", ".join(_shapes(t) for t in x) + "]"
