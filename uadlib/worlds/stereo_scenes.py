"""Stereo scenes for the stereo package: synthetic images with known geometry, chessboard views
through a distorting lens and rectified stereo pairs of fronto-parallel textured planes.

They give calibration and stereo ranging an exact ground truth: the chessboard views are rendered by
tracing every pixel's ray (through the inverse of OpenCV's radial-tangential distortion model) to the
board plane and sampling a high-resolution board texture there, so the true intrinsics, distortion and
extrinsics are known; the plane scenes are ray-cast per camera, so the disparity of a plane at depth Z
is exactly f·B/Z.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np


class ChessboardSpec(Protocol):
    """The board a view shows: what these scenes read of a :class:`uadlib.stereo.ChessboardSpec`
    (a protocol, so that the worlds need not import the stereo package they give ground truth to)."""

    @property
    def cols(self) -> int: ...

    @property
    def rows(self) -> int: ...

    @property
    def square_size(self) -> float: ...

    def object_points(self) -> np.ndarray: ...


@dataclass(frozen=True)
class BoardTexture:
    """A rendered chessboard: ``image`` (uint8) and the map from board metres to texture pixels.

    A board point (X, Y) lies at texture pixel ``(X * px_per_m + origin_px[0], Y * px_per_m + origin_px[1])``.
    """

    image: np.ndarray
    px_per_m: float
    origin_px: tuple[float, float]


def chessboard_texture(spec: ChessboardSpec, px_per_square: int = 64, margin_squares: float = 1.0) -> BoardTexture:
    """Draw the board (squares plus a white quiet zone, which the corner detector needs) as a texture."""
    n_sq_x, n_sq_y = spec.cols + 1, spec.rows + 1
    margin = int(round(margin_squares * px_per_square))
    h = n_sq_y * px_per_square + 2 * margin
    w = n_sq_x * px_per_square + 2 * margin
    ys, xs = np.mgrid[0:h, 0:w]
    sq_x = (xs - margin) // px_per_square
    sq_y = (ys - margin) // px_per_square
    inside = (sq_x >= 0) & (sq_x < n_sq_x) & (sq_y >= 0) & (sq_y < n_sq_y)
    black = inside & ((sq_x + sq_y) % 2 == 0)
    image = np.where(black, 20, 235).astype(np.uint8)
    px_per_m = px_per_square / spec.square_size
    # The first inner corner is one square in from the board's outer edge.
    origin = float(margin + px_per_square) - 0.5
    return BoardTexture(image=image, px_per_m=px_per_m, origin_px=(origin, origin))


def _pixel_grid(image_size: tuple[int, int], supersample: int) -> np.ndarray:
    """Sample positions (H*s, W*s, 2) in output-pixel coordinates (pixel centres at integers)."""
    w, h = image_size
    s = supersample
    u = (np.arange(w * s, dtype=np.float64) + 0.5) / s - 0.5
    v = (np.arange(h * s, dtype=np.float64) + 0.5) / s - 0.5
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu, vv], axis=-1)


def undistort_normalized(points_px: np.ndarray, K: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Ideal normalized coordinates (x, y) of distorted pixels, iterated to convergence.

    The default ``cv2.undistortPoints`` runs a fixed five iterations; rendering ground truth needs the
    inverse to well below a hundredth of a pixel, so the criteria ask for convergence.
    """
    pts = np.ascontiguousarray(points_px.reshape(-1, 1, 2), dtype=np.float64)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-10)
    out = cv2.undistortPoints(pts, K, D, criteria=criteria)
    return out.reshape(points_px.shape)


def camera_rays(K: np.ndarray, D: np.ndarray, image_size: tuple[int, int], supersample: int = 2) -> np.ndarray:
    """Ideal ray directions (H*s, W*s, 3) = (x, y, 1) of every sub-pixel sample of a distorting camera.

    Computing them once per camera and reusing them for every view keeps rendering cheap.
    """
    xy = undistort_normalized(_pixel_grid(image_size, supersample), K, D)
    return np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)


def render_board_view(
    texture: BoardTexture,
    rays: np.ndarray,
    rvec: np.ndarray,
    tvec: np.ndarray,
    image_size: tuple[int, int],
    background: int = 110,
) -> np.ndarray:
    """Render the board seen along ``rays`` (from :func:`camera_rays`) with board-to-camera pose
    (rvec, tvec).

    Each sample's ray is intersected with the board plane by the inverse of the homography
    ``[r1 r2 t]`` that maps board (X, Y, 1) to ideal normalized image coordinates; the samples of
    each pixel are averaged (area resize) to anti-alias the square edges.

    Returns:
        uint8 (H, W) image with ``image_size = (W, H)``.
    """
    R, _ = cv2.Rodrigues(np.asarray(rvec, np.float64).reshape(3, 1))
    H = np.column_stack([R[:, 0], R[:, 1], np.asarray(tvec, np.float64).ravel()])
    board = rays @ np.linalg.inv(H).T
    w = board[..., 2]
    # Rays that meet the plane behind the camera (w <= 0) see nothing.
    behind = w <= 0
    w = np.where(behind, 1.0, w)
    map_x = (board[..., 0] / w * texture.px_per_m + texture.origin_px[0]).astype(np.float32)
    map_y = (board[..., 1] / w * texture.px_per_m + texture.origin_px[1]).astype(np.float32)
    map_x[behind] = -1e6
    sampled = cv2.remap(
        texture.image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=background
    )
    if sampled.shape[1] == image_size[0]:
        return sampled
    return cv2.resize(sampled, image_size, interpolation=cv2.INTER_AREA)


def look_at_board_poses(
    spec: ChessboardSpec,
    n_views: int,
    rng: np.random.Generator,
    distance: tuple[float, float] = (0.55, 0.9),
    max_tilt_deg: float = 35.0,
    max_offset: float = 0.15,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random board poses in front of a camera: (rvec, tvec) of the board in the camera frame.

    The board centre sits at the given distance near the optical axis (offset up to ``max_offset`` m
    sideways), tilted about its x and y axes by up to ``max_tilt_deg`` so the views are not parallel
    (Zhang's method needs at least two non-parallel planes to fix the focal length).
    """
    centre = np.array([spec.cols - 1, spec.rows - 1, 0.0]) * spec.square_size / 2
    poses = []
    for _ in range(n_views):
        tilt = np.deg2rad(rng.uniform(-max_tilt_deg, max_tilt_deg, size=2))
        roll = np.deg2rad(rng.uniform(-10, 10))
        R, _ = cv2.Rodrigues(np.array([tilt[0], tilt[1], roll]))
        target = np.array([*rng.uniform(-max_offset, max_offset, 2), rng.uniform(*distance)])
        tvec = target - R @ centre
        rvec, _ = cv2.Rodrigues(R)
        poses.append((rvec.ravel(), tvec))
    return poses


def project_board(spec: ChessboardSpec, K: np.ndarray, D: np.ndarray, rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    """True pixel positions (N, 2) of the inner corners, through the same lens model."""
    pts, _ = cv2.projectPoints(spec.object_points().astype(np.float64), rvec, tvec, K, D)
    return pts.reshape(-1, 2)


def random_texture(shape: tuple[int, int], rng: np.random.Generator, blur: float = 1.2) -> np.ndarray:
    """Band-limited random texture (uint8) that block matching can lock onto: sums of blurred noise at
    several scales, contrast-stretched."""
    h, w = shape
    acc: np.ndarray = np.zeros((h, w), np.float32)
    for scale, weight in ((1, 1.0), (4, 0.7), (16, 0.5)):
        small = rng.standard_normal((max(h // scale, 2), max(w // scale, 2))).astype(np.float32)
        acc += weight * cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    acc = cv2.GaussianBlur(acc, (0, 0), blur)
    acc = (acc - acc.mean()) / (acc.std() + 1e-9)
    return np.clip(128 + 45 * acc, 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class FrontoParallelBox:
    """A rectangle facing the cameras at depth ``z`` spanning ``x_range``, ``y_range`` (metres, left
    camera frame)."""

    z: float
    x_range: tuple[float, float]
    y_range: tuple[float, float]


def render_rectified_pair(
    focal_px: float,
    principal: tuple[float, float],
    baseline: float,
    image_size: tuple[int, int],
    background_z: float,
    boxes: tuple[FrontoParallelBox, ...] = (),
    texture_px_per_m: float | None = None,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray-cast an ideal rectified pair (right camera ``baseline`` m along +x) of a textured background
    plane at ``background_z`` with fronto-parallel boxes in front of it.

    Every surface carries its own texture fixed to world (X, Y), so the right view is the left view
    shifted by the analytic disparity f·B/Z, occlusions included.

    Returns:
        (left, right, true_depth_left) with uint8 images and the float64 depth seen by each left pixel.
    """
    w, h = image_size
    cx, cy = principal
    rng = np.random.default_rng(seed)
    surfaces = [FrontoParallelBox(background_z, (-1e9, 1e9), (-1e9, 1e9)), *boxes]
    tex_size = (int(h * 3), int(w * 3))
    textures = [random_texture(tex_size, rng) for _ in surfaces]
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    views = []
    depth_left = None
    for cam_x in (0.0, baseline):
        depth = np.full((h, w), np.inf)
        image = np.zeros((h, w), np.float32)
        for surface, tex in zip(surfaces, textures):
            # About one texel per image pixel on every surface: fine detail for matching, no aliasing.
            px_per_m = texture_px_per_m or focal_px / surface.z
            X = cam_x + (u - cx) * surface.z / focal_px
            Y = (v - cy) * surface.z / focal_px
            hit = (
                (X >= surface.x_range[0])
                & (X <= surface.x_range[1])
                & (Y >= surface.y_range[0])
                & (Y <= surface.y_range[1])
                & (surface.z < depth)
            )
            mx = (X * px_per_m + tex.shape[1] / 2).astype(np.float32)
            my = (Y * px_per_m + tex.shape[0] / 2).astype(np.float32)
            sample = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
            image[hit] = sample[hit]
            depth[hit] = surface.z
        views.append(np.clip(image, 0, 255).astype(np.uint8))
        if depth_left is None:
            depth_left = depth
    assert depth_left is not None  # set by the first (left) camera
    return views[0], views[1], depth_left
