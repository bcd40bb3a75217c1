"""Synthetic datasets: the library's embedded default data (generated locally, never downloaded).

- :func:`uad_scene`: UAV forward-view obstacle scenes (poles, trees, cars, persons), YOLO boxes.
- :func:`landing_scene`: top-down landing scenes (vehicles and the landing mark), oriented boxes.
- :func:`flight_scene`: left views of the avoidance simulator's 3-D obstacle world, YOLO boxes.
- :func:`pursuit_scene`: frames (and target crops) of the drone-pursuit world, one class ``drone``.
- :func:`make_uad_dataset`, :func:`make_landing_dataset`, :func:`make_flight_dataset`,
  :func:`make_pursuit_dataset`: write them as dataset folders + YAML.
- :func:`default_dataset`: the cached default set that training falls back on.

No torch is imported here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..dataset_yaml import data_home
from .flight import flight_scene
from .landing import landing_scene
from .pursuit import make_pursuit_dataset, pursuit_scene
from .uad import UAD_NAMES, uad_scene
from .writer import _MAKERS, ensure_synth_dataset, make_flight_dataset, make_landing_dataset, make_uad_dataset

# the writer cannot import the pursuit module (which builds on the writer), so the kind is registered here
_MAKERS.setdefault("pursuit", make_pursuit_dataset)


def default_root(kind: str = "uad") -> Path:
    """Where :func:`default_dataset` keeps a set: ``$UADLIB_DATA`` or ``~/.cache/uadlib``, then ``synth-<kind>``."""
    return data_home() / f"synth-{kind}"


def default_dataset(kind: str = "uad", root: str | Path | None = None, **kwargs: Any) -> Path:
    """Dataset YAML of the default synthetic set of ``kind``, generating it on first use.

    Keyword arguments override the writer's defaults (and so select a different cached set).
    In distributed training call this on one rank first, then on the others after a barrier.
    """
    return ensure_synth_dataset(Path(root) if root is not None else default_root(kind), {"kind": kind, **kwargs})


__all__ = [
    "UAD_NAMES",
    "default_dataset",
    "flight_scene",
    "landing_scene",
    "pursuit_scene",
    "make_flight_dataset",
    "make_landing_dataset",
    "make_pursuit_dataset",
    "make_uad_dataset",
    "uad_scene",
]
