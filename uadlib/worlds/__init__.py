"""The simulated worlds: renderers and scene catalogues with exact ground truth; numpy and OpenCV, no torch.

``obstacles`` (the 3-D stereo obstacle world of the avoidance flight and the flight data set),
``pursuit`` (the drone-pursuit world and its recorded sequences), ``stereo_scenes`` (chessboard
views and rectified pairs for calibration and ranging) and ``quadrotor`` (a point-mass quad-rotor
in wind). The worlds import no application: the closed loops that fly an application through them
are in :mod:`uadlib.sim`, and the synthetic data sets (:mod:`uadlib.data.synth`) render them.

The names below load on first use, so ``import uadlib.worlds`` imports no renderer.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "uadlib.worlds.obstacles": (
        "Environment",
        "Obstacle",
        "Pose",
        "StereoFrame",
        "StereoRig",
        "car",
        "person",
        "pole",
        "random_obstacles",
        "render_geometry",
        "render_stereo",
        "render_view",
        "tree",
        "wall",
    ),
    "uadlib.worlds.pursuit": ("PursuitSequence", "PursuitWorld", "load_sequences", "make_pursuit_sequence"),
    "uadlib.worlds.quadrotor": ("PointMassQuadrotor", "QuadrotorParams", "WindField"),
    "uadlib.worlds.stereo_scenes": ("FrontoParallelBox", "render_board_view", "render_rectified_pair"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'uadlib.worlds' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # the next look-up skips this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
