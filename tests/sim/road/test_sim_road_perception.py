"""The simulated stereo detector of the road simulation: noise model, miss rate, field of view."""

import numpy as np

from uadlib.sim.road.perception import SENSOR_PRESETS, StereoSensor, StereoSensorConfig


def test_noise_free_sensor_recovers_positions_up_to_quantisation():
    cfg = StereoSensorConfig(disparity_sigma=0.0, pixel_sigma=0.0, miss_rate=0.0)
    sensor = StereoSensor(cfg, np.random.default_rng(0))
    ego = np.array([10.0, 1.0, 0.2, 15.0])
    cam = ego[:2] + cfg.mount_offset * np.array([np.cos(0.2), np.sin(0.2)])
    rel = np.array([[20.0, 2.0], [40.0, -3.0], [-10.0, 0.0], [500.0, 0.0]])  # ego frame (forward, left)
    R = np.array([[np.cos(0.2), -np.sin(0.2)], [np.sin(0.2), np.cos(0.2)]])
    centres = cam + rel @ R.T
    det = sensor.observe(ego, centres, np.arange(4))
    assert list(det.ids) == [0, 1]  # behind the camera and beyond max_range are not seen
    # Only SGBM's 1/16 px disparity quantisation remains: δZ <= Z²/(16 f B) / 2.
    err = np.linalg.norm(det.positions - centres[:2], axis=1)
    z = rel[:2, 0]
    # The lateral coordinate scales with the measured depth, hence the factor |(X, Z)| / Z.
    bound = z**2 / (cfg.focal_px * cfg.baseline) / 32 * np.hypot(1, rel[:2, 1] / z) * 1.01
    assert np.all(err <= bound)


def test_depth_noise_grows_with_range():
    cfg = StereoSensorConfig(disparity_sigma=0.3, pixel_sigma=0.0, miss_rate=0.0)
    sensor = StereoSensor(cfg, np.random.default_rng(1))
    ego = np.zeros(4)
    spread = []
    for z in (15.0, 45.0):
        centres = np.tile([z + cfg.mount_offset, 0.0], (3000, 1))
        det = sensor.observe(ego, centres, np.arange(3000))
        spread.append(np.std(det.positions[:, 0]))
        predicted = z**2 * 0.3 / (cfg.focal_px * cfg.baseline)
        assert 0.8 * predicted < spread[-1] < 1.25 * predicted
        # The covariance the tracker receives says the same.
        assert np.isclose(np.sqrt(np.median(det.covariances[:, 0, 0])), predicted, rtol=0.25)
    assert spread[1] / spread[0] > 7  # ~ (45/15)² = 9


def test_miss_rate_and_field_of_view():
    cfg = SENSOR_PRESETS["noisy"]
    sensor = StereoSensor(cfg, np.random.default_rng(2))
    centres = np.tile([30.0, 0.0], (5000, 1))
    n = len(sensor.observe(np.zeros(4), centres, np.arange(5000)).ids)
    assert abs(n / 5000 - (1 - cfg.miss_rate)) < 0.02
    side = np.array([[5.0, 20.0]])  # 76° off the axis, outside the ±46° field of view
    assert len(sensor.observe(np.zeros(4), side, np.arange(1)).ids) == 0
    assert SENSOR_PRESETS["noisy"].miss_rate > SENSOR_PRESETS["clean"].miss_rate


def test_in_view_matches_observe():
    cfg = StereoSensorConfig(miss_rate=0.0)
    sensor = StereoSensor(cfg, np.random.default_rng(0))
    pts = np.array([[30.0, 0.0], [3.0, 5.0], [95.0, 0.0], [-5.0, 0.0], [60.0, -40.0]])
    assert list(sensor.in_view(np.zeros(4), pts)) == [True, False, False, False, True]
    assert list(sensor.observe(np.zeros(4), pts, np.arange(5)).ids) == [0, 4]
    # The angular test alone ignores the range limit (the blind-spot sensor covers everything else).
    assert list(sensor.in_angle(np.zeros(4), pts)) == [True, False, True, False, True]
