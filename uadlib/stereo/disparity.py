"""Semi-global block matching disparity and depth = f·B/d (papers 000 Sec. 3.3.2 and 002).

Paper 000 ranges obstacles with OpenCV's SGBM (Hirschmüller's semi-global matching) on the rectified
pair of a binocular camera but gives no parameter values; the defaults below are the usual OpenCV
choices (smoothness penalties P1 = 8·cn·b², P2 = 32·cn·b² for block size b and cn channels), all
configurable.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from uadlib.stereo.calibration import StereoCalibration

_MODES = {
    "sgbm": cv2.STEREO_SGBM_MODE_SGBM,
    "hh": cv2.STEREO_SGBM_MODE_HH,
    "sgbm_3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    "hh4": cv2.STEREO_SGBM_MODE_HH4,
}


@dataclass(frozen=True)
class SGBMConfig:
    """Parameters of ``cv2.StereoSGBM``, the matcher paper 000 (Sec. 3.3.2) ranges obstacles with.

    Attributes:
        min_disparity: smallest disparity searched (pixels).
        num_disparities: size of the search range, a positive multiple of 16; the largest disparity is
            ``min_disparity + num_disparities - 1`` and it sets the nearest measurable depth f·B/d_max.
        block_size: odd matching window side (3-11 typical).
        p1, p2: penalties for disparity changes of 1 and of more than 1 between neighbours; None picks
            8·cn·b² and 32·cn·b².
        disp12_max_diff: left-right consistency tolerance in pixels (negative disables the check).
        pre_filter_cap: clip of the x-derivative prefilter.
        uniqueness_ratio: percent margin by which the best cost must beat the second best.
        speckle_window_size: largest connected blob treated as noise and removed (0 disables).
        speckle_range: disparity variation allowed inside one blob (OpenCV multiplies it by 16).
        mode: "sgbm" (5 directions), "sgbm_3way", "hh" (8 directions, full) or "hh4".
        min_texture: drop matches whose left block has a mean horizontal gradient |dI/dx| (3x3 Sobel,
            grey levels per pixel) below this, as StereoBM's texture threshold does and SGBM does not: on an
            untextured surface (a clear sky) SGBM's matches are arbitrary, many of them near. 0 keeps
            every match.
        grey: match the grey images instead of the colour channels: the matching cost is computed on one
            channel instead of three (penalties P1, P2 as given, or 8·b², 32·b²), which makes SGBM
            cheaper and its depth slightly different.
    """

    min_disparity: int = 0
    num_disparities: int = 64
    block_size: int = 5
    p1: int | None = None
    p2: int | None = None
    disp12_max_diff: int = 1
    pre_filter_cap: int = 63
    uniqueness_ratio: int = 10
    speckle_window_size: int = 100
    speckle_range: int = 2
    mode: str = "sgbm_3way"
    min_texture: float = 0.0
    grey: bool = False

    def __post_init__(self) -> None:
        if self.num_disparities <= 0 or self.num_disparities % 16:
            raise ValueError(
                f"SGBMConfig.num_disparities must be a positive multiple of 16, got {self.num_disparities}"
            )
        if self.block_size < 1 or self.block_size % 2 == 0:
            raise ValueError(f"SGBMConfig.block_size must be odd and positive, got {self.block_size}")
        if self.mode not in _MODES:
            raise ValueError(f"SGBMConfig.mode must be one of {sorted(_MODES)}, got {self.mode!r}")
        if not (np.isfinite(self.min_texture) and self.min_texture >= 0):
            raise ValueError(f"SGBMConfig.min_texture must be finite and >= 0, got {self.min_texture}")
        p1, p2 = self.penalties(1)
        if not 0 <= p1 < p2:
            raise ValueError(f"SGBMConfig needs 0 <= p1 < p2, got p1={p1}, p2={p2}")

    def penalties(self, channels: int) -> tuple[int, int]:
        b2 = self.block_size**2
        p1 = self.p1 if self.p1 is not None else 8 * channels * b2
        p2 = self.p2 if self.p2 is not None else 32 * channels * b2
        return p1, p2

    def create(self, channels: int = 1) -> cv2.StereoSGBM:
        """Build the OpenCV matcher for images with ``channels`` channels."""
        p1, p2 = self.penalties(channels)
        return cv2.StereoSGBM.create(
            minDisparity=self.min_disparity,
            numDisparities=self.num_disparities,
            blockSize=self.block_size,
            P1=p1,
            P2=p2,
            disp12MaxDiff=self.disp12_max_diff,
            preFilterCap=self.pre_filter_cap,
            uniquenessRatio=self.uniqueness_ratio,
            speckleWindowSize=self.speckle_window_size,
            speckleRange=self.speckle_range,
            mode=_MODES[self.mode],
        )


def compute_disparity(left: np.ndarray, right: np.ndarray, config: SGBMConfig | None = None) -> np.ndarray:
    """Disparity of a rectified pair in pixels, float32 (H, W), NaN where SGBM found no match.

    SGBM returns fixed-point disparities (1/16 px); values below ``min_disparity`` mark pixels that failed
    the uniqueness, left-right or speckle checks, or lie in the unmatched left border. With
    ``config.min_texture`` > 0, matches in textureless blocks are dropped too.
    """
    config = config or SGBMConfig()
    if left.shape != right.shape:
        raise ValueError(f"left {left.shape} and right {right.shape} images must have the same shape")
    if left.dtype != np.uint8:
        raise ValueError(f"SGBM needs uint8 images, got {left.dtype}")
    if config.grey and left.ndim == 3:
        left, right = _grey(left), _grey(right)
    channels = 1 if left.ndim == 2 else left.shape[2]
    raw = config.create(channels).compute(left, right)
    disp = raw.astype(np.float32) / 16.0
    disp[raw < config.min_disparity * 16] = np.nan
    if config.min_texture > 0:
        disp[block_texture(left, config.block_size) < config.min_texture] = np.nan
    return disp


def _grey(image: np.ndarray) -> np.ndarray:
    codes = {3: cv2.COLOR_BGR2GRAY, 4: cv2.COLOR_BGRA2GRAY}
    return cv2.cvtColor(image, codes[image.shape[2]]) if image.shape[2] in codes else image[..., 0]


def block_texture(image: np.ndarray, block_size: int) -> np.ndarray:
    """Mean |horizontal gradient| (3x3 Sobel, grey levels) over each pixel's ``block_size`` window, float32 (H, W).

    A stereo matcher can only place a block along the row by its horizontal variation; where there is
    none the match is a guess.
    """
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    gradient = np.abs(cv2.Sobel(grey.astype(np.float32), cv2.CV_32F, 1, 0, ksize=3)) / 8.0
    return cv2.blur(gradient, (block_size, block_size))


def depth_from_disparity(
    disparity: np.ndarray, focal_px: float, baseline: float, min_disparity: float = 1e-3
) -> np.ndarray:
    """Depth Z = f·B/d along the rectified optical axis (units of ``baseline``), NaN where invalid.

    Disparities at or below ``min_disparity`` (zero means a point at infinity) and NaNs are masked.
    """
    if not (focal_px > 0 and baseline > 0):
        raise ValueError(f"focal_px and baseline must be positive, got {focal_px}, {baseline}")
    d = np.asarray(disparity, np.float32)
    valid = np.isfinite(d) & (d > min_disparity)
    depth = np.full(d.shape, np.nan, np.float32)
    depth[valid] = np.float32(focal_px * baseline) / d[valid]
    return depth


def depth_map(
    left_rect: np.ndarray, right_rect: np.ndarray, calib: StereoCalibration, config: SGBMConfig | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(disparity, depth) of a rectified pair, using the rectified focal length and the rig's baseline."""
    disp = compute_disparity(left_rect, right_rect, config)
    return disp, depth_from_disparity(disp, calib.focal_px, calib.baseline)


def depth_sigma(depth: np.ndarray | float, focal_px: float, baseline: float, disparity_sigma: float) -> np.ndarray:
    """First-order depth uncertainty σ_Z = Z²·σ_d / (f·B): why a short-baseline rig ranges poorly far away."""
    z = np.asarray(depth, np.float64)
    return z**2 * disparity_sigma / (focal_px * baseline)
