"""Obstacle courses of the avoidance flight: path geometry, footprint distances, spacing rules, seeds."""

import itertools

import numpy as np
import pytest

from uadlib.sim.flight.course import (
    CourseConfig,
    Footprint,
    PresetPath,
    course_from_obstacles,
    empty_course,
    footprint_gaps,
    footprint_of,
    make_course,
    segment_distance,
)
from uadlib.worlds.obstacles import person, pole, tree, wall


def test_path_projection_by_hand():
    path = PresetPath((0.0, 0.0), (0.0, 30.0), 2.5)
    along, lateral = path.project(np.array([[1.0, 5.0], [-2.0, 31.0]]))
    assert np.allclose(along, [5.0, 31.0]) and np.allclose(lateral, [1.0, -2.0])  # +X is right of +Z travel
    assert path.yaw == 0.0 and path.length == 30.0
    # A path heading east (+X): yaw +90°, and its right side is -Z.
    east = PresetPath((1.0, 1.0), (5.0, 1.0))
    assert east.yaw == pytest.approx(np.pi / 2)
    a, lat = east.project(np.array([3.0, 0.0]))
    assert a == pytest.approx(2.0) and lat == pytest.approx(1.0)
    assert np.allclose(east.point_at(2.0, 1.0), [3.0, 0.0])


def test_point_at_inverts_project():
    path = PresetPath((2.0, -1.0), (-7.0, 11.0))
    rng = np.random.default_rng(0)
    along, lateral = rng.uniform(-5, 20, 50), rng.uniform(-4, 4, 50)
    a, lat = path.project(path.point_at(along, lateral))
    assert np.allclose(a, along) and np.allclose(lat, lateral)


def test_path_validation():
    with pytest.raises(ValueError, match="differ"):
        PresetPath((1.0, 1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match="altitude"):
        PresetPath(altitude=0.0)


def test_segment_distance_by_hand():
    d = segment_distance(
        np.array([[0.0, 1.0], [3.0, 0.0], [-1.0, 0.0]]), np.array([[-1.0, 0.0]]), np.array([[1.0, 0.0]])
    )
    assert np.allclose(d[:, 0], [1.0, 2.0, 0.0])
    # A degenerate segment is a point.
    assert np.allclose(segment_distance(np.array([[3.0, 4.0]]), np.zeros((1, 2)), np.zeros((1, 2))), 5.0)


def test_footprint_gaps_by_hand():
    circle = Footprint("pole", (0.0, 0.0), (0.0, 0.0), 0.5)
    others = [
        Footprint("tree", (3.0, 4.0), (3.0, 4.0), 1.0),  # centre distance 5 -> gap 3.5
        Footprint("wall", (-2.0, 2.0), (2.0, 2.0), 0.25),  # line 2 away -> gap 1.25
        Footprint("wall", (2.0, -1.0), (2.0, 1.0), 0.1),  # 2 away -> 1.4
    ]
    assert np.allclose(footprint_gaps(circle, others), [3.5, 1.25, 1.4])
    crossing = Footprint("wall", (0.0, 1.0), (0.0, 3.0), 0.1)  # crosses the first wall: overlap
    assert footprint_gaps(crossing, [others[1]])[0] == pytest.approx(-0.35)
    apart = Footprint("wall", (4.0, 3.0), (6.0, 3.0), 0.1)  # nearest between an end of each: (2,2)-(4,3)
    assert footprint_gaps(apart, [others[1]])[0] == pytest.approx(np.hypot(2.0, 1.0) - 0.35)
    assert footprint_gaps(circle, []).shape == (0,)


def test_footprints_hold_their_obstacles():
    """Points just outside a footprint, at any height, are outside the rendered obstacle."""
    angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    heights = np.linspace(0.05, 7.0, 15)
    for ob in (pole(1.0, 2.0, 0.15, 5.0), tree(-1.0, 4.0, 5.5, 0.2, 1.2), person(0.5, 3.0, 1.8, 0.24, 0.7)):
        fp = footprint_of(ob)
        ring = np.column_stack(
            [fp.a[0] + (fp.radius + 0.01) * np.sin(angles), fp.a[1] + (fp.radius + 0.01) * np.cos(angles)]
        )
        pts = np.array([[x, y, z] for (x, z), y in itertools.product(ring, heights)])
        assert ob.clearance(pts).min() > 0, ob.kind
        # ... and the footprint is tight: a point inside it at the obstacle's widest height is inside.
        assert ob.clearance(np.array([[fp.a[0], 1.0, fp.a[1]]]))[0] < 0
    w = wall(0.0, 10.0, 4.0, 3.0, 0.3, yaw=0.0)
    fp = footprint_of(w)
    assert np.allclose([fp.a, fp.b], [(-2.0, 10.0), (2.0, 10.0)]) and fp.radius == pytest.approx(0.15)
    assert w.clearance(np.array([[0.0, 1.0, 10.0 - 0.16], [2.01, 1.0, 10.0]])).min() > 0


@pytest.mark.parametrize("seed", range(12))
def test_courses_keep_the_spacing_rules(seed):
    cfg = CourseConfig()
    course = make_course(seed, cfg)
    fps = list(course.footprints)
    assert len(fps) == len(course.obstacles) >= 1
    assert [f.kind for f in fps] == [ob.kind for ob in course.obstacles]
    ends = np.array([course.path.start, course.path.goal])
    for i, fp in enumerate(fps):
        d = segment_distance(ends, np.array([fp.a]), np.array([fp.b]))[:, 0] - fp.radius
        assert d[0] >= cfg.start_clear_m - 1e-9 and d[1] >= cfg.goal_clear_m - 1e-9
        assert np.all(footprint_gaps(fp, fps[:i]) >= cfg.min_gap_m - 1e-9)
    # Checked on the rendered obstacles: the start and goal are far from every surface.
    start = np.array([[0.0, cfg.altitude_m, 0.0]])
    goal = np.array([[0.0, cfg.altitude_m, cfg.length_m]])
    for ob in course.obstacles:
        assert ob.clearance(start)[0] >= cfg.start_clear_m - 1e-6
        assert ob.clearance(goal)[0] >= cfg.goal_clear_m - 1e-6


def test_courses_put_obstacles_on_the_path_and_walls_across_it():
    cfg = CourseConfig()
    walls, on_path = 0, 0
    for seed in range(30):
        course = make_course(seed, cfg)
        for fp in course.footprints:
            _, lat = course.path.project(np.array([fp.a, fp.b]))
            if fp.kind == "wall":
                walls += 1
                assert lat.min() < 0 < lat.max()  # it crosses the path ...
                short, long = sorted(np.abs(lat))  # the box's ends (the capsule reaches radius further)
                assert cfg.wall_overhang_m[0] - 1e-9 <= short <= cfg.wall_overhang_m[1] + 1e-9  # ... with a way round
                assert cfg.wall_reach_m[0] - 1e-9 <= long <= cfg.wall_reach_m[1] + 1e-9
            elif abs(lat[0]) <= cfg.near_path_m:
                on_path += 1
    assert 5 <= walls <= 20  # wall_probability 0.35 of 30 courses
    assert on_path >= 30  # about half of 5-9 obstacles per course


def test_courses_repeat_by_seed():
    a, b, c = make_course(7), make_course(7), make_course(8)
    assert a.obstacles == b.obstacles and a.footprints == b.footprints
    assert a.obstacles != c.obstacles


def test_course_config_validation():
    with pytest.raises(ValueError, match="length_m"):
        CourseConfig(length_m=5.0)
    with pytest.raises(ValueError, match="kinds"):
        CourseConfig(kinds=("car",), kind_weights=(1.0,))
    with pytest.raises(ValueError, match="kind_weights"):
        CourseConfig(kind_weights=(1.0,))
    with pytest.raises(ValueError, match="seed"):
        make_course(-1)


def test_hand_made_and_empty_courses():
    path = PresetPath((0.0, 0.0), (0.0, 12.0))
    course = course_from_obstacles(path, [pole(0.0, 6.0), wall(1.0, 8.0, 3.0)])
    assert [f.kind for f in course.footprints] == ["pole", "wall"] and course.has_wall
    empty = empty_course(15.0)
    assert empty.obstacles == () and empty.path.length == 15.0 and not empty.has_wall
