"""uad-avoid --config and uad-track --config: one settings file per run. A bad key or value is one line
naming the file and line (exit 2); --print-config writes the effective settings, which read back to the
same settings; the run folder keeps a copy (config.yaml)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from uadlib import build_model
from uadlib.avoid.settings import AvoidSettings
from uadlib.cli import avoid, track
from uadlib.core.settings import read_settings
from uadlib.export import detector_metadata, export_onnx
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.stereo import save_calibration
from uadlib.track.settings import TrackSettings
from uadlib.worlds.obstacles import Pose, StereoRig, pole, render_stereo

RIG = StereoRig().scaled(128, 96)
COMMANDS = {"avoid": (avoid.main, AvoidSettings), "track": (track.main, TrackSettings)}


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    torch.manual_seed(0)
    net = build_model("yolov8n.yaml", nc=2).eval()
    net.names = ["pole", "drone"]
    path = tmp_path_factory.mktemp("config_model") / "det.onnx"
    return export_onnx(net, torch.zeros(1, 3, 64, 64), path, metadata=detector_metadata(net, (64, 64)))


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    root = tmp_path_factory.mktemp("config_pair")
    frame = render_stereo([pole(0.0, 5.0, radius=0.2)], RIG, Pose(), seed=0)
    cv2.imwrite(str(root / "left.png"), frame.left)
    cv2.imwrite(str(root / "right.png"), frame.right)
    save_calibration(rig_calibration(RIG), root / "calib.yaml")
    return root


def _run(command: str, text: str, tmp_path, capsys, *extra: str) -> tuple[int, str, str, str]:
    path = tmp_path / f"{command}.yaml"
    path.write_text(text)
    rc = COMMANDS[command][0](["--config", str(path), *extra])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err, str(path)


def _one_line_at(err: str, path: str, line: int, *texts: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert f"{path}:{line}:" in lines[0], lines[0]
    for text in texts:
        assert text in lines[0], lines[0]


# (command, YAML, line, key path named, suggestion)
BAD_KEYS = [
    ("avoid", "camera:\n  calb: c.yaml\n", 2, "camera.calb", "'calib'"),
    ("avoid", "detector:\n  conf: 0.3\n  iuo: 0.5\n", 3, "detector.iuo", "'iou'"),
    ("avoid", "planner:\n  slow_distance: 9\n", 2, "planner.slow_distance", "'slow_distance_m'"),
    ("avoid", "planner:\n  kinds:\n    relative_radi: {}\n", 3, "planner.kinds.relative_radi", "'relative_radii'"),
    ("avoid", "sgbm:\n  blocksize: 7\n", 2, "sgbm.blocksize", "'block_size'"),
    ("avoid", "vehicle:\n  limits:\n    cruise_speed: 1\n", 3, "vehicle.limits.cruise_speed", "'cruise_speed_mps'"),
    ("avoid", "vehicles:\n  mavlink: x\n", 1, "vehicles", "'vehicle'"),
    ("track", "tracker:\n  method_name: full\n", 2, "tracker.method_name", "'method'"),
    ("track", "input:\n  vidoe: a.mp4\n", 2, "input.vidoe", "'video'"),
    ("track", "sap:\n  margn: 3\n", 2, "sap.margn", "'margin'"),
    ("track", "sap:\n  particles:\n    pos_nois: 0.1\n", 3, "sap.particles.pos_nois", "'pos_noise'"),
    ("track", "servo:\n  deadband_uu: 0.1\n", 2, "servo.deadband_uu", "'deadband_u'"),
    ("track", "vehicle:\n  frme: body_ned\n", 2, "vehicle.frme", "'frame'"),
]


@pytest.mark.parametrize(("command", "text", "line", "key", "close"), BAD_KEYS, ids=[k for _, _, _, k, _ in BAD_KEYS])
def test_an_unknown_key_is_named_with_its_line_and_a_close_match(tmp_path, capsys, command, text, line, key, close):
    rc, _, err, path = _run(command, text, tmp_path, capsys, "--print-config")
    assert rc == 2
    _one_line_at(err, path, line, key, "unknown key", f"did you mean {close}")


BAD_VALUES = [  # wrong types, then values out of range
    ("avoid", "planner:\n  centre_corridor: maybe\n", 2, "planner.centre_corridor", "true or false"),
    ("avoid", "sgbm:\n  block_size: 5.5\n", 2, "sgbm.block_size", "an integer"),
    ("avoid", "vehicle:\n  limits:\n    cruise_speed_mps: fast\n", 3, "vehicle.limits.cruise_speed_mps", "a number"),
    ("avoid", "camera:\n  calib: [a, b]\n", 2, "camera.calib", "a string"),
    ("avoid", "planner:\n  class_kinds: pole\n", 2, "planner.class_kinds", "a mapping"),
    ("track", "tracker:\n  init_box: [1, 2]\n", 2, "tracker.init_box", "4 values"),
    ("track", "servo:\n  proportional: 1\n", 2, "servo.proportional", "true or false"),
    ("avoid", "planner:\n  mode: robust\n  overlap_threshold: 1.5\n", 3, "planner.overlap_threshold", "[0, 1)"),
    ("avoid", "planner:\n  mode: fast\n", 2, "planner.mode", "must be one of"),
    ("avoid", "sgbm:\n  num_disparities: 20\n", 2, "sgbm.num_disparities", "multiple of 16"),
    ("avoid", "vehicle:\n  limits:\n    max_climb_rate_mps: 0\n", 3, "max_climb_rate_mps", "> 0"),
    ("avoid", "vehicle:\n  heartbeat_hz: 0.5\n", 2, "vehicle.heartbeat_hz", ">= 1"),
    ("avoid", "camera:\n  pair_tolerance_s: -1\n", 2, "camera.pair_tolerance_s", "> 0"),
    ("avoid", "detector:\n  conf: 2\n", 2, "detector.conf", "[0, 1]"),
    ("track", "sap:\n  margin: 0.5\n", 2, "sap.margin", ">= 1"),
    ("track", "servo:\n  dt: 0\n", 2, "servo.dt", "> 0"),
    ("track", "tracker:\n  method: kalman\n", 2, "tracker.method", "must be one of"),
]


@pytest.mark.parametrize(
    ("command", "text", "line", "key", "problem"), BAD_VALUES, ids=[f"{c}-{k}" for c, _, _, k, _ in BAD_VALUES]
)
def test_a_bad_value_is_named_with_its_line(tmp_path, capsys, command, text, line, key, problem):
    rc, _, err, path = _run(command, text, tmp_path, capsys, "--print-config")
    assert rc == 2
    _one_line_at(err, path, line, key, problem)


def test_the_default_sgbm_section_is_the_pipelines_default_on_grey_images():
    from uadlib.avoid.pipeline import default_sgbm
    from uadlib.avoid.settings import SGBMSettings

    calibration = rig_calibration(RIG)
    grey = default_sgbm(calibration, grey=True)
    assert SGBMSettings().config(calibration) == grey
    assert SGBMSettings(grey=False).config(calibration) == default_sgbm(calibration)
    assert SGBMSettings(nearest_m=0.5).config(calibration).num_disparities > default_sgbm(calibration).num_disparities


def test_invalid_yaml_and_a_missing_file_are_one_line(tmp_path, capsys):
    rc, _, err, path = _run("avoid", "planner:\n  mode: [robust\n", tmp_path, capsys)
    assert rc == 2 and "not valid YAML" in err and len(err.strip().splitlines()) == 1
    assert avoid.main(["--config", str(tmp_path / "nope.yaml")]) == 2
    assert "no such settings file" in capsys.readouterr().err


AVOID_FILE = """\
detector:
  conf: 0.4
planner:
  mode: paper
  slow_distance_m: 12
  kinds:
    relative_radii: {pole: [4, 8], tree: [5, 10], person: [4], car: [5]}
    fixed_radii_px: {}
  class_kinds: {obstacle: tree}
sgbm:
  block_size: 7
  num_disparities: 32
vehicle:
  frame: body_offset_ned
  limits: {cruise_speed_mps: 1.5, max_yaw_rate_rad_s: 0.5}
"""

TRACK_FILE = """\
tracker: {method: full, conf: 0.3, init_box: [1, 2, 30, 40]}
sap:
  lost_after: 9
  particles: {n: 50}
servo: {lateral: strafe, max_accel: null}
vehicle: {link_timeout_s: 2}
"""


@pytest.mark.parametrize(("command", "text"), [("avoid", AVOID_FILE), ("track", TRACK_FILE)])
def test_print_config_reads_back_to_the_same_settings(tmp_path, capsys, command, text):
    rc, out, err, path = _run(command, text, tmp_path, capsys, "--print-config")
    assert rc == 0, err
    cls = COMMANDS[command][1]
    given = read_settings(cls, path)
    assert given != cls()  # the file changed something
    printed = tmp_path / "printed.yaml"
    printed.write_text(out)
    assert read_settings(cls, printed) == given
    # and printing the printed file gives the same text
    assert COMMANDS[command][0](["--config", str(printed), "--print-config"]) == 0
    assert capsys.readouterr().out == out


def test_the_command_line_goes_over_the_file(tmp_path, capsys):
    rc, out, _, _ = _run("avoid", AVOID_FILE, tmp_path, capsys, "--print-config", "--mode", "robust", "--conf", "0.6",
                         "--kind", "obstacle=car", "--mavlink", "udpout:127.0.0.1:9")  # fmt: skip
    assert rc == 0
    printed = tmp_path / "p.yaml"
    printed.write_text(out)
    s = read_settings(AvoidSettings, printed)
    assert s.planner.mode == "robust" and s.detector.conf == 0.6 and s.planner.class_kinds["obstacle"] == "car"
    assert s.vehicle.mavlink == "udpout:127.0.0.1:9" and s.planner.slow_distance_m == 12  # the rest from the file
    rc, out, _, _ = _run("track", TRACK_FILE, tmp_path, capsys, "--print-config", "--conf", "0.5", "--margin", "3")
    printed.write_text(out)
    t = read_settings(TrackSettings, printed)
    assert (t.tracker.conf, t.sap.conf, t.sap.margin, t.sap.lost_after) == (0.5, 0.5, 3.0, 9)


def test_the_run_folder_keeps_the_settings(model, pair, tmp_path, capsys):
    config = tmp_path / "avoid.yaml"
    config.write_text(
        f"camera: {{left: {pair / 'left.png'}, right: {pair / 'right.png'}, calib: {pair / 'calib.yaml'}}}\n"
        f"detector: {{model: {model}, threads: 1}}\nplanner: {{mode: paper}}\nsgbm: {{block_size: 7}}\n"
    )
    rc = avoid.main(["--config", str(config), "--quiet", "--no-draw", "--project", str(tmp_path), "--name", "a"])
    assert rc == 0, capsys.readouterr().err
    kept = read_settings(AvoidSettings, tmp_path / "a" / "config.yaml")
    assert kept == read_settings(AvoidSettings, config)
    assert kept.planner.mode == "paper" and kept.sgbm.block_size == 7

    frames = tmp_path / "frames"
    frames.mkdir()
    for i in range(2):
        cv2.imwrite(str(frames / f"{i:03d}.png"), np.full((64, 64, 3), 100 + 20 * i, np.uint8))
    config = tmp_path / "track.yaml"
    config.write_text(
        f"input: {{video: {frames}}}\ntracker: {{model: {model}, method: full}}\nsap: {{lost_after: 2}}\n"
    )
    rc = track.main(["--config", str(config), "--quiet", "--no-draw", "--project", str(tmp_path), "--name", "t"])
    assert rc == 0, capsys.readouterr().err
    kept_track = read_settings(TrackSettings, tmp_path / "t" / "config.yaml")
    assert kept_track == read_settings(TrackSettings, config) and kept_track.sap.lost_after == 2


def test_the_detector_backend_and_precision_are_checked_where_they_are_read(tmp_path):
    from uadlib.avoid.settings import load_avoid_settings
    from uadlib.core.settings import SettingsError

    good = tmp_path / "good.yaml"
    good.write_text("detector:\n  backend: openvino\n  precision: fp32\n")
    d = load_avoid_settings(good).detector
    assert (d.backend, d.precision) == ("openvino", "fp32")
    bad = tmp_path / "bad.yaml"
    bad.write_text("detector:\n  backend: tensorrt\n")
    with pytest.raises(SettingsError, match=r"bad.yaml:2: .*backend.*tensorrt"):
        load_avoid_settings(bad)


def test_uad_track_refuses_action_control_without_the_action_network(tmp_path, capsys):
    from uadlib.cli.track import main as uad_track

    video = tmp_path / "frame.jpg"
    video.write_bytes(b"")
    code = None
    try:
        code = uad_track(["--model", "x.onnx", "--video", str(video), "--control", "actions", "--method", "sap"])
    except SystemExit as e:
        code = e.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--control actions" in err[0] and "--method adnet" in err[0]
