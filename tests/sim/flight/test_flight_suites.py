"""``make_course(seed, suite=...)``: the standard courses as before, the hard suite's families, the errors."""

from __future__ import annotations

import numpy as np
import pytest

from uadlib.sim.flight.course import HARD_FAMILIES, SUITES, CourseConfig, footprint_gaps, make_course


def test_the_standard_suite_is_the_default_and_unchanged():
    for seed in range(6):
        a, b = make_course(seed), make_course(seed, suite="standard")
        assert a.obstacles == b.obstacles and a.footprints == b.footprints
        assert a.family == b.family == "standard"
    # Pinned from the courses before suites existed: the counts of seeds 0-9 and seed 3's first obstacles.
    assert [len(make_course(s).obstacles) for s in range(10)] == [7, 8, 10, 9, 9, 5, 7, 8, 8, 9]
    first = [(o.kind, round(o.x, 4), round(o.z, 4)) for o in make_course(3).obstacles[:3]]
    assert first == [("wall", 0.8448, 18.3313), ("pole", 0.4639, 22.2568), ("tree", -0.2817, 9.2915)]


def test_hard_courses_repeat_by_seed_and_differ_between_seeds():
    a, b, c = make_course(4, suite="hard"), make_course(4, suite="hard"), make_course(6, suite="hard")
    assert a.obstacles == b.obstacles and a.footprints == b.footprints
    assert a.obstacles != c.obstacles
    assert a.obstacles != make_course(4).obstacles


def test_every_family_is_present_and_drawn_from_its_config():
    names = [f.name for f in HARD_FAMILIES]
    assert len(set(names)) == len(names) >= 1 and "clutter" in names
    courses = [make_course(s, suite="hard") for s in range(3 * len(HARD_FAMILIES))]
    assert [c.family for c in courses] == names * 3  # seed % len(HARD_FAMILIES) picks the family
    for course in courses:
        family = next(f for f in HARD_FAMILIES if f.name == course.family)
        cfg = family.config
        assert course.config == cfg and course.path.length == cfg.length_m and not course.has_wall
        assert {o.kind for o in course.obstacles} <= set(cfg.kinds)
        # Dense: far more obstacles than a standard course (5-9), many of them on or next to the path.
        assert len(course.obstacles) >= 15
        centres = np.array([f.centre for f in course.footprints])
        _, lateral = course.path.project(centres)
        assert np.sum(np.abs(lateral) <= cfg.near_path_m) >= 6
        # Every gap still lets the drone through.
        for i, fp in enumerate(course.footprints):
            others = [g for j, g in enumerate(course.footprints) if j != i]
            assert footprint_gaps(fp, others).min() >= cfg.min_gap_m - 1e-9


def test_a_bad_suite_is_one_line_naming_the_suites():
    with pytest.raises(ValueError, match="suite") as err:
        make_course(0, suite="extreme")
    message = str(err.value)
    assert "\n" not in message and all(s in message for s in SUITES) and "extreme" in message


def test_the_hard_suite_takes_no_config():
    with pytest.raises(ValueError, match="config"):
        make_course(0, CourseConfig(), suite="hard")
