"""uadlib: UAV and road-vehicle obstacle detection and avoidance.

The package root imports nothing heavy: the deployment side (``uadlib.runtime``, ``uadlib.stereo``,
``uadlib.avoid``, ``uadlib.track``, ``uadlib.mapping``, ``uadlib.landing``, ``uadlib.road``) must run without torch,
so the torch-backed entry points below are resolved on first use.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_LAZY = {
    "build_model": "uadlib.models",
    "load_model": "uadlib.models",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'uadlib' has no attribute {name!r}")


__all__ = ["__version__", *_LAZY]
