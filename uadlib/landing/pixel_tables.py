"""Synthetic reproductions of the structure of paper 004 Tables 7 and 8 (pixel-error conversion).

The paper measured these on a real quadcopter; here the detector is replaced by the pinhole forward
model of :mod:`uadlib.landing.pixel_metric` plus Gaussian pixel, range and attitude noise, so the
numbers show what the conversion itself contributes under stated noise levels.
"""

from __future__ import annotations

import numpy as np

from uadlib.landing.pixel_metric import (
    DownwardCamera,
    compensate_range,
    paper_attitude_compensation,
    pixel_to_ground_offset,
    pixel_to_metric_level,
    project_ground_point,
)


def fixed_attitude_table(
    camera: DownwardCamera | None = None,
    height_m: float = 2.54,
    x_offsets_m: np.ndarray | None = None,
    y_offset_m: float = 0.0,
    roll_deg: float = 0.0,
    pitch_deg: float = 0.0,
    pixel_noise_px: float = 0.5,
    range_noise_m: float = 0.005,
    frames: int = 200,
    seed: int = 0,
) -> list[dict]:
    """Table 7: the target is shifted along X (default -0.4..0.4 m in 0.2 m steps) at a fixed attitude.

    Every offset is observed for ``frames`` noisy frames; returns one row per axis with the true
    value(s) and the maximum absolute conversion error over all frames.
    """
    camera = camera or DownwardCamera()
    xs = np.round(np.arange(-0.4, 0.4001, 0.2), 6) if x_offsets_m is None else np.asarray(x_offsets_m, float)
    rng = np.random.default_rng(seed)
    roll, pitch = np.radians(roll_deg), np.radians(pitch_deg)
    truth = np.stack([xs, np.full_like(xs, y_offset_m)], axis=-1)  # (K, 2)
    pixels, visible = project_ground_point(truth, height_m, roll, pitch, camera)
    if not visible.all():
        raise ValueError(f"offsets {truth[~visible].tolist()} fall outside the image at h={height_m} m")
    noisy = pixels[None] + rng.normal(0.0, pixel_noise_px, (frames,) + pixels.shape)
    slant = height_m / (np.cos(roll) * np.cos(pitch))
    heights = compensate_range(slant + rng.normal(0.0, range_noise_m, (frames, 1)), roll, pitch)
    err = np.abs(pixel_to_ground_offset(noisy, heights, roll, pitch, camera) - truth[None])
    return [
        {
            "parameter": "X distance (m)",
            "true_value": f"[{xs.min():.1f}, {xs.max():.1f}]",
            "max_error_m": float(err[..., 0].max()),
        },
        {"parameter": "Y distance (m)", "true_value": f"{y_offset_m:.1f}", "max_error_m": float(err[..., 1].max())},
    ]


def attitude_sweep(
    duration_s: float = 20.0, rate_hz: float = 30.0, max_roll_deg: float = 12.0, max_pitch_deg: float = 12.0
) -> tuple[np.ndarray, np.ndarray]:
    """Roll/pitch (rad) of a hand-tilted hover: two sines of unrelated frequency covering the square."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    roll = np.radians(max_roll_deg) * np.sin(2 * np.pi * 0.23 * t)
    pitch = np.radians(max_pitch_deg) * np.sin(2 * np.pi * 0.37 * t + 1.0)
    return roll, pitch


def _range_row(name: str, truth: float, raw: np.ndarray, comp: np.ndarray, eq14: np.ndarray | None) -> dict:
    raw_err, comp_err = np.abs(raw - truth).max(), np.abs(comp - truth).max()
    row = {
        "parameter": name,
        "without": (float(raw.min()), float(raw.max())),
        "with": (float(comp.min()), float(comp.max())),
        "max_error_without_m": float(raw_err),
        "max_error_with_m": float(comp_err),
        "reduction_pct": float(100.0 * (1.0 - comp_err / raw_err)) if raw_err > 0 else 0.0,
        "true_value": truth,
    }
    if eq14 is not None:
        row["eq14"] = (float(eq14.min()), float(eq14.max()))
        row["max_error_eq14_m"] = float(np.abs(eq14 - truth).max())
    return row


def attitude_compensation_table(
    camera: DownwardCamera | None = None,
    height_m: float = 2.54,
    offset_m: tuple[float, float] = (-0.8, 1.22),
    roll: np.ndarray | None = None,
    pitch: np.ndarray | None = None,
    pixel_noise_px: float = 0.5,
    range_noise_m: float = 0.005,
    attitude_noise_deg: float = 0.2,
    seed: int = 0,
) -> list[dict]:
    """Table 8: height, X and Y measured while the vehicle tilts, without and with compensation.

    "Without" uses the raw range as the height and the level conversion (Eqs. 10-13); "with" uses
    the attitude-compensated height and the exact ray intersection; ``eq14`` is the paper's per-axis
    Eq. 14 on top of the compensated height. Defaults are the paper's true values (2.54, -0.8, 1.22).
    Frames in which the target leaves the image are dropped (their count is in every row).
    """
    camera = camera or DownwardCamera()
    if roll is None or pitch is None:
        roll, pitch = attitude_sweep()
    roll, pitch = np.broadcast_arrays(np.asarray(roll, float), np.asarray(pitch, float))
    rng = np.random.default_rng(seed)
    truth = np.asarray(offset_m, float)
    pixels, visible = project_ground_point(truth, height_m, roll, pitch, camera)
    roll, pitch, pixels = roll[visible], pitch[visible], pixels[visible]
    if roll.size == 0:
        raise ValueError("the target is outside the image for every attitude of the sweep")
    pixels = pixels + rng.normal(0.0, pixel_noise_px, pixels.shape)
    rng_m = height_m / (np.cos(roll) * np.cos(pitch)) + rng.normal(0.0, range_noise_m, roll.shape)
    noise = np.radians(attitude_noise_deg)
    roll_m, pitch_m = roll + rng.normal(0.0, noise, roll.shape), pitch + rng.normal(0.0, noise, roll.shape)
    h_comp = compensate_range(rng_m, roll_m, pitch_m)
    raw = pixel_to_metric_level(pixels, rng_m, camera)
    comp = pixel_to_ground_offset(pixels, h_comp, roll_m, pitch_m, camera)
    eq14 = paper_attitude_compensation(pixel_to_metric_level(pixels, h_comp, camera), h_comp, roll_m, pitch_m)
    rows = [
        _range_row("Measuring height (m)", height_m, rng_m, h_comp, None),
        _range_row("Measuring X distance (m)", truth[0], raw[:, 0], comp[:, 0], eq14[:, 0]),
        _range_row("Measuring Y distance (m)", truth[1], raw[:, 1], comp[:, 1], eq14[:, 1]),
    ]
    for row in rows:
        row["frames"] = int(roll.size)
    return rows
