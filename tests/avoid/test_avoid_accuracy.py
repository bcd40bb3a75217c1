"""Algorithm 2 on rendered stereo pairs with SGBM depth (paper 000, Table 4): within 3 % of the true
distance up to 8 m and 5 % at 9-10 m, for every kind, clean and with 10 % of the depth pixels corrupted.

Each obstacle stands straight ahead with its nearest surface at the stated distance and the camera at
the height of the part that is nearest (a pole at 1.5 m, a round crown at its widest, a person's
torso, a car's rear face). The boxes are the frame's ground-truth boxes (the detector is not under
test) and the truth is the frame's ``ranges``, the minimum true depth over the obstacle's pixels.
"""

import numpy as np
import pytest

from uadlib.avoid import adaptive_distances
from uadlib.stereo import SGBMConfig, compute_disparity, depth_from_disparity
from uadlib.worlds.obstacles import Pose, StereoRig, car, person, pole, render_stereo, tree

RIG = StereoRig(width=640, height=480, focal_px=700.0, baseline_m=0.12)
# f·B / 1 m = 84 px: 96 disparities reach 0.875 m. The smoothness penalties are those of a 1-pixel
# block (8·cn, 32·cn): OpenCV's usual 8·cn·b², 32·cn·b² lock fronto-parallel surfaces to whole
# disparities (docs/avoid.md), several percent of depth at 8-10 m.
SGBM = SGBMConfig(num_disparities=96, block_size=5, p1=24, p2=96)
CORRUPTION = (np.nan, 0.0, -1.0, 1e4)


def scene(kind: str, distance: float):
    """Obstacles and camera pose with the obstacle's nearest surface ``distance`` ahead."""
    if kind == "pole":
        return [pole(0.0, distance + 0.08, radius=0.08)], Pose(altitude=1.5)
    if kind == "tree":  # the crown (radius 2) is widest between 4.2 and 5 m up
        return [tree(0.0, distance + 2.0, height=7.0, crown_radius=2.0)], Pose(altitude=4.6)
    if kind == "person":  # torso radius 0.72 · 0.22 m, torso from 0.82 to 1.47 m
        return [person(0.0, distance + 0.72 * 0.22, radius=0.22)], Pose(altitude=1.2)
    if kind == "car":  # seen from behind; the body's rear face spans 0.2-0.93 m
        return [car(0.0, distance + 2.2, length=4.4)], Pose(altitude=0.6)
    raise ValueError(kind)


def corrupt(depth: np.ndarray, fraction: float, seed: int) -> np.ndarray:
    """A copy with ``fraction`` of the pixels set to NaN, 0, negative or 1e4 (a quarter each)."""
    rng = np.random.default_rng(seed)
    out = depth.copy()
    hit = rng.random(depth.shape) < fraction
    out[hit] = rng.choice(CORRUPTION, int(hit.sum()))
    return out


def measure(kind: str, distance: float) -> tuple[float, float, float]:
    """(clean estimate, corrupted estimate, truth) of the obstacle's distance."""
    obstacles, pose = scene(kind, distance)
    frame = render_stereo(obstacles, RIG, pose, seed=int(distance))
    disparity = compute_disparity(frame.left, frame.right, SGBM)
    depth = depth_from_disparity(disparity, RIG.focal_px, RIG.baseline_m)
    i = frame.kinds.index(kind)
    box, truth = frame.boxes[i : i + 1], float(frame.ranges[i])
    clean = adaptive_distances(box, [kind], depth)[0]
    broken = adaptive_distances(box, [kind], corrupt(depth, 0.10, seed=int(distance)))[0]
    return float(clean), float(broken), truth


def bar(distance: float) -> float:
    return 0.03 if distance <= 8 else 0.05


def check(kind: str, distance: float) -> None:
    clean, broken, truth = measure(kind, distance)
    assert truth == pytest.approx(distance, abs=0.01), "the scene puts the nearest surface at the distance"
    for label, estimate in (("clean", clean), ("corrupted", broken)):
        error = abs(estimate / truth - 1)
        assert error <= bar(distance), f"{kind} at {distance} m ({label}): {estimate:.3f} m, {error:.1%} off"


@pytest.mark.parametrize("kind", ["tree", "car"])
@pytest.mark.parametrize("distance", [2.0, 6.0, 9.0])
def test_table4_accuracy_small(kind, distance):
    check(kind, distance)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pole", "tree", "person", "car"])
@pytest.mark.parametrize("distance", [float(d) for d in range(1, 11)])
def test_table4_accuracy_sweep(kind, distance):
    check(kind, distance)


def test_corruption_hits_the_requested_share():
    depth = np.full((100, 100), 5.0)
    broken = corrupt(depth, 0.1, seed=0)
    changed = ~(broken == 5.0)
    assert 0.08 < changed.mean() < 0.12
    values = broken[changed]
    assert np.isnan(values).any() and (values == 0).any() and (values < 0).any() and (values == 1e4).any()
