"""The constant-velocity obstacle tracker: velocity estimates, coasting, and tracks kept out of view."""

import numpy as np

from uadlib.road.tracker import ObstacleDetections, ObstacleTracker


def test_tracker_estimates_constant_velocity():
    rng = np.random.default_rng(3)
    tracker = ObstacleTracker(accel_sigma=0.5)
    dt, v = 0.1, np.array([8.0, -0.5])
    cov = np.tile(np.diag([0.5**2, 0.1**2]), (1, 1, 1))
    for k in range(100):
        truth = np.array([50.0, 3.5]) + v * k * dt
        tracker.predict(dt if k else 0.0)
        meas = truth + rng.normal(0, [0.5, 0.1])
        tracker.update(ObstacleDetections(np.array([7]), meas[None], cov), k * dt)
    (est,) = tracker.estimates()
    assert est.track_id == 7
    assert np.allclose(est.velocity, v, atol=0.4)
    assert np.allclose(est.position, truth, atol=0.5)


def test_tracker_coasts_then_drops_tracks():
    tracker = ObstacleTracker(max_coast=0.5)
    cov = np.eye(2)[None] * 0.01
    two = ObstacleDetections(np.array([1, 2]), np.array([[10.0, 0.0], [20.0, 0.0]]), np.tile(cov, (2, 1, 1)))
    tracker.update(two, 0.0)
    for k in range(1, 8):
        tracker.predict(0.1)
        tracker.update(ObstacleDetections(np.array([2]), np.array([[20.0, 0.0]]), cov), 0.1 * k)
    assert [e.track_id for e in tracker.estimates()] == [2]


def test_tracks_out_of_view_are_kept_longer():
    """A car that left the field of view (being overtaken) stays tracked; a missed one in view does not."""
    tracker = ObstacleTracker(max_coast=0.5, max_unseen=3.0)
    cov = np.tile(np.eye(2) * 0.01, (2, 1, 1))
    tracker.update(ObstacleDetections(np.array([1, 2]), np.array([[10.0, 3.5], [30.0, 0.0]]), cov), 0.0)

    def visible(pos):
        return pos[:, 0] > 20.0  # only track 2's position is inside the view

    empty = ObstacleDetections(np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 2, 2)))
    for k in range(1, 11):
        tracker.predict(0.1)
        tracker.update(empty, 0.1 * k, visible=visible)
    assert [e.track_id for e in tracker.estimates()] == [1]
    for k in range(11, 40):
        tracker.predict(0.1)
        tracker.update(empty, 0.1 * k, visible=visible)
    assert tracker.estimates() == []
