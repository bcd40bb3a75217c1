"""Top-view figure of an avoidance flight."""

import pytest

from uadlib.sim.flight.course import PresetPath, course_from_obstacles
from uadlib.sim.flight.loop import FlightConfig, simulate_flight
from uadlib.worlds.obstacles import StereoRig, pole, wall

pytest.importorskip("matplotlib")


def test_plot_flight_writes_a_figure(tmp_path):
    from matplotlib.image import imread

    from uadlib.sim.flight.plots import plot_flight

    course = course_from_obstacles(
        PresetPath((0.0, 0.0), (0.0, 16.0), 2.5), [pole(0.0, 8.0, 0.15), wall(-1.0, 12.0, 4.0)]
    )
    res = simulate_flight(course, config=FlightConfig(rig=StereoRig().scaled(160, 120)))
    out = tmp_path / "top.png"
    plot_flight(res, out, "a pole and a wall")
    image = imread(out)
    assert image.shape[0] > 400 and image.shape[1] > 300
    plot_flight([res, res], tmp_path / "two.png")
    assert (tmp_path / "two.png").stat().st_size > 10_000
    with pytest.raises(ValueError, match="at least one"):
        plot_flight([], tmp_path / "none.png")
