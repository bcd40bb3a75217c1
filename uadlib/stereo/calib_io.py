"""The stereo calibration file: YAML (``.yaml``/``.yml``) or JSON (``.json``), chosen by suffix.

Layout (every matrix a list of rows, every vector a flat list)::

    format: uadlib-stereo-calibration
    version: 1
    image_size: [W, H]
    K1: 3x3   D1: [k1, k2, p1, p2, k3]   K2: 3x3   D2: [...]
    R: 3x3    T: [tx, ty, tz]            (X_right = R X_left + T, metres)
    R1: 3x3   R2: 3x3   P1: 3x4   P2: 3x4   Q: 4x4
    reprojection_error: {left: px, right: px, stereo: px}

Loading validates every key and names the file and the key in its error.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uadlib.core.files import atomic_write
from uadlib.stereo.calibration import StereoCalibration

FORMAT_NAME = "uadlib-stereo-calibration"
FORMAT_VERSION = 1
_MATRICES = {
    "K1": (3, 3),
    "K2": (3, 3),
    "R": (3, 3),
    "R1": (3, 3),
    "R2": (3, 3),
    "P1": (3, 4),
    "P2": (3, 4),
    "Q": (4, 4),
    "T": (3,),
}
_DIST_LENGTHS = (4, 5, 8, 12, 14)  # the distortion vector lengths OpenCV accepts
_ERROR_KEYS = ("left", "right", "stereo")
_KEYS = {"format", "version", "image_size", "D1", "D2", "reprojection_error", *_MATRICES}


class CalibrationFileError(ValueError):
    """A calibration file that cannot be read, naming the file and the offending key."""

    def __init__(self, path: str | os.PathLike, key: str | None, message: str) -> None:
        where = f"{path}" if key is None else f"{path}: key '{key}'"
        super().__init__(f"{where}: {message}")
        self.path = str(path)
        self.key = key


def _suffix_kind(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return "yaml"
    if suffix == ".json":
        return "json"
    raise CalibrationFileError(path, None, f"unknown suffix '{path.suffix}', use .yaml, .yml or .json")


def calibration_to_dict(calib: StereoCalibration) -> dict[str, Any]:
    """The file's content as plain lists and floats."""
    data: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "image_size": [int(calib.image_size[0]), int(calib.image_size[1])],
    }
    for key in ("K1", "D1", "K2", "D2", "R", "T", "R1", "R2", "P1", "P2", "Q"):
        data[key] = np.asarray(getattr(calib, key), np.float64).tolist()
    # An unknown error is written as null, which both JSON and YAML represent portably.
    data["reprojection_error"] = {
        name: (float(v) if np.isfinite(v) else None)
        for name, v in (("left", calib.rms_left), ("right", calib.rms_right), ("stereo", calib.rms_stereo))
    }
    return data


def save_calibration(calib: StereoCalibration, path: str | os.PathLike) -> Path:
    """Write the calibration atomically (temporary file, then rename) so a crash never leaves half a file."""
    path = Path(path)
    kind = _suffix_kind(path)
    data = calibration_to_dict(calib)
    if kind == "json":
        text = json.dumps(data, indent=2)
    else:
        # Flow style for the innermost lists writes one matrix row per line.
        text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return path


def load_calibration(path: str | os.PathLike) -> StereoCalibration:
    """Read and validate a calibration file.

    Raises:
        CalibrationFileError: missing file, unparsable text, a missing, unknown or malformed key
            (wrong shape, non-finite value, a rotation that is not orthonormal, a bad intrinsic matrix).
    """
    path = Path(path)
    kind = _suffix_kind(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CalibrationFileError(path, None, f"cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise CalibrationFileError(path, None, f"not a {kind.upper()} text file (not UTF-8)") from exc
    try:
        data = json.loads(text) if kind == "json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise CalibrationFileError(path, None, f"not valid {kind.upper()}: {exc}") from exc
    return calibration_from_dict(data, path)


def calibration_from_dict(data: Any, path: str | os.PathLike = "<dict>") -> StereoCalibration:
    """Validate a parsed file and build the calibration (``path`` only labels errors)."""
    if not isinstance(data, dict):
        raise CalibrationFileError(path, None, f"top level must be a mapping, got {type(data).__name__}")
    missing = sorted(_KEYS - set(data) - {"reprojection_error"})
    if missing:
        raise CalibrationFileError(path, missing[0], "missing")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise CalibrationFileError(path, unknown[0], f"unknown key (expected one of {sorted(_KEYS)})")
    if data["format"] != FORMAT_NAME:
        raise CalibrationFileError(path, "format", f"expected '{FORMAT_NAME}', got {data['format']!r}")
    if data["version"] != FORMAT_VERSION:
        raise CalibrationFileError(path, "version", f"unsupported version {data['version']!r}")
    size = _image_size(data["image_size"], path)
    arrays = {key: _array(data[key], shape, key, path) for key, shape in _MATRICES.items()}
    for key in ("D1", "D2"):
        arrays[key] = _distortion(data[key], key, path)
    for key in ("K1", "K2"):
        _check_intrinsics(arrays[key], key, path)
    for key in ("R", "R1", "R2"):
        _check_rotation(arrays[key], key, path)
    err = _errors(data.get("reprojection_error", {}), path)
    a = arrays
    return StereoCalibration(
        image_size=size,
        K1=a["K1"],
        D1=a["D1"],
        K2=a["K2"],
        D2=a["D2"],
        R=a["R"],
        T=a["T"],
        R1=a["R1"],
        R2=a["R2"],
        P1=a["P1"],
        P2=a["P2"],
        Q=a["Q"],
        rms_left=err["rms_left"],
        rms_right=err["rms_right"],
        rms_stereo=err["rms_stereo"],
    )


def _image_size(value: Any, path: str | os.PathLike) -> tuple[int, int]:
    ok = isinstance(value, (list, tuple)) and len(value) == 2
    ok = ok and all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value)
    if not ok:
        raise CalibrationFileError(path, "image_size", f"expected [width, height] positive integers, got {value!r}")
    return (value[0], value[1])


def _array(value: Any, shape: tuple[int, ...], key: str, path: str | os.PathLike) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CalibrationFileError(path, key, f"not a numeric array: {exc}") from exc
    if arr.shape != shape:
        raise CalibrationFileError(path, key, f"expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise CalibrationFileError(path, key, "contains non-finite values")
    return arr


def _distortion(value: Any, key: str, path: str | os.PathLike) -> np.ndarray:
    arr = _array(value, np.shape(value), key, path).ravel()
    if arr.size not in _DIST_LENGTHS:
        raise CalibrationFileError(path, key, f"expected {_DIST_LENGTHS} coefficients, got {arr.size}")
    return arr


def _check_intrinsics(K: np.ndarray, key: str, path: str | os.PathLike) -> None:
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise CalibrationFileError(path, key, f"focal lengths must be positive, got fx={K[0, 0]}, fy={K[1, 1]}")
    if not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0:
        raise CalibrationFileError(path, key, "not an intrinsic matrix (expected rows [fx s cx] [0 fy cy] [0 0 1])")


def _check_rotation(R: np.ndarray, key: str, path: str | os.PathLike) -> None:
    err = np.abs(R @ R.T - np.eye(3)).max()
    if err > 1e-6 or np.linalg.det(R) < 0:
        det = np.linalg.det(R)
        raise CalibrationFileError(path, key, f"not a rotation matrix (|R R^T - I| = {err:.2e}, det {det:.3f})")


def _errors(value: Any, path: str | os.PathLike) -> dict[str, float]:
    if not isinstance(value, dict):
        raise CalibrationFileError(path, "reprojection_error", "expected a mapping with left, right, stereo")
    unknown = sorted(set(value) - set(_ERROR_KEYS))
    if unknown:
        raise CalibrationFileError(path, f"reprojection_error.{unknown[0]}", "unknown key")
    out = {}
    for name in _ERROR_KEYS:
        v = value.get(name)
        if v is None:
            out[f"rms_{name}"] = float("nan")
            continue
        if not isinstance(v, (int, float)) or isinstance(v, bool) or v < 0:
            raise CalibrationFileError(path, f"reprojection_error.{name}", f"expected a non-negative number, got {v!r}")
        out[f"rms_{name}"] = float(v)
    return out
