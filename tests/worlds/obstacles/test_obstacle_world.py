"""The 3-D stereo obstacle world: ray-cast geometry against closed forms, stereo consistency, labels,
pose conventions, clearance, textures and the calibration it hands to uadlib.stereo."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from uadlib.sim.flight.calibration import rig_calibration
from uadlib.stereo import (
    SGBMConfig,
    compute_disparity,
    depth_map,
    load_calibration,
    rectification_maps,
    rectify_pair,
    save_calibration,
)
from uadlib.worlds.obstacles import (
    KINDS,
    Environment,
    Obstacle,
    Pose,
    StereoRig,
    car,
    person,
    pole,
    project,
    random_environment,
    random_obstacles,
    render_geometry,
    render_stereo,
    render_view,
    tree,
    wall,
)
from uadlib.worlds.obstacles import textures as tex
from uadlib.worlds.stereo_scenes import render_rectified_pair

# odd sizes put a pixel centre exactly on the optical axis
RIG = StereoRig(161, 121, 700.0 * 161 / 640)
FLAT = Environment(shadows=False)


def _centre(rig: StereoRig) -> tuple[int, int]:
    return int(rig.cy), int(rig.cx)


# --- camera -------------------------------------------------------------------------------------


def test_rig_intrinsics_and_scaling():
    rig = StereoRig()
    assert (rig.fx, rig.fy, rig.cx, rig.cy) == (700.0, 700.0, 319.5, 239.5)
    np.testing.assert_array_equal(rig.K, [[700, 0, 319.5], [0, 700, 239.5], [0, 0, 1]])
    small = rig.scaled(320, 240)
    assert small.focal_px == 350.0 and small.cx == 159.5 and small.baseline_m == rig.baseline_m
    # the same horizontal field of view: the image edge sees the same ray slope
    assert math.isclose((small.width - 1 - small.cx) / small.fx, (rig.width - 1 - rig.cx) / rig.fx, rel_tol=0.01)
    with pytest.raises(ValueError, match="focal_px"):
        StereoRig(focal_px=-1.0)


def test_calibration_round_trips_and_is_an_identity_rectification(tmp_path):
    rig = StereoRig(160, 120, 175.0, 0.12)
    calib = rig_calibration(rig)
    for suffix in (".yaml", ".json"):
        path = tmp_path / f"rig{suffix}"
        save_calibration(calib, path)
        back = load_calibration(path)
        assert back.focal_px == pytest.approx(175.0) and back.baseline == pytest.approx(0.12)
        assert back.principal_point == pytest.approx((rig.cx, rig.cy))
        np.testing.assert_allclose(back.Q, calib.Q)
    # Q maps (u, v, d, 1) to the point at depth f·B/d
    u, v, d = 40.0, 70.0, 8.0
    X = calib.Q @ np.array([u, v, d, 1.0])
    assert X[2] / X[3] == pytest.approx(175.0 * 0.12 / d)
    assert X[0] / X[3] == pytest.approx((u - rig.cx) * 0.12 / d)
    # rectification leaves the rendered images as they are
    maps = rectification_maps(calib)
    frame = render_stereo([wall(0.0, 3.0, 10.0, 6.0)], rig, noise_sigma=0.0)
    left, right = rectify_pair(frame.left, frame.right, maps)
    assert np.abs(left.astype(int) - frame.left)[2:-2, 2:-2].max() <= 1
    assert np.abs(right.astype(int) - frame.right)[2:-2, 2:-2].max() <= 1


def test_pose_rotation_conventions():
    level = Pose(yaw=0.0)
    np.testing.assert_allclose(level.rotation, np.diag([1.0, -1.0, 1.0]), atol=1e-15)
    turned = Pose(yaw=0.5)
    np.testing.assert_allclose(turned.rotation[:, 2], [math.sin(0.5), 0.0, math.cos(0.5)])
    up = Pose(pitch=0.2)
    assert up.rotation[1, 2] == pytest.approx(math.sin(0.2))  # the nose rises
    rolled = Pose(roll=0.1)
    assert rolled.rotation[1, 0] < 0  # the camera's x axis tips down: the right side is lower
    pts = np.random.default_rng(0).normal(size=(5, 3))
    pose = Pose(1.0, 2.0, 1.7, 0.3, 0.05, -0.04)
    np.testing.assert_allclose(pose.camera_to_world(pose.world_to_camera(pts)), pts, atol=1e-12)
    np.testing.assert_allclose(pose.rotation.T @ pose.rotation, np.eye(3), atol=1e-12)


# --- geometry against closed forms ---------------------------------------------------------------


def test_pole_straight_ahead_depth_and_silhouette():
    Z, r = 6.0, 0.2
    frame = render_stereo([pole(0.0, Z, radius=r, height=4.0)], RIG, Pose(altitude=1.5), noise_sigma=0.0)
    v, u = _centre(RIG)
    assert frame.depth[v, u] == pytest.approx(Z - r, abs=1e-9)
    assert frame.instance[v, u] == 1
    # along the centre row: the ray of slope a meets the circle x² + (z - Z)² = r² at the nearer root
    a = (np.arange(RIG.width) - RIG.cx) / RIG.fx
    disc = r * r * (1 + a * a) - (a * Z) ** 2
    inside = disc > 0
    expected = (Z - np.sqrt(np.where(inside, disc, 0.0))) / (1 + a * a)
    row = frame.depth[v]
    on_pole = frame.instance[v] == 1
    margin = np.abs(disc) > 1e-6  # skip the grazing pixels at the silhouette
    np.testing.assert_array_equal(on_pole[margin], inside[margin])
    np.testing.assert_allclose(row[inside & margin], expected[inside & margin], rtol=1e-10)


def test_wall_depth_is_its_distance_everywhere_it_covers():
    Z = 4.0
    frame = render_stereo([wall(0.0, Z + 0.1, 6.0, 2.5, 0.2)], RIG, Pose(altitude=1.5), noise_sigma=0.0)
    covered = frame.instance == 1
    assert covered.sum() > 0.3 * covered.size
    np.testing.assert_allclose(frame.depth[covered], Z, rtol=1e-12)
    # its box: x from -3 m to 3 m and y from 0 to 2.5 m at depth Z (top edge 1 m above the camera)
    x1, y1, x2, y2 = frame.boxes[0]
    assert x1 == max(0, math.ceil(RIG.cx - 3.0 * RIG.fx / Z)) and x2 == min(
        RIG.width, math.floor(RIG.cx + 3.0 * RIG.fx / Z) + 1
    )
    assert y1 == math.ceil(RIG.cy - 1.0 * RIG.fy / Z)
    assert frame.kinds == ("wall",) and frame.ranges[0] == pytest.approx(Z)


def test_ground_depth_follows_the_altitude():
    h = 2.2
    view = render_view([], RIG, Pose(altitude=h), environment=FLAT)
    rows = np.arange(RIG.height)
    below = rows > RIG.cy
    expected = h * RIG.fy / (rows[below] - RIG.cy)  # a level camera: Z = h f / (v - cy)
    np.testing.assert_allclose(view.depth[below, 50], expected, rtol=1e-12)
    assert np.isinf(view.depth[rows < RIG.cy]).all()
    assert (view.instance == 0).all()


def test_sphere_crown_and_cone_depths():
    # a round tree whose crown centre is at camera height straight ahead: depth = Z - crown radius
    Z, R = 8.0, 1.5
    t = tree(0.0, Z, height=2.5 + R, trunk_radius=0.1, crown_radius=R, crown_height=2 * R)
    frame = render_stereo([t], RIG, Pose(altitude=2.5), noise_sigma=0.0)
    v, u = _centre(RIG)
    assert frame.depth[v, u] == pytest.approx(Z - R, abs=1e-9)
    # a conifer: the cone's surface at camera height lies at radius R (y1 - y) / (y1 - y0)
    c = tree(0.0, Z, height=4.0, trunk_radius=0.1, crown_radius=2.0, crown_height=3.0, conifer=True)
    frame = render_stereo([c], RIG, Pose(altitude=2.0), noise_sigma=0.0)
    radius_at_eye = 2.0 * (4.0 - 2.0) / 3.0
    assert frame.depth[v, u] == pytest.approx(Z - radius_at_eye, abs=1e-9)


def test_yawed_car_box_face_depth():
    # a car turned by 90 degrees shows its side: the body side plane lies width / 2 before its centre
    c = car(0.0, 7.0, length=4.0, width=1.8, height=1.5, yaw=math.pi / 2)
    frame = render_stereo([c], RIG, Pose(altitude=0.6), noise_sigma=0.0)
    v, u = _centre(RIG)
    assert frame.instance[v, u] == 1
    assert frame.depth[v, u] == pytest.approx(7.0 - 0.9, abs=1e-9)
    assert frame.boxes[0][2] - frame.boxes[0][0] > 4.0 * RIG.fx / 7.0 * 0.9  # its length faces the camera


def test_occlusion_nearest_wins_regardless_of_list_order():
    near = person(0.0, 4.0)
    far = wall(0.0, 9.0, 8.0, 3.0)
    a = render_stereo([near, far], RIG, noise_sigma=0.0)
    b = render_stereo([far, near], RIG, noise_sigma=0.0)
    # the same scene: instance ids swap, depth and images agree
    np.testing.assert_array_equal(a.depth, b.depth)
    swap = np.array([0, 2, 1])
    np.testing.assert_array_equal(a.instance, swap[b.instance])
    np.testing.assert_array_equal(a.left, b.left)
    on_person = a.instance == 1
    assert on_person.any() and (a.depth[on_person] < 4.5).all()
    behind = render_stereo([far], RIG, noise_sigma=0.0)
    assert (behind.instance[on_person] == 1).any()  # the wall is there behind the person


def test_obstacle_to_the_right_appears_right_and_yaw_centres_it():
    target = pole(3.0, 8.0, radius=0.15, height=5.0)
    frame = render_stereo([target], RIG, Pose(), noise_sigma=0.0)
    x1, _, x2, _ = frame.boxes[0]
    expected_u = RIG.cx + RIG.fx * 3.0 / 8.0
    assert x1 > RIG.cx and x1 <= expected_u <= x2
    turned = render_stereo([target], RIG, Pose(yaw=math.atan2(3.0, 8.0)), noise_sigma=0.0)
    x1, _, x2, _ = turned.boxes[0]
    assert abs((x1 + x2) / 2 - (RIG.cx + 0.5)) <= 1.0
    np.testing.assert_allclose(project(RIG, Pose(yaw=math.atan2(3.0, 8.0)), [[3.0, 1.5, 8.0]])[0, :2], [RIG.cx, RIG.cy])


def test_pitch_up_moves_the_scene_down_in_the_image():
    target = pole(0.0, 8.0, radius=0.15, height=1.0)  # its top is below the camera
    level = render_stereo([target], RIG, Pose(), noise_sigma=0.0)
    up = render_stereo([target], RIG, Pose(pitch=0.05), noise_sigma=0.0)
    assert up.boxes[0][1] > level.boxes[0][1]


# --- stereo consistency ---------------------------------------------------------------------------


def _fronto_pair(Z: float, rig: StereoRig):
    # a wall whose front face is at depth Z, wide and tall enough to fill the view
    return render_stereo(
        [wall(0.0, Z + 0.1, 40.0, 30.0, 0.2)], rig, Pose(altitude=1.5), environment=FLAT, noise_sigma=0.0
    )


def test_right_image_is_the_left_shifted_by_the_true_disparity():
    Z = 3.3
    frame = _fronto_pair(Z, RIG)
    d = RIG.fx * RIG.baseline_m / Z
    h, w = RIG.height, RIG.width
    xs, ys = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    left = frame.left.astype(np.float32)
    errors = {}
    for shift in (d, d + 0.5, d - 1.0):
        shifted = cv2.remap(left, xs + np.float32(shift), ys, cv2.INTER_CUBIC)
        errors[shift] = np.abs(shifted - frame.right)[5:-5, 5:-25].mean()
    assert errors[d] < 1.0  # grey levels: interpolation error only
    assert errors[d + 0.5] > 3 * errors[d] and errors[d - 1.0] > 5 * errors[d]


def test_sgbm_recovers_the_true_disparity_of_a_textured_wall():
    """Within SGBM's own sub-pixel error: no worse than on the ideal textured plane of stereo_scenes."""
    rig = StereoRig(320, 240, 350.0)
    config = SGBMConfig(num_disparities=32, block_size=5)

    def median_error(left, right, Z):
        disp = compute_disparity(left, right, config)
        valid = np.isfinite(disp)
        valid[:, :40] = False  # SGBM leaves the left border unmatched
        assert valid.mean() > 0.6
        return np.median(np.abs(disp[valid] - rig.fx * rig.baseline_m / Z))

    for Z in (1.8, 2.7, 4.4):  # non-integer disparities 23.3, 15.6, 9.5 px
        frame = _fronto_pair(Z, rig)
        ours = median_error(frame.left, frame.right, Z)
        ideal_l, ideal_r, _ = render_rectified_pair(rig.fx, (rig.cx, rig.cy), rig.baseline_m, (320, 240), Z)
        ideal = median_error(ideal_l, ideal_r, Z)
        assert ours < 0.3 and ours <= ideal + 0.07, (Z, ours, ideal)
    _, depth = depth_map(frame.left, frame.right, rig_calibration(rig), config)
    assert np.nanmedian(depth[:, 40:]) == pytest.approx(4.4, rel=0.03)


def test_surface_points_of_the_right_view_match_the_left_view():
    """A scene point seen by both cameras has the same depth (the rig is rectified) and disparity f·B/Z."""
    obstacles = [tree(-1.0, 9.0), car(1.5, 7.0, yaw=0.7), person(0.3, 5.0)]
    pose = Pose(altitude=1.4)
    left = render_view(obstacles, RIG, pose, "left", FLAT)
    right = render_view(obstacles, RIG, pose, "right", FLAT)
    v, u = np.nonzero((left.instance > 0) & np.isfinite(left.depth))
    z = left.depth[v, u]
    ur = u - RIG.fx * RIG.baseline_m / z
    keep = ur > 1
    v, u, z, ur = v[keep], u[keep], z[keep], ur[keep]
    # pixel centres in the right image nearest to the projected points: same depth up to the surface slope
    near = np.abs(ur - np.round(ur)) < 0.02
    zr = right.depth[v[near], np.round(ur[near]).astype(int)]
    same = right.instance[v[near], np.round(ur[near]).astype(int)] == left.instance[v[near], u[near]]
    assert same.mean() > 0.95
    np.testing.assert_allclose(zr[same], z[near][same], rtol=0.02)


# --- labels -------------------------------------------------------------------------------------


def test_boxes_match_instance_maps_and_ranges_match_depth():
    rng = np.random.default_rng(3)
    obstacles = random_obstacles(rng, 8, (1.0, 14.0)) + [wall(-2.0, 16.0, 12.0, 4.0)]
    obstacles.append(pole(-1.45, 3.0, radius=0.2))  # cut by the image border
    frame = render_stereo(obstacles, RIG, Pose(altitude=1.6), min_box_pixels=12)
    seen = np.bincount(frame.instance.ravel(), minlength=len(obstacles) + 1)[1:]
    assert list(frame.indices) == [i for i in range(len(obstacles)) if seen[i] >= 12]
    assert frame.kinds == tuple(obstacles[i].kind for i in frame.indices)
    for box, i, rng_i in zip(frame.boxes, frame.indices, frame.ranges):
        ys, xs = np.nonzero(frame.instance == i + 1)
        assert box.tolist() == [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]
        assert rng_i == frame.depth[ys, xs].min()
    border = list(frame.indices).index(len(obstacles) - 1)
    assert frame.boxes[border][0] == 0.0  # clipped to the image
    few = render_stereo(obstacles, RIG, Pose(altitude=1.6), min_box_pixels=400)
    assert set(few.indices) == {i for i in range(len(obstacles)) if seen[i] >= 400}


def test_full_pixels_count_the_unoccluded_area():
    hidden = pole(0.0, 10.0, radius=0.1, height=2.0)
    alone = render_view([hidden], RIG, Pose(), environment=FLAT)
    both = render_view([hidden, wall(0.0, 5.0, 4.0, 3.0)], RIG, Pose(), environment=FLAT)
    assert alone.full_pixels[0] == (alone.instance == 1).sum() > 0
    assert both.full_pixels[0] == alone.full_pixels[0] and (both.instance == 1).sum() == 0


# --- clearance ------------------------------------------------------------------------------------


def test_clearance_of_a_pole_against_closed_forms():
    p = pole(1.0, 2.0, radius=0.1, height=3.0)
    pts = np.array(
        [
            [2.0, 1.0, 2.0],  # beside: horizontal distance minus radius
            [1.0, 4.0, 2.0],  # above the axis: distance to the top disk
            [1.5, 3.5, 2.0],  # above and beside: distance to the top rim
            [1.05, 1.0, 2.0],  # inside: the nearer of side and caps, negative
        ]
    )
    expected = [0.9, 1.0, math.hypot(0.4, 0.5), -0.05]
    np.testing.assert_allclose(p.clearance(pts), expected, atol=1e-12)


def test_clearance_of_a_yawed_wall_against_closed_forms():
    w = wall(0.0, 5.0, width=4.0, height=2.0, thickness=0.2, yaw=math.pi / 2)  # spans Z from 3 to 7, faces -X
    pts = np.array([[-1.1, 1.0, 5.0], [0.0, 1.0, 8.0], [-1.1, 3.0, 8.0], [0.0, 1.0, 5.0]])
    expected = [1.0, 1.0, math.sqrt(1.0 + 1.0 + 1.0), -0.1]
    np.testing.assert_allclose(w.clearance(pts), expected, atol=1e-12)


def test_clearance_of_sphere_and_cone():
    t = tree(0.0, 0.0, height=6.0, trunk_radius=0.1, crown_radius=1.0, crown_height=2.0)
    assert t.clearance(np.array([[0.0, 5.0, 3.0]]))[0] == pytest.approx(2.0)  # crown sphere centre at y = 5
    c = tree(0.0, 0.0, height=6.0, trunk_radius=0.1, crown_radius=2.0, crown_height=4.0, conifer=True)
    assert c.clearance(np.array([[0.0, 7.0, 0.0]]))[0] == pytest.approx(1.0)  # above the apex
    # beside the slant: distance to the line from (2, 2) to (0, 6) in the (rho, y) plane
    q = np.array([3.0, 4.0])
    a, b = np.array([2.0, 2.0]), np.array([0.0, 6.0])
    s = np.clip((q - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
    assert c.clearance(np.array([[0.0, 4.0, 3.0]]))[0] == pytest.approx(np.linalg.norm(q - (a + s * (b - a))))
    assert c.clearance(np.array([[0.0, 3.0, 0.0]]))[0] < 0  # inside the cone


def test_clearance_is_zero_on_every_rendered_surface_point():
    rng = np.random.default_rng(11)
    obstacles = random_obstacles(rng, 6, (2.0, 10.0), kinds=KINDS)
    pose = Pose(altitude=1.7)
    view = render_view(obstacles, RIG, pose, environment=FLAT)
    v, u = np.nonzero(view.instance > 0)
    z = view.depth[v, u]
    cam = np.stack([(u - RIG.cx) * z / RIG.fx, (v - RIG.cy) * z / RIG.fy, z], axis=1)
    world = pose.camera_to_world(cam)
    for i, ob in enumerate(obstacles):
        mine = view.instance[v, u] == i + 1
        if mine.any():
            np.testing.assert_allclose(ob.clearance(world[mine]), 0.0, atol=1e-6)


# --- determinism, validation, placement -----------------------------------------------------------


def test_rendering_is_deterministic_and_the_seed_only_draws_noise():
    obstacles = [tree(-1.0, 9.0), car(1.5, 7.0, yaw=0.7)]
    a = render_stereo(obstacles, RIG, seed=4, noise_sigma=2.0)
    b = render_stereo(obstacles, RIG, seed=4, noise_sigma=2.0)
    c = render_stereo(obstacles, RIG, seed=5, noise_sigma=2.0)
    np.testing.assert_array_equal(a.left, b.left)
    np.testing.assert_array_equal(a.right, b.right)
    assert not np.array_equal(a.left, c.left)
    np.testing.assert_array_equal(a.depth, c.depth)
    clean = [render_stereo(obstacles, RIG, seed=s, noise_sigma=0.0).left for s in (1, 2)]
    np.testing.assert_array_equal(clean[0], clean[1])
    assert (a.left.astype(float) - clean[0]).std() == pytest.approx(2.0, rel=0.15)


def test_obstacle_validation():
    with pytest.raises(ValueError, match="kind"):
        Obstacle("bridge", 0.0, 0.0)
    with pytest.raises(ValueError, match="radius"):
        pole(0.0, 1.0, radius=0.0)
    with pytest.raises(ValueError, match="crown_height"):
        tree(0.0, 1.0, height=3.0, crown_radius=1.0, crown_height=1.0)
    with pytest.raises(ValueError, match="colour"):
        car(0.0, 1.0, colour=(0, 0, 300))
    with pytest.raises(ValueError, match="camera"):
        render_view([], RIG, camera="middle")


def test_random_obstacles_respect_range_spacing_and_camera_clearance():
    pose = Pose(x=3.0, z=-2.0, altitude=1.8, yaw=0.8)
    fwd = np.array([math.sin(0.8), math.cos(0.8)])
    right = np.array([math.cos(0.8), -math.sin(0.8)])
    for seed in range(5):
        obs = random_obstacles(np.random.default_rng(seed), (3, 9), (2.0, 12.0), pose=pose, half_width=5.0)
        again = random_obstacles(np.random.default_rng(seed), (3, 9), (2.0, 12.0), pose=pose, half_width=5.0)
        assert obs == again
        assert 1 <= len(obs) <= 9 and {o.kind for o in obs} <= {"pole", "tree", "person", "car"}
        rel = np.array([[o.x - pose.x, o.z - pose.z] for o in obs])
        assert (rel @ fwd >= 2.0 - 1e-9).all() and (rel @ fwd <= 12.0 + 1e-9).all()
        assert (np.abs(rel @ right) <= 5.0 + 1e-9).all()
        for i, a in enumerate(obs):
            assert a.clearance(pose.centre[None])[0] > 0.5
            for b in obs[i + 1 :]:
                assert math.hypot(a.x - b.x, a.z - b.z) > a.footprint_radius + b.footprint_radius
    counts = [len(random_obstacles(np.random.default_rng(s), 4)) for s in range(3)]
    assert counts == [4, 4, 4]
    with pytest.raises(ValueError, match="kind"):
        random_obstacles(np.random.default_rng(0), 2, kinds=("pole", "bus"))


def test_random_environment_varies_the_light():
    envs = [random_environment(np.random.default_rng(s)) for s in range(6)]
    assert len({e.sun_azimuth for e in envs}) == 6
    assert all(e.sun_direction[1] > 0 and np.isclose(np.linalg.norm(e.sun_direction), 1.0) for e in envs)


# --- textures and shading -------------------------------------------------------------------------


def test_noise_pyramid_is_band_limited_and_unit_at_full_resolution():
    levels = tex.noise_pyramid()
    assert levels[0].shape == (tex.TILE_SIZE, tex.TILE_SIZE) and levels[0].std() == pytest.approx(1.0, rel=1e-5)
    stds = [lv.std() for lv in levels]
    assert all(a >= b for a, b in zip(stds, stds[1:])) and stds[-1] < 1e-6
    for lv in levels[:6]:
        power = np.abs(np.fft.fft2(lv)) ** 2
        k = np.fft.fftfreq(lv.shape[0])
        radius = np.hypot(k[:, None], k[None, :])
        assert power[radius >= 0.5].sum() < 1e-9 * power.sum()  # nothing at or above Nyquist


def test_sample_noise_is_periodic_and_matches_the_levels():
    levels = tex.noise_pyramid()
    rng = np.random.default_rng(0)
    s, t = rng.uniform(0, 5, 200), rng.uniform(0, 5, 200)
    fine = np.full(200, 1e-6)  # a footprint below a texel reads level 0
    a = tex.sample_noise(s, t, fine)
    b = tex.sample_noise(s + 3 * tex.TILE_PERIOD_M, t - tex.TILE_PERIOD_M, fine)
    np.testing.assert_allclose(a, b, atol=2e-3)
    # exact texel centres of level 0 read the stored values
    i, j = rng.integers(0, tex.TILE_SIZE, 50), rng.integers(0, tex.TILE_SIZE, 50)
    got = tex.sample_noise(j * tex.TEXEL_M, i * tex.TEXEL_M, np.full(50, 1e-6))
    np.testing.assert_allclose(got, levels[0][i, j], atol=1e-4)


def test_groove_shade_matches_a_brute_force_box_filter():
    rng = np.random.default_rng(2)
    positions = np.array([-1.0, 0.3, 2.5])
    coord = rng.uniform(-3, 4, 500)
    foot = rng.uniform(0.001, 0.5, 500)
    got = tex.groove_shade(coord, positions, 0.02, foot)
    lo = np.maximum(coord[:, None] - foot[:, None] / 2, positions - 0.01)
    hi = np.minimum(coord[:, None] + foot[:, None] / 2, positions + 0.01)
    expected = np.clip(np.clip(hi - lo, 0, None).sum(1) / foot, 0, 1)
    np.testing.assert_allclose(got, expected, atol=1e-6)


def _wall_texture(Z: float, rig: StereoRig) -> np.ndarray:
    frame = render_stereo(
        [wall(0.0, Z + 0.1, 80.0, 60.0, 0.2)], rig, Pose(altitude=1.5), environment=FLAT, noise_sigma=0.0
    )
    return cv2.cvtColor(frame.left, cv2.COLOR_BGR2GRAY).astype(np.float64)


def _subpixel_shift_error(Z: float) -> float:
    """How far the right view of a far textured wall is from the left view shifted by the sub-pixel
    disparity (cubic interpolation), relative to the texture's contrast. A band-limited image
    interpolates well; an aliased one does not, since its samples no longer determine what lies between."""
    frame = _fronto_pair(Z, RIG)
    d = RIG.fx * RIG.baseline_m / Z
    xs, ys = np.meshgrid(np.arange(RIG.width, dtype=np.float32), np.arange(RIG.height, dtype=np.float32))
    left, right = frame.left.astype(np.float32), frame.right.astype(np.float32)
    shifted = cv2.remap(left, xs + np.float32(d), ys, cv2.INTER_CUBIC)
    inner = (slice(5, -5), slice(5, -10))
    return float(np.abs(shifted - right)[inner].mean() / right[inner].std())


def test_textures_do_not_alias_far_away(monkeypatch):
    for Z in (8.0, 15.0):
        assert _subpixel_shift_error(Z) < 0.12
    # the same measure catches aliasing: reading finer levels than the footprint asks for breaks it
    monkeypatch.setattr(tex, "LEVEL_BIAS", -3.0)
    assert _subpixel_shift_error(15.0) > 0.4


def test_texture_contrast_at_pixel_scale_holds_from_near_to_far():
    rig = StereoRig(96, 72, 105.0 * 4)  # a long lens: the wall fills the view at 1 m and at 15 m alike

    def pixel_contrast(Z):
        img = _wall_texture(Z, rig)
        return np.abs(np.diff(img, axis=1))[4:-4, 4:-4].mean()

    near, far = pixel_contrast(1.0), pixel_contrast(15.0)
    assert near > 1.5 and far > 1.5  # grey levels per pixel: something for block matching everywhere
    assert 0.5 < near / far < 2.0  # the 1/k pattern looks alike at every distance


def test_lambert_shading_follows_the_sun():
    albedo = np.full((3, 3), 100.0, np.float32)
    out = tex.lambert(albedo, np.array([1.0, 0.0, -1.0]), np.zeros(3), np.array([1.0, 1.0, 1.0]), 0.8, 0.4)
    np.testing.assert_allclose(out[:, 0], [100 * (0.3 + 0.8), 100 * 0.3, 100 * 0.3], rtol=1e-6)
    # a wall facing the sun is brighter than one facing away
    sunny = Environment(sun_azimuth=math.pi, sun_elevation=0.3, shadows=False)  # the sun behind the camera
    front = render_view([wall(0.0, 4.0, 8.0, 4.0)], RIG, environment=sunny)
    back = render_view([wall(0.0, 4.0, 8.0, 4.0)], RIG, environment=Environment(sun_azimuth=0.0, sun_elevation=0.3))
    on = front.instance == 1
    assert front.image[on].mean() > back.image[on].mean() + 20


def test_shadows_fall_on_the_ground_away_from_the_sun():
    env = Environment(sun_azimuth=-math.pi / 2, sun_elevation=0.6)  # the sun towards -X: shadows fall to +X
    target = pole(0.0, 6.0, radius=0.25, height=4.0)
    lit = render_view([target], RIG, Pose(altitude=1.5), environment=Environment(**{**env.__dict__, "shadows": False}))
    shaded = render_view([target], RIG, Pose(altitude=1.5), environment=env)
    darker = (lit.image.astype(int).sum(-1) - shaded.image.astype(int).sum(-1)) > 30
    ys, xs = np.nonzero(darker)
    assert len(xs) > 20 and (xs > RIG.cx).mean() > 0.95 and (lit.instance[ys, xs] == 0).all()


def test_render_geometry_is_the_ground_truth_of_render_stereo():
    obstacles = [tree(-1.0, 9.0), car(1.5, 7.0, yaw=0.7), wall(0.0, 14.0)]
    pose = Pose(altitude=1.9, yaw=0.1)
    full = render_stereo(obstacles, RIG, pose)
    geometry = render_geometry(obstacles, RIG, pose)
    np.testing.assert_array_equal(full.depth, geometry.depth)
    np.testing.assert_array_equal(full.instance, geometry.instance)
    np.testing.assert_array_equal(full.boxes, geometry.boxes)
    np.testing.assert_array_equal(full.ranges, geometry.ranges)
    assert full.kinds == geometry.kinds and geometry.left.shape == (0, 0, 3)
