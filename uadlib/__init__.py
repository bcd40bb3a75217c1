"""uadlib: UAV and road-vehicle obstacle detection and avoidance.

The package root is a small facade: ``build_model``, ``load_model``, ``train``, ``val``,
``export_model`` and the runtime's ``Detector``. Each is resolved on first use, so ``import uadlib``
imports no torch: the deployment side (``uadlib.runtime``, ``uadlib.stereo``, ``uadlib.avoid``,
``uadlib.track``, ``uadlib.mapping``, ``uadlib.landing``, ``uadlib.road``) must run without it.
The export function is ``export_model``, not ``export``, which names the subpackage ``uadlib.export``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:  # what type checkers see; at run time __getattr__ imports these on first use
    from uadlib.engine.evaluate import train, val
    from uadlib.export.detector import export_detector as export_model
    from uadlib.models import build_model, load_model
    from uadlib.runtime.detector import Detector

# facade name -> (module, attribute)
_LAZY = {
    "build_model": ("uadlib.models", "build_model"),
    "load_model": ("uadlib.models", "load_model"),
    "train": ("uadlib.engine.evaluate", "train"),
    "val": ("uadlib.engine.evaluate", "val"),
    "export_model": ("uadlib.export.detector", "export_detector"),
    "Detector": ("uadlib.runtime.detector", "Detector"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value  # resolved once: later look-ups skip __getattr__
        return value
    raise AttributeError(f"module 'uadlib' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


__all__ = ["Detector", "build_model", "export_model", "load_model", "train", "val"]
