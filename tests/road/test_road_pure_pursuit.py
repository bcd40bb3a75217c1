"""Pure pursuit converges onto a straight line and onto a circle; the look-ahead and steering laws."""

import numpy as np

from uadlib.road.bicycle import KinematicBicycle
from uadlib.road.path import ReferencePath
from uadlib.road.pure_pursuit import PurePursuit, PurePursuitConfig


def run(path, z0, steps, dt=0.02, config=None):
    model = KinematicBicycle()
    pp = PurePursuit(model.params, config)
    z = np.array(z0, float)
    out = [z]
    for _ in range(steps):
        delta, _ = pp.steer(z, path)
        z = model.step(z, [0.0, delta], dt)
        out.append(z)
    return np.array(out)


def test_converges_to_straight_line():
    path = ReferencePath.straight((0.0, 0.0), 0.0, 500.0, spacing=10.0)
    states = run(path, [0.0, 2.5, -0.3, 12.0], 1000)
    lateral = np.array([path.project(s[:2])[1] for s in states])
    assert abs(lateral[-1]) < 0.01 and abs(states[-1, 2]) < 0.005
    # It approaches without crossing far over (no large overshoot).
    assert lateral.min() > -0.5


def test_converges_to_circle():
    """On a circle the steady state has no offset: the pursued arc is the path itself."""
    radius = 30.0
    path = ReferencePath.circle((0.0, 0.0), radius, n=720)
    states = run(
        path, [radius + 1.5, 0.0, np.pi / 2, 8.0], 2000, config=PurePursuitConfig(base=3.0, gain=0.3, min_lookahead=2.0)
    )
    r = np.linalg.norm(states[-200:, :2], axis=1)
    assert np.abs(r - radius).max() < 0.05


def test_lookahead_law():
    pp = PurePursuit(config=PurePursuitConfig(base=2.0, gain=0.5, min_lookahead=3.0, max_lookahead=10.0))
    assert pp.lookahead(0.0) == 3.0 and pp.lookahead(6.0) == 5.0 and pp.lookahead(100.0) == 10.0


def test_steering_formula_on_a_known_geometry():
    """Goal straight to the left at distance l_d: α = 90°, δ = atan(2L/l_d)."""
    pp = PurePursuit(config=PurePursuitConfig(base=5.0, gain=0.0, min_lookahead=1.0))
    path = ReferencePath(np.array([[0.0, 5.0], [-10.0, 5.0]]))
    delta, goal = pp.steer(np.array([0.0, 0.0, 0.0, 0.0]), path)
    assert np.allclose(goal, [0.0, 5.0])
    assert np.isclose(delta, min(np.arctan(2 * 2.7 / 5.0), pp.params.max_steer))
