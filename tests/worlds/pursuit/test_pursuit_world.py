"""The drone-pursuit world: pinhole projection, tight target boxes, anti-aliasing, the follower's
commands and lag, determinism, the target's attitude."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from uadlib.worlds.obstacles import Pose
from uadlib.worlds.pursuit import PursuitWorld
from uadlib.worlds.pursuit import world as pursuit_world
from uadlib.worlds.pursuit.motion import (
    FOLLOWER_LAG_S,
    GRAVITY,
    MAX_YAW_RATE,
    _align,
    camera_rotation,
    command_values,
)
from uadlib.worlds.pursuit.target import render_target
from uadlib.worlds.pursuit.world import focal_from_fov

SIZE = (161, 121)  # odd: a pixel centre on the optical axis


def _world(seed: int = 3, follower: str = "commanded") -> PursuitWorld:
    return PursuitWorld(seed, SIZE, follower=follower)


def test_focal_length_and_hand_computed_projection():
    assert focal_from_fov(640, 70.0) == pytest.approx(320 / math.tan(math.radians(35)))
    assert focal_from_fov(640, 90.0) == pytest.approx(320.0)
    world = _world()
    f = 80.5 / math.tan(math.radians(35))  # half of 161 px over tan(35 deg)
    assert world.rig.focal_px == pytest.approx(f)
    pose = world.camera_pose
    # a point 0.5 m right, 0.2 m up and 4 m ahead of the camera lands right of and above the centre
    point = pose.camera_to_world(np.array([[0.5, -0.2, 4.0]]))
    u, v, z = world.project(point)[0]
    assert z == pytest.approx(4.0)
    assert u == pytest.approx(80.0 + f * 0.5 / 4.0 + 0.5)  # pixel-centre cx = 80, +0.5 to edge coordinates
    assert v == pytest.approx(60.0 - f * 0.2 / 4.0 + 0.5)


def test_camera_rotation_matches_the_obstacle_world_pose():
    for yaw, pitch, roll in [(0.3, -0.1, 0.05), (-2.0, 0.2, -0.1), (0.0, 0.0, 0.0)]:
        ours = camera_rotation(np.array(yaw), np.array(pitch), np.array(roll))
        np.testing.assert_allclose(ours, Pose(yaw=yaw, pitch=pitch, roll=roll).rotation, atol=1e-12)


def _mask_box(alpha: np.ndarray) -> tuple[int, int, int, int]:
    ys, xs = np.nonzero(alpha > 0)
    return xs.min(), ys.min(), xs.max() + 1, ys.max() + 1


def test_box_is_tight_around_the_rendered_mask_and_holds_the_target_centre():
    world = _world(4, "scripted")
    checked = 0
    for frame in range(0, 150, 15):
        world.seek(frame)
        box, alpha = world.target_box(), world.target_alpha()
        if box is None:
            assert not alpha.any()
            continue
        x1, y1, x2, y2 = _mask_box(alpha)
        # the box is tight at sub-pixel resolution: its pixel hull is exactly the mask's
        assert (math.floor(box[0]), math.floor(box[1]), math.ceil(box[2]), math.ceil(box[3])) == (x1, y1, x2, y2)
        assert 0 <= box[0] < box[2] <= SIZE[0] and 0 <= box[1] < box[3] <= SIZE[1]
        u, v, _ = world.project(world.target_position[None])[0]
        if 0 < u < SIZE[0] and 0 < v < SIZE[1]:
            assert box[0] <= u <= box[2] and box[1] <= v <= box[3]
        checked += 1
    assert checked >= 5


def test_pointed_views_are_crops_around_their_centre():
    """A view turned to the target's box centre shows the target centred, at the frame's scale."""
    world = _world(4, "scripted")
    for frame in (0, 40, 80):
        world.seek(frame)
        box = world.target_box()
        if box is None:
            continue
        size = (48, 36)
        img, crop_box = world.render_pointed((box[0] + box[2]) / 2, (box[1] + box[3]) / 2, size)
        assert img.shape == (36, 48, 3) and crop_box is not None
        np.testing.assert_allclose((crop_box[0] + crop_box[2]) / 2, 24.0, atol=0.75)
        np.testing.assert_allclose((crop_box[1] + crop_box[3]) / 2, 18.0, atol=0.75)
        np.testing.assert_allclose(crop_box[2:] - crop_box[:2], box[2:] - box[:2], rtol=0.15, atol=0.6)


def test_no_box_when_the_target_is_behind_the_camera():
    world = _world(5)
    for _ in range(60):  # turn right at the yaw-rate limit for two seconds: more than half a turn
        world.step({"yaw_rate": MAX_YAW_RATE})
    cam = world.camera_pose.world_to_camera(world.target_position[None])[0]
    assert cam[2] < 0
    assert world.target_box() is None and not world.target_alpha().any()
    assert world.target_distance() == pytest.approx(np.linalg.norm(world.target_position - world.camera_pose.centre))


def test_small_targets_stay_antialiased_blobs():
    """A drone ~6 px wide (rotor tip to tip), tilted 30 degrees towards the camera so the rotor discs show:
    coverage sums to a steady area under sub-pixel shifts, some pixel is solid, the box spans the rotors."""
    world = _world(2)
    model = world.drone
    cam_rot = np.eye(3) @ np.diag([1.0, -1.0, 1.0])  # camera looking along +Z, level
    focal = world.rig.focal_px
    distance = model.width * focal / 6.0  # 6 px across
    areas, peaks = [], []
    for shift in np.linspace(0, 1, 5):
        pos = np.array([shift * distance / focal, 5.0, distance])
        tilt = _align(np.array([0.0, 1.0, 0.0]), np.array([0.0, math.cos(0.5), -math.sin(0.5)]))
        layer = render_target(model, tilt, pos, cam_rot, np.array([0.0, 5.0, 0.0]), focal, SIZE,
                              np.array([0.0, 1.0, 0.0]), 0.8, 0.5)  # fmt: skip
        areas.append(layer.alpha.sum())
        peaks.append(layer.alpha.max())
        assert 5.0 <= layer.box[2] - layer.box[0] <= 6.5
    assert np.ptp(areas) < 0.08 * np.mean(areas)
    assert min(peaks) > 0.6


def test_pixels_in_the_box_show_the_drone():
    world = _world(2, "scripted")
    distances = []
    for frame in range(0, 150, 5):
        world.seek(frame)
        distances.append(world.target_distance() if world.target_box() is not None else np.inf)
    world.seek(5 * int(np.argmin(distances)))  # the nearest instant with the target in view
    img, box, alpha = world.render().astype(np.float64), world.target_box(), world.target_alpha()
    assert box is not None
    ys, xs = np.nonzero(alpha > 0.9)
    assert len(ys) >= 10
    layer = world._layer()
    r0, c0 = layer.origin
    # where the target covers a pixel fully, the image is the target's colour (up to camera response and noise)
    expected = layer.colour[ys - r0, xs - c0]
    lut = world._look[0][:, 0, :].astype(np.float64)
    mapped = np.stack([lut[np.clip(expected[:, c] + 0.5, 0, 255).astype(int), c] for c in range(3)], 1)
    assert np.median(np.abs(img[ys, xs] - mapped)) < 12


def test_commands_move_the_view_as_expected():
    """Turning right or sliding right moves the target left in the image; climbing moves it down;
    flying forward brings it nearer."""

    def after(command, frames=10):
        world = _world(2)
        for _ in range(frames):
            world.step(command)
        u, v, _ = world.project(world.target_position[None])[0]
        return u, v, world.target_distance()

    u0, v0, d0 = after(None)
    assert after({"yaw_rate": 0.5})[0] < u0 - 3
    assert after({"yaw_rate": -0.5})[0] > u0 + 3
    assert after(SimpleNamespace(vx=1.0, vy=0.0, vz=0.0, yaw_rate=0.0))[0] < u0 - 1
    assert after({"vy": -1.0})[1] > v0 + 1  # vy is down: -1 climbs, the target sinks in the image
    assert after({"vz": 2.0})[2] < d0 - 0.3


def test_a_simple_servo_on_the_true_position_keeps_the_target_centred():
    """The world is followable by its commands: turn and climb towards the target's image position, fly
    to keep 4 m (proportional control on the true projection; a tracker's box would take its place)."""
    world = PursuitWorld(1, SIZE)
    centred = 0
    for _ in range(150):
        u, v, z = world.project(world.target_position[None])[0]
        assert z > 0
        u, v = u - SIZE[0] / 2, v - SIZE[1] / 2
        centred += abs(u) < SIZE[0] / 6 and abs(v) < SIZE[1] / 6
        d, f = world.target_distance(), world.rig.focal_px
        world.step({"yaw_rate": 8.0 * u / f, "vy": 8.0 * d * v / f, "vz": 2.0 * (d - 4.0)})
    assert centred / 150 > 0.85
    assert world.target_box() is not None


def test_first_order_lag():
    world = _world(8)
    dt = 1 / 30
    world.step({"vz": 2.0})
    np.testing.assert_allclose(world._commanded.velocity, [0, 0, 2.0 * (1 - math.exp(-dt / FOLLOWER_LAG_S)), 0])
    for _ in range(89):
        world.step({"vz": 2.0})
    assert world._commanded.velocity[2] == pytest.approx(2.0 * (1 - math.exp(-3.0 / FOLLOWER_LAG_S)))
    assert world.frame_index == 90 and world.time == pytest.approx(3.0)


def test_command_forms_and_limits():
    np.testing.assert_array_equal(command_values(None), [0, 0, 0, 0])
    np.testing.assert_array_equal(command_values({"vx": 1.0}), [1, 0, 0, 0])
    np.testing.assert_array_equal(command_values(SimpleNamespace(vz=-2.0, yaw_rate=9.0)), [0, 0, -2, MAX_YAW_RATE])
    with pytest.raises(ValueError, match="finite"):
        command_values({"vx": float("nan")})


def test_determinism_and_seek_equals_stepping():
    a, b = _world(11, "scripted"), _world(11, "scripted")
    for _ in range(3):
        a.step()
    b.seek(3)
    assert np.array_equal(a.render(), b.render())
    np.testing.assert_array_equal(a.target_box(), b.target_box())
    c = _world(12, "scripted")
    c.seek(3)
    assert not np.array_equal(a.render(), c.render())
    # hovering and the scripted follower start from the same view
    assert np.array_equal(_world(11).render(), _world(11, "scripted").render())
    with pytest.raises(ValueError, match="scripted"):
        _world(11).seek(2)


def test_target_attitude_follows_thrust():
    """The body's up axis is the direction of acceleration plus gravity (until the tilt limit)."""
    motion = _world(13).motion
    h = 1 / 240
    t = np.arange(0, 4, h)
    p = motion.target_position(t)
    acc = np.gradient(np.gradient(p, h, axis=0), h, axis=0)
    for k in range(40, len(t) - 40, 97):
        rot = motion.target_rotation(float(t[k]))
        np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-9)
        assert np.linalg.det(rot) == pytest.approx(1.0)
        thrust = acc[k] + [0.0, GRAVITY, 0.0]
        thrust /= np.linalg.norm(thrust)
        if math.acos(thrust[1]) < 0.5:
            # within the wobble (about 2 degrees) of the thrust axis
            assert rot[:, 1] @ thrust > math.cos(0.08)


def test_pace_flies_the_same_path_slower():
    fast, slow = _world(9, "scripted"), PursuitWorld(9, SIZE, follower="scripted", pace=0.5)
    fast.seek(30)
    slow.seek(60)
    np.testing.assert_allclose(slow.target_position, fast.target_position, atol=1e-12)
    t = np.arange(0, 3, 1 / 30)
    np.testing.assert_allclose(slow.motion.target_position(2 * t), fast.motion.target_position(t), atol=1e-12)
    # half the speed: the same path length takes twice the time
    length = [np.linalg.norm(np.diff(w.motion.target_position(t), axis=0), axis=1).sum() for w in (fast, slow)]
    assert length[1] < 0.6 * length[0]


def test_motion_blur_follows_the_camera_rotation():
    """A yaw of d over one frame shifts the principal point by f tan(d); the blur is half of that (the
    shutter), along the image's x axis, and spreads a dot over that length, keeping its energy."""
    world = _world(10, "scripted")
    world.seek(5)
    pose = world.camera_pose
    world._previous_rotation = Pose(pose.x, pose.z, pose.altitude, pose.yaw - 0.02, pose.pitch, pose.roll).rotation
    du, dv = world._blur()
    f = world.rig.focal_px
    # the yaw turns about the world's vertical; with the camera's small pitch and roll the shift is nearly horizontal
    assert du == pytest.approx(-0.5 * f * math.tan(0.02), rel=0.02) and abs(dv) < 0.05 * abs(du)
    dot = np.zeros((21, 21, 3), np.uint8)
    dot[10, 10] = 200
    blurred = pursuit_world._motion_blur(dot, 6.0, 0.0).astype(float)
    assert abs(blurred.sum() - dot.sum()) <= 3 * 21 * 2  # energy kept (up to rounding)
    cols = np.flatnonzero(blurred[10, :, 0] > 0)
    assert cols[0] >= 6 and cols[-1] <= 14 and len(cols) >= 5 and blurred[:9].sum() == 0
    assert np.array_equal(pursuit_world._motion_blur(dot, 1.0, 0.5), dot)  # under 1.5 px: unchanged


def test_align_rotates_a_onto_b():
    rng = np.random.default_rng(0)
    for _ in range(5):
        a, b = rng.normal(size=3), rng.normal(size=3)
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        r = _align(a, b)
        np.testing.assert_allclose(r @ a, b, atol=1e-12)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)


@pytest.mark.parametrize("size", [(16, 16), (32, 24)])
def test_tiny_images_render(size):
    assert PursuitWorld(0, size).render().shape == (size[1], size[0], 3)


def test_bad_arguments():
    with pytest.raises(ValueError, match="image_size"):
        PursuitWorld(0, (8, 8))
    with pytest.raises(ValueError, match="fov_deg"):
        PursuitWorld(0, fov_deg=5.0)
    with pytest.raises(ValueError, match="follower"):
        PursuitWorld(0, follower="chasing")
    with pytest.raises(ValueError, match="pace"):
        PursuitWorld(0, pace=0.0)
