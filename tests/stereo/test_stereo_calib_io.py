"""The calibration file: round trip in YAML and JSON, and validation errors naming file and key."""

import json

import numpy as np
import pytest
import yaml

from uadlib.stereo import CalibrationFileError, load_calibration, rectify, save_calibration
from uadlib.stereo.calib_io import calibration_to_dict


@pytest.fixture()
def calib():
    K = np.array([[700.0, 0, 330.0], [0, 701.0, 245.0], [0, 0, 1]])
    D = np.array([-0.1, 0.02, 0, 0, 0])
    return rectify(
        (640, 480), K, D, K, D, np.eye(3), np.array([-0.12, 0, 0]), rms_left=0.1, rms_right=0.12, rms_stereo=0.15
    )


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".json"])
def test_round_trip(tmp_path, calib, suffix):
    path = save_calibration(calib, tmp_path / f"rig{suffix}")
    back = load_calibration(path)
    assert back.image_size == (640, 480)
    for key in ("K1", "D1", "K2", "D2", "R", "T", "R1", "R2", "P1", "P2", "Q"):
        assert np.array_equal(getattr(back, key), getattr(calib, key)), key
    assert (back.rms_left, back.rms_right, back.rms_stereo) == (0.1, 0.12, 0.15)
    assert np.isclose(back.baseline, 0.12)


def test_unknown_error_written_as_null(tmp_path, calib):
    calib.rms_stereo = float("nan")
    path = save_calibration(calib, tmp_path / "rig.json")
    assert json.loads(path.read_text())["reprojection_error"]["stereo"] is None
    assert np.isnan(load_calibration(path).rms_stereo)


def _write(tmp_path, data, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("mutate", "key", "message"),
    [
        (lambda d: d.pop("Q"), "Q", "missing"),
        (lambda d: d.update(K1=[[1, 0], [0, 1]]), "K1", r"expected shape \(3, 3\)"),
        (lambda d: d.update(T=[0.1, 0.0]), "T", r"expected shape \(3,\)"),
        (lambda d: d.update(R=[[1, 0, 0], [0, 2, 0], [0, 0, 1]]), "R", "not a rotation"),
        (lambda d: d.update(R1=[[1, 0, 0], [0, 1, 0], [0, 0, -1]]), "R1", "not a rotation"),
        (lambda d: d.update(K2=[[-5, 0, 1], [0, 5, 1], [0, 0, 1]]), "K2", "focal lengths must be positive"),
        (lambda d: d.update(D1=[0.1, 0.2, 0.3]), "D1", "coefficients"),
        (lambda d: d.update(P1=[[float("nan")] * 4] * 3), "P1", "non-finite"),
        (lambda d: d.update(image_size=[640]), "image_size", "width, height"),
        (lambda d: d.update(version=7), "version", "unsupported"),
        (lambda d: d.update(format="other"), "format", "expected"),
        (lambda d: d.update(K3=[[1]]), "K3", "unknown key"),
        (lambda d: d["reprojection_error"].update(left=-1.0), "reprojection_error.left", "non-negative"),
        (lambda d: d.update(K1="abc"), "K1", "numeric"),
    ],
)
def test_validation_names_file_and_key(tmp_path, calib, mutate, key, message):
    data = calibration_to_dict(calib)
    mutate(data)
    path = _write(tmp_path, data)
    with pytest.raises(CalibrationFileError, match=message) as info:
        load_calibration(path)
    assert info.value.key == key
    assert str(path) in str(info.value) and f"key '{key}'" in str(info.value)


def test_file_level_errors(tmp_path):
    with pytest.raises(CalibrationFileError, match="unknown suffix"):
        load_calibration(tmp_path / "rig.txt")
    with pytest.raises(CalibrationFileError, match="cannot read"):
        load_calibration(tmp_path / "missing.yaml")
    bad = tmp_path / "broken.json"
    bad.write_text("{not json")
    with pytest.raises(CalibrationFileError, match="not valid JSON"):
        load_calibration(bad)
    lst = tmp_path / "list.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(CalibrationFileError, match="top level must be a mapping"):
        load_calibration(lst)


def test_save_is_atomic(tmp_path, calib):
    path = save_calibration(calib, tmp_path / "sub" / "rig.yaml")
    assert path.exists()
    assert [p.name for p in path.parent.iterdir()] == ["rig.yaml"]
