"""The closed-loop avoidance flight: kinematics, command execution, collisions, metrics and whole flights."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uadlib.avoid.command import Command
from uadlib.sim.flight.course import PresetPath, course_from_obstacles, empty_course
from uadlib.sim.flight.loop import (
    CommandExecutor,
    DroneLimits,
    DroneState,
    FlightConfig,
    body_clearance,
    flight_metrics,
    free_side,
    move,
    pursuit_yaw,
    render_frame,
    segment_points,
    simulate_flight,
    wrap_angle,
)
from uadlib.sim.flight.perception import FlightPerception, TruthDepth, TruthDetector
from uadlib.worlds.obstacles import Pose, StereoFrame, StereoRig, person, pole, render_stereo, tree, wall

LIM = DroneLimits()
DT = 0.2
YAW_STEP = LIM.max_yaw_rate_rad_s * DT
TINY = StereoRig().scaled(160, 120)
PATH = PresetPath((0.0, 0.0), (0.0, 16.0), 2.5)


def _config(**kw):
    return FlightConfig(rig=TINY, **kw)


# ------------------------------------------------------------------ kinematics


def test_move_forward_along_the_heading():
    s = DroneState(0.0, 0.0, 2.0, 0.0)
    ahead = move(s, 0.0, 2.0, 2.0, DT, LIM)
    assert (ahead.x, ahead.z, ahead.altitude, ahead.yaw) == pytest.approx((0.0, 0.4, 2.0, 0.0))
    east = move(DroneState(0.0, 0.0, 2.0, np.pi / 2), np.pi / 2, 2.0, 2.0, DT, LIM)
    assert (east.x, east.z) == pytest.approx((0.4, 0.0), abs=1e-12)  # yaw +90° looks along +X


def test_move_bounds_yaw_rate_climb_rate_and_altitude():
    s = DroneState(0.0, 0.0, 2.0, 0.0)
    turned = move(s, 1.0, 5.0, 1.0, DT, LIM)
    assert turned.yaw == pytest.approx(YAW_STEP)  # 60°/s for 0.2 s
    assert turned.altitude == pytest.approx(2.0 + LIM.max_climb_rate_mps * DT)
    # The move follows the step's mean heading.
    assert (turned.x, turned.z) == pytest.approx((0.2 * math.sin(YAW_STEP / 2), 0.2 * math.cos(YAW_STEP / 2)))
    # The floor: never below min_altitude_m, whatever the target.
    low = move(DroneState(0.0, 0.0, 1.05, 0.0), 0.0, -3.0, 1.0, DT, LIM)
    assert low.altitude == pytest.approx(LIM.min_altitude_m)
    high = move(DroneState(0.0, 0.0, 4.95, 0.0), 0.0, 9.0, 1.0, DT, LIM)
    assert high.altitude == pytest.approx(LIM.max_altitude_m)


def test_move_turns_the_short_way_across_pi():
    s = DroneState(0.0, 0.0, 2.0, 3.0)
    t = move(s, -3.0, 2.0, 0.0, DT, LIM)  # -3.0 is 0.283 rad to the right of 3.0 (through π)
    assert t.yaw == pytest.approx(wrap_angle(3.0 + YAW_STEP))
    assert wrap_angle(np.array([np.pi, -np.pi, 3 * np.pi / 2])) == pytest.approx([-np.pi, -np.pi, -np.pi / 2])


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-np.pi, np.pi),
    st.floats(-10, 10),
    st.floats(LIM.min_altitude_m, LIM.max_altitude_m),
    st.floats(-10, 10),
    st.floats(0, 3),
)
def test_move_never_exceeds_its_bounds(yaw, target_yaw, altitude, target_alt, speed):
    s = DroneState(1.0, -2.0, altitude, yaw)
    n = move(s, target_yaw, target_alt, speed, DT, LIM)
    assert abs(wrap_angle(n.yaw - s.yaw)) <= YAW_STEP + 1e-9
    assert abs(n.altitude - s.altitude) <= LIM.max_climb_rate_mps * DT + 1e-9
    assert LIM.min_altitude_m <= n.altitude <= LIM.max_altitude_m
    assert math.hypot(n.x - s.x, n.z - s.z) == pytest.approx(speed * DT, abs=1e-9)


def test_limits_validation():
    with pytest.raises(ValueError, match="cruise_speed_mps"):
        DroneLimits(cruise_speed_mps=0.0)
    with pytest.raises(ValueError, match="min_altitude_m"):
        DroneLimits(min_altitude_m=3.0, max_altitude_m=2.0)
    with pytest.raises(ValueError, match="dt_s"):
        FlightConfig(dt_s=0.0)
    with pytest.raises(ValueError, match="max_steps"):
        FlightConfig(max_steps=0)


def test_pursuit_heads_back_to_the_path_within_the_bound():
    # 2 m right of the path, 6 m look-ahead: aim at atan(2 / 6) to the left.
    assert pursuit_yaw(DroneState(2.0, 5.0, 2.5, 0.0), PATH, 6.0, math.radians(35)) == pytest.approx(-math.atan2(2, 6))
    # Far off, the heading offset is capped.
    assert pursuit_yaw(DroneState(-20.0, 5.0, 2.5, 0.0), PATH, 6.0, math.radians(35)) == pytest.approx(math.radians(35))


def test_free_side_picks_the_deeper_half():
    depth = np.full((10, 20), 15.0)
    depth[:, :10] = 3.0  # a wall on the left
    assert free_side(depth) == 1
    assert free_side(depth[:, ::-1]) == -1
    depth[:, 10:] = np.inf  # sky counts as far, NaN is ignored
    depth[0, 10:] = np.nan
    assert free_side(depth) == 1
    assert free_side(np.full((4, 4), 5.0)) == 0


# ------------------------------------------------------------------ command execution


def _executor(**kw):
    return CommandExecutor(PATH, _config(**kw))


def _cont():
    return Command("continue")


def test_avoid_right_and_up_flies_the_leg_then_returns():
    ex = _executor()
    s = DroneState(0.0, 0.0, 2.5, 0.0)
    avoid = Command("avoid", yaw_change_rad=0.5, height_change_m=-0.6, forward_m=2.0)
    s1 = ex.step(s, avoid)
    modes = [ex.mode]
    assert s1.yaw == pytest.approx(YAW_STEP) and s1.altitude == pytest.approx(2.7)  # right and up, rate-bounded
    assert math.hypot(s1.x, s1.z) == pytest.approx(LIM.avoid_speed_mps * DT)
    states = [s1]
    for _ in range(5):  # "continue" keeps the leg: 0.2 m + 5 x 0.4 m >= e = 2 m
        states.append(ex.step(states[-1], _cont()))
        modes.append(ex.mode)
    assert modes == ["leg"] * 5 + ["path"]  # flown when e is covered
    yaws = [st_.yaw for st_ in states]
    assert yaws[2:] == pytest.approx([0.5] * 4)  # reached Δβ, held it
    assert [st_.altitude for st_ in states[1:]] == pytest.approx([2.9, 3.1, 3.1, 3.1, 3.1])  # 2.5 - Δh, at 1 m/s
    assert all(b.x > a.x for a, b in zip(states, states[1:]))  # Δβ > 0: towards +X
    back = ex.step(states[-1], _cont())
    assert ex.mode == "path" and back.yaw < states[-1].yaw  # turning back towards the path


def test_avoid_left_goes_towards_minus_x():
    ex = _executor()
    s = DroneState(0.0, 0.0, 2.5, 0.0)
    for _ in range(4):
        s = ex.step(s, Command("avoid", yaw_change_rad=-0.4, height_change_m=0.3, forward_m=3.0))
    assert s.x < 0 and s.yaw < 0 and s.altitude < 2.5


def test_avoid_altitude_target_is_clamped_to_the_range():
    ex = _executor()
    s = DroneState(0.0, 0.0, 1.2, 0.0)
    for _ in range(5):
        s = ex.step(s, Command("avoid", yaw_change_rad=0.0, height_change_m=2.0, forward_m=5.0))
    assert s.altitude == pytest.approx(LIM.min_altitude_m)


def test_hover_rotates_in_place_towards_the_free_side_until_clear():
    ex = _executor(escape_m=1.0)
    s = DroneState(0.5, 3.0, 2.5, 0.0)
    depth = np.full((120, 160), 12.0)
    depth[:, 80:] = 2.0  # blocked on the right: rotate left
    hover = Command("hover_rotate")
    s1 = ex.step(s, hover, depth)
    assert (s1.x, s1.z, s1.altitude) == (0.5, 3.0, 2.5) and s1.yaw == pytest.approx(-YAW_STEP)
    s2 = ex.step(s1, Command("slow"), depth)  # not clear yet: keep turning on the spot
    assert (s2.x, s2.z) == (0.5, 3.0) and s2.yaw == pytest.approx(-2 * YAW_STEP) and ex.mode == "hover"
    s3 = ex.step(s2, _cont(), depth)  # clear: hold the found heading for escape_m
    assert ex.mode == "escape" and s3.yaw == pytest.approx(s2.yaw)
    assert math.hypot(s3.x - 0.5, s3.z - 3.0) == pytest.approx(LIM.cruise_speed_mps * DT)
    s4 = ex.step(s3, _cont(), depth)
    assert s4.yaw == pytest.approx(s2.yaw)
    ex.step(s4, _cont(), depth)
    assert ex.mode == "path"


def test_a_hover_reads_depth_only_when_it_starts():
    # AvoidancePipeline(depth="regions") matches the whole frame for the frame that starts a hover only
    depth = np.full((120, 160), 12.0)
    depth[:, 80:] = 2.0
    elsewhere = np.full((120, 160), np.nan)
    elsewhere[:, :80] = 1.0  # what regions-only depth could hold: the other side looks blocked
    runs = []
    for later in (depth, elsewhere, None):
        ex, s, states = _executor(), DroneState(0.5, 3.0, 2.5, 0.0), []
        s = ex.step(s, Command("hover_rotate"), depth)
        for _ in range(3):
            s = ex.step(s, Command("hover_rotate"), later)
            states.append((s.x, s.z, s.yaw))
        runs.append(states)
    assert runs[0] == runs[1] == runs[2] and runs[0][-1][2] == pytest.approx(-4 * YAW_STEP)


def test_hover_accepts_slow_after_a_full_turn():
    ex = _executor()
    s = DroneState(0.0, 3.0, 2.5, 0.0)
    s = ex.step(s, Command("hover_rotate"))
    turns = math.ceil(2 * np.pi / YAW_STEP)
    for _ in range(turns - 1):
        s = ex.step(s, Command("slow"))
    assert ex.mode == "hover" and ex.hover_turned_rad >= 2 * np.pi - 1e-9
    moved = ex.step(s, Command("slow"))
    assert ex.mode == "escape" and math.hypot(moved.x - s.x, moved.z - s.z) == pytest.approx(0.2)


def test_continue_and_slow_return_to_the_path():
    ex = _executor()
    s = DroneState(2.0, 0.0, 3.0, 0.0)
    offsets, xs = [], []
    for k in range(100):  # pure pursuit closes the offset with a time constant of about look-ahead / speed
        s = ex.step(s, _cont() if k % 2 else Command("slow"))
        offsets.append(abs(wrap_angle(s.yaw)))
        xs.append(s.x)
    assert abs(s.x) < 0.05 and s.altitude == pytest.approx(2.5)
    assert max(offsets) <= math.radians(35) + 1e-9
    assert min(xs) > -0.05  # no overshoot to the other side


# ------------------------------------------------------------------ collisions


def test_body_clearance_and_segment_points():
    p = pole(0.0, 5.0, 0.1, 4.0)
    pts = np.array([[1.0, 2.0, 5.0], [0.0, 6.0, 5.0], [0.0, 1.0, 5.05]])
    assert body_clearance([p], pts) == pytest.approx([0.9, 2.0, -0.05])
    assert np.all(np.isinf(body_clearance([], pts)))
    seg = segment_points(DroneState(0.0, 0.0, 2.0, 0.0), DroneState(0.0, 1.0, 2.0, 0.0), 0.15)
    assert len(seg) == 8 and np.allclose(seg[[0, -1]], [[0, 2, 0], [0, 2, 1]])
    assert np.allclose(np.diff(seg[:, 2]), 1 / 7)


class _Blind:
    """A perception that sees nothing: no detections, everything 50 m away."""

    needs_images = False
    label = "blind"

    def __call__(self, frame, rig, rng):
        return [], np.full(frame.depth.shape, 50.0, np.float32)


def test_a_blind_drone_collides_and_the_collision_is_detected():
    course = course_from_obstacles(PATH, [pole(0.1, 8.0, 0.15, 5.0)])
    res = simulate_flight(course, _Blind(), _config())
    assert res.outcome == "collision" and res.collided and set(res.actions) == {"continue"}
    assert res.clearance[-1] <= 0 < res.clearance[:-1].min()
    # The collision is caught where the body first touches: at most one step's move past contact.
    z_contact = 8.0 - math.sqrt((0.15 + LIM.body_radius_m) ** 2 - 0.1**2)
    assert z_contact <= res.states[-1, 1] <= z_contact + 0.4 + 1e-9
    assert res.metrics()["min_clearance_m"] <= 0


def test_stuck_when_the_step_limit_runs_out():
    res = simulate_flight(empty_course(16.0), config=_config(max_steps=5))
    assert res.outcome == "stuck" and res.steps == 5


# ------------------------------------------------------------------ metrics


def test_metrics_of_a_made_up_trajectory():
    path = PresetPath((0.0, 0.0), (0.0, 10.0), 2.0)
    states = np.array([[0, 0, 2, 0], [0, 4, 2, 0], [3, 8, 2, 0.6], [0, 12, 2, -0.6]], float)
    m = flight_metrics(states, path, np.array([1.5, 0.4, 0.9]), ["continue", "avoid", "slow"], "goal", 0.2)
    assert m["completion"] == 1.0 and m["flown_m"] == pytest.approx(14.0)
    assert m["detour"] == pytest.approx(1.4) and m["max_lateral_m"] == 3.0 and m["goal_offset_m"] == 0.0
    assert m["min_clearance_m"] == 0.4 and m["steps"] == 3 and m["time_s"] == pytest.approx(0.6)
    assert m["commands"] == {"continue": 1, "slow": 1, "avoid": 1, "hover_rotate": 0}
    # Stopped half way after a climb: the detour is over the part of the path progressed.
    states = np.array([[0, 0, 2, 0], [0, 3, 2, 0], [0, 3, 6, 0], [0, 5, 6, 0]], float)
    m = flight_metrics(states, path, np.array([0.3, 0.1, -0.2]), ["slow"] * 3, "collision", 0.2)
    assert m["completion"] == 0.5 and m["flown_m"] == pytest.approx(9.0) and m["detour"] == pytest.approx(1.8)
    assert m["collided"] and math.isnan(m["goal_offset_m"]) and m["min_clearance_m"] == -0.2
    # No progress at all (hovering on the spot): the detour is undefined.
    m = flight_metrics(np.zeros((3, 4)), path, np.array([1.0, 1.0]), ["hover_rotate"] * 2, "stuck", 0.2)
    assert m["completion"] == 0.0 and math.isnan(m["detour"])


# ------------------------------------------------------------------ frames


def test_geometry_frames_match_the_rendered_ones():
    obstacles = [pole(0.3, 6.0, 0.15, 5.0), tree(-2.0, 9.0, 5.0, 0.2, 1.0), person(1.5, 7.0), wall(0.0, 14.0, 6.0)]
    pose = Pose(0.2, 0.5, 2.5, 0.1)
    full = render_stereo(obstacles, TINY, pose, seed=3)
    geo = render_frame(obstacles, TINY, pose, 3, images=False, noise_sigma=1.0)
    assert np.array_equal(geo.depth, full.depth) and np.array_equal(geo.instance, full.instance)
    assert np.array_equal(geo.boxes, full.boxes) and geo.kinds == full.kinds
    assert np.array_equal(geo.indices, full.indices) and np.array_equal(geo.ranges, full.ranges)
    assert geo.left.size == 0 and geo.right.size == 0
    shaded = render_frame(obstacles, TINY, pose, 3, images=True, noise_sigma=1.0)
    assert np.array_equal(shaded.left, full.left)


# ------------------------------------------------------------------ flights


def test_nothing_on_the_path_flies_straight_with_only_continue():
    res = simulate_flight(empty_course(16.0), config=_config())
    assert res.outcome == "goal" and set(res.actions) == {"continue"}
    assert res.steps == math.ceil(16.0 / (LIM.cruise_speed_mps * DT))
    assert np.allclose(res.states[:, [0, 2, 3]], [0.0, res.course.path.altitude, 0.0])
    m = res.metrics()
    assert m["detour"] == pytest.approx(res.states[-1, 1] / 16.0) and m["max_lateral_m"] == 0.0


def test_a_pole_straight_ahead_is_avoided():
    course = course_from_obstacles(PATH, [pole(0.0, 9.0, 0.15, 5.0)])
    res = simulate_flight(course, config=_config())
    m = res.metrics()
    assert res.outcome == "goal" and not res.collided
    assert m["min_clearance_m"] > 0.3
    assert "slow" in res.actions and "avoid" in res.actions
    assert m["max_lateral_m"] > 0.5  # it went round, not through
    assert m["goal_offset_m"] < 1.5


def test_a_wall_across_the_path_with_a_gap_makes_it_hover_and_go_round():
    course = course_from_obstacles(PATH, [wall(-1.0, 9.0, 4.0, 3.5, 0.3)])  # x from -3 to 1: open on the right
    res = simulate_flight(course, config=_config())
    assert res.outcome == "goal" and res.clearance.min() > 0
    assert "slow" in res.actions and "hover_rotate" in res.actions
    first_hover = res.actions.index("hover_rotate")
    assert res.actions[:first_hover].count("slow") >= 5  # slowed as the wall came within 10 m
    # It passed the wall's open (right) end.
    at_wall = np.argmin(np.abs(res.states[:, 1] - 9.0))
    assert res.states[at_wall, 0] > 1.0 + LIM.body_radius_m


def test_flights_repeat_by_seed():
    course = course_from_obstacles(PATH, [pole(0.3, 8.0, 0.15, 5.0), person(-1.5, 12.0)])
    noisy = FlightPerception(TruthDetector(recall=0.7, box_jitter=0.05), TruthDepth(0.5, 0.05))
    a = simulate_flight(course, noisy, _config(seed=4))
    b = simulate_flight(course, noisy, _config(seed=4))
    c = simulate_flight(course, noisy, _config(seed=5))
    assert np.array_equal(a.states, b.states) and a.actions == b.actions
    assert a.actions != c.actions or not np.array_equal(a.states, c.states)


def test_on_step_sees_every_step():
    course = course_from_obstacles(PATH, [pole(0.0, 9.0, 0.15, 5.0)])
    calls = []

    def hook(step, frame, detections, depth, command, state):
        calls.append((step, frame, list(detections), depth, command, state))

    res = simulate_flight(course, config=_config(), on_step=hook)
    assert [c[0] for c in calls] == list(range(res.steps))
    assert all(isinstance(c[1], StereoFrame) and c[3].shape == (120, 160) for c in calls)
    assert [c[4] for c in calls] == res.commands
    assert np.allclose([[c[5].x, c[5].z, c[5].altitude, c[5].yaw] for c in calls], res.states[:-1])
    assert any(d.name == "pole" for c in calls for d in c[2])
    s = res.summary()
    assert s["outcome"] == "goal" and s["steps"] == res.steps and s["perception"] == res.perception


def test_an_image_detector_callable_drives_the_loop():
    seen = []

    def fake_model(image):
        seen.append(image.shape + (image.dtype,))
        return []

    from uadlib.sim.flight.perception import ImageDetector

    perception = FlightPerception(ImageDetector(fake_model, "fake"), TruthDepth())
    assert perception.needs_images
    res = simulate_flight(empty_course(16.0), perception, _config(max_steps=3))
    assert seen == [(120, 160, 3, np.dtype(np.uint8))] * 3 and res.steps == 3
    assert res.perception.startswith("fake")


def test_a_decide_hook_replaces_perception_and_planner():
    """``decide`` gets every shaded frame and its command flies the drone: hovering keeps it in place."""
    seen = []

    class Decision:
        def __init__(self, frame):
            self.detections, self.depth, self.command = [], frame.depth, Command("hover_rotate")

    def decide(frame):
        seen.append(frame.left.shape)
        return Decision(frame)

    result = simulate_flight(empty_course(), config=_config(max_steps=4), decide=decide)
    assert seen == [(TINY.height, TINY.width, 3)] * 4 and result.actions == ["hover_rotate"] * 4
    assert np.allclose(result.states[:, :2], result.states[0, :2])  # hovering: no ground motion
    assert result.perception == "the vehicle pipeline"
    with pytest.raises(ValueError, match="render_images"):
        simulate_flight(empty_course(), config=_config(max_steps=1, render_images=False), decide=decide)
