"""AvoidanceConfig, ObstacleKinds and PinholeCamera: defaults, validation, camera sources."""

from dataclasses import dataclass

import numpy as np
import pytest

from uadlib.avoid import AvoidanceConfig, AvoidancePlanner, ObstacleKinds, PinholeCamera
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.worlds.obstacles import StereoRig


def test_defaults_are_the_papers_numbers():
    cfg = AvoidanceConfig()
    assert (cfg.overlap_threshold, cfg.slow_distance_m, cfg.avoid_distance_m, cfg.hover_distance_m) == (0.1, 10, 6, 3)
    assert (cfg.centre_square_m, cfg.centre_distance_m) == (1.0, 3.0)
    assert cfg.centre_size_m == (1.5, 1.2)
    assert cfg.kinds.relative_radii["tree"] == (4.0, 8.0, 16.0, 20.0) == cfg.kinds.fixed_radii_px["tree"]
    assert cfg.kinds.fixed_above_px == 100.0


def test_configs_are_frozen_comparable_and_hashable():
    a, b = AvoidanceConfig(), AvoidanceConfig(class_kinds={"Truck": "car", "van": "car"})
    assert a == AvoidanceConfig() and hash(a) == hash(AvoidanceConfig())
    assert a != b and b.class_kinds == {"truck": "car", "van": "car"}
    assert hash(ObstacleKinds()) == hash(ObstacleKinds())
    with pytest.raises(AttributeError):
        a.overlap_threshold = 0.2  # type: ignore[misc]
    relative, fixed, has_fixed = a.kinds.tables()
    assert relative.shape == fixed.shape == (4, 4) and has_fixed.tolist() == [False, True, False, False]
    with pytest.raises(ValueError):
        relative[0, 0] = 1.0  # read-only: shared by every call


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"overlap_threshold": 1.0}, "overlap_threshold"),
        ({"hover_distance_m": 7.0}, "hover_distance_m < avoid_distance_m"),
        ({"slow_distance_m": float("inf")}, "slow_distance_m"),
        ({"blind_action": "continue"}, "blind_action"),
        ({"drone_width_m": -0.1}, "drone_width_m"),
        ({"centre_distance_m": 0.0}, "centre_distance_m"),
        ({"centre_blocked_fraction": 0.0}, "centre_blocked_fraction"),
        ({"min_valid_depth_m": 200.0}, "min_valid_depth_m < max_valid_depth_m"),
        ({"min_valid_samples": 0}, "min_valid_samples"),
        ({"grid_cell_px": 2.5}, "grid_cell_px"),
        ({"default_kind": "drone"}, "default_kind"),
        ({"class_kinds": {"bike": "bicycle"}}, "class_kinds"),
        ({"kinds": {"pole": (1.0,)}}, "kinds"),
    ],
)
def test_bad_config_values_raise_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        AvoidanceConfig(**kwargs)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"relative_radii": {"pole": (60.0,)}}, "50 %"),
        ({"relative_radii": {"pole": ()}}, "at least one radius"),
        ({"relative_radii": {"pole": (-1.0,)}}, ">= 0"),
        ({"relative_radii": {"pole": (5.0,)}, "fixed_radii_px": {"tree": (4.0,)}}, "no relative_radii row"),
        ({"fixed_above_px": float("nan")}, "fixed_above_px"),
    ],
)
def test_bad_kinds_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ObstacleKinds(**kwargs)


def test_pinhole_camera_from_every_source():
    rig = StereoRig(width=640, height=480, focal_px=700.0, baseline_m=0.12)
    want = PinholeCamera(700.0, 700.0, 319.5, 239.5)
    assert PinholeCamera.of(rig) == want  # fx, fy, cx, cy attributes
    assert PinholeCamera.of(rig_calibration(rig)) == want  # StereoCalibration: P1
    assert PinholeCamera.of(rig.K) == want  # a 3x3 matrix
    assert PinholeCamera.of(rig.K.tolist()) == want

    @dataclass
    class WithK:
        K: np.ndarray

    assert PinholeCamera.of(WithK(rig.K)) == want
    assert PinholeCamera.of(want) is want
    assert AvoidancePlanner(rig_calibration(rig)).camera == want


@pytest.mark.parametrize(
    "source, message",
    [(np.eye(4), "3x3"), ("camera", "cannot read"), (object(), "cannot read")],
)
def test_pinhole_camera_rejects_what_it_cannot_read(source, message):
    with pytest.raises(ValueError, match=message):
        PinholeCamera.of(source)


@pytest.mark.parametrize("values", [(0.0, 700, 320, 240), (700, -1, 320, 240), (700, 700, float("nan"), 240)])
def test_pinhole_camera_validates(values):
    with pytest.raises(ValueError, match="PinholeCamera"):
        PinholeCamera(*values)


def test_planner_rejects_a_wrong_config_and_bad_detections():
    with pytest.raises(ValueError, match="AvoidanceConfig"):
        AvoidancePlanner(PinholeCamera(700, 700, 320, 240), config={"overlap_threshold": 0.1})  # type: ignore[arg-type]
    planner = AvoidancePlanner(PinholeCamera(700, 700, 320, 240))
    with pytest.raises(ValueError, match="needs .xyxy and .name"):
        planner.step([object()], np.ones((10, 10)))
    with pytest.raises(ValueError, match="depth must be"):
        planner.step([], np.ones((2, 3, 4)))
