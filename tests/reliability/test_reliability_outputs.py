"""The output side of the deployment commands: uad-predict, uad-avoid, uad-track and uad-export.

Where a command writes is checked before any work (a file in the way, an immutable folder, a full
disk: one line naming the place, exit status 2, nothing written); uad-export writes its file under a
temporary name and renames it into place only once it verified, so a disk that fills up on the way
leaves the previous file byte for byte and no temporary file; a run that fails leaves no run folder;
values are checked where they are given (``--kind``, ``--init-box``, ``--name``); and the JSON a run
writes is strict (no bare ``NaN``).

The commands run in-process (``main([...])``) on tiny inputs: a 64 px detector of width 1/16, 64-96 px
frames.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml

from uadlib.cli import avoid, export, predict, track
from uadlib.export import detector_metadata, export_onnx
from uadlib.models import DetectionModel
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.stereo import save_calibration
from uadlib.worlds.obstacles import Pose, StereoRig, pole, render_stereo

from .conftest import exit_status, tiny_model_config
from .faults import file_in_way, fill, full_disk, immutable_dir, temp_files, tmpfs

RIG = StereoRig().scaled(96, 72)
PROGS = {predict.main: "uad-predict", avoid.main: "uad-avoid", track.main: "uad-track", export.main: "uad-export"}


def _tiny(nc: int, names: list[str]) -> tuple[dict, DetectionModel]:
    cfg = tiny_model_config("yolov8n.yaml")
    cfg["nc"] = nc
    torch.manual_seed(0)
    model = DetectionModel(cfg).eval()
    model.names = names
    return cfg, model


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    """A detector of one class and one of four (pole, tree, car, person), its config, images, stereo pairs
    and their calibration (and one for another image size)."""
    root = tmp_path_factory.mktemp("outputs")
    cfg, one = _tiny(1, ["drone"])
    (root / "tiny.yaml").write_text(yaml.safe_dump(cfg))
    example = torch.zeros(1, 3, 64, 64)
    export_onnx(one, example, root / "det1.onnx", metadata=detector_metadata(one, 64))
    _, four = _tiny(4, ["pole", "tree", "car", "person"])
    export_onnx(four, example, root / "det4.onnx", metadata=detector_metadata(four, 64))
    (root / "images").mkdir()
    for i in range(3):
        img = np.full((72, 96, 3), 120, np.uint8)
        img[20 + i : 32 + i, 30 + 2 * i : 46 + 2 * i] = (40, 40, 200)
        cv2.imwrite(str(root / "images" / f"{i:06d}.png"), img)
    for i, z in enumerate((6.0, 4.0)):
        frame = render_stereo([pole(0.0, z, radius=0.2)], RIG, Pose(), seed=i)
        for side, image in (("left", frame.left), ("right", frame.right)):
            (root / side).mkdir(exist_ok=True)
            cv2.imwrite(str(root / side / f"{i:06d}.png"), image)
    save_calibration(rig_calibration(RIG), root / "calib.yaml")
    save_calibration(rig_calibration(StereoRig().scaled(160, 120)), root / "calib-160.yaml")
    (root / "broken").mkdir()
    for i in range(2):
        (root / "broken" / f"{i}.png").write_bytes(b"not an image")
    return {k: root / k for k in ("tiny.yaml", "det1.onnx", "det4.onnx", "images", "left", "right", "broken")} | {
        "calib": root / "calib.yaml",
        "calib-160": root / "calib-160.yaml",
    }


def _argv(main: Callable, inputs: dict[str, Path], place: Path) -> list[str]:
    """The command's ordinary run with its output at ``place`` (its --project, or for uad-export the
    folder of --out)."""
    if main is export.main:
        return [str(inputs["tiny.yaml"]), "--imgsz", "64", "--out", str(place / "x.onnx"), "--threads", "1"]
    run = ["--project", str(place), "--name", "run", "--quiet"]
    if main is predict.main:
        return [str(inputs["images"]), "--model", str(inputs["det1.onnx"]), *run]
    if main is track.main:
        return ["--model", str(inputs["det1.onnx"]), "--video", str(inputs["images"]), *run]
    return [str(inputs["left"]), str(inputs["right"]), "--model", str(inputs["det4.onnx"]), "--calib",
            str(inputs["calib"]), "--threads", "1", *run]  # fmt: skip


def _one_line(capsys, main: Callable, *words: str) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{PROGS[main]}:") and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


COMMANDS = pytest.mark.parametrize("main", list(PROGS), ids=list(PROGS.values()))


# ---------------------------------------------------------------- the place is checked before any work
@COMMANDS
def test_a_file_in_the_way_is_one_line_exit_2(inputs, tmp_path, capsys, main):
    place = file_in_way(tmp_path)
    assert exit_status(main, _argv(main, inputs, place)) == 2
    _one_line(capsys, main, "error:", str(place), "is a file")
    assert place.read_text() == "x"


@COMMANDS
def test_an_immutable_folder_is_one_line_exit_2_and_stays_empty(inputs, tmp_path, capsys, main):
    with immutable_dir(tmp_path / "ro") as place:
        assert exit_status(main, _argv(main, inputs, place)) == 2
        assert list(place.iterdir()) == []
    _one_line(capsys, main, "error:", str(place), "cannot create files")


@COMMANDS
def test_a_full_disk_is_one_line_exit_2_before_any_work(inputs, tmp_path, capsys, main):
    with full_disk(tmp_path / "full") as place:
        assert exit_status(main, _argv(main, inputs, place)) == 2
        assert [p.name for p in place.iterdir()] == [".filler"]
    _one_line(capsys, main, "error:", str(place), "disk is full")


def test_a_disk_that_fills_during_a_prediction_run_is_one_line_exit_2(inputs, tmp_path, capsys):
    """The check passes (1.1 MiB free); the drawn noise images (0.9 MB each as PNG) fill the disk on the way.
    The failed write is named, no temporary file stays, and the run's folder goes."""
    (tmp_path / "noise").mkdir()
    for i in range(3):
        image = np.random.default_rng(i).integers(0, 255, (480, 640, 3), dtype=np.uint8)
        cv2.imwrite(str(tmp_path / "noise" / f"{i}.png"), image)
    with tmpfs(tmp_path / "small", size_kib=1536) as place:
        fill(place, leave_kib=1100)
        argv = [str(tmp_path / "noise"), "--model", str(inputs["det1.onnx"]), "--project", str(place), "--quiet"]
        assert exit_status(predict.main, argv) == 2
        assert temp_files(place) == [] and [p.name for p in place.iterdir()] == [".filler"]
    line = _one_line(capsys, predict.main, "error:", str(place / "exp"), "No space left on device")
    assert line.endswith(".png: No space left on device")


def test_export_to_a_folder_named_as_the_file_is_refused(inputs, tmp_path, capsys):
    (tmp_path / "x.onnx").mkdir()
    assert exit_status(export.main, _argv(export.main, inputs, tmp_path)) == 2
    _one_line(capsys, export.main, "x.onnx", "is a folder")
    assert list((tmp_path / "x.onnx").iterdir()) == []


@pytest.mark.slow  # exports a 3 MB model (a few seconds)
def test_a_disk_that_fills_during_the_export_keeps_the_previous_file(inputs, tmp_path, capsys):
    """A 3 MiB disk holding the previous 1.4 MB file: the 1.6 MiB free pass the check, the new 3.6 MB file
    does not fit. The previous file stays byte for byte and no temporary file is left."""
    cfg = tiny_model_config("yolov8n.yaml")
    cfg["scales"] = {"t": [0.33, 0.125, 1024]}
    cfg["nc"] = 1
    (tmp_path / "mid.yaml").write_text(yaml.safe_dump(cfg))
    with tmpfs(tmp_path / "small", size_kib=3072) as place:
        previous = inputs["det1.onnx"].read_bytes()  # a good file from an earlier export
        (place / "x.onnx").write_bytes(previous)
        argv = [str(tmp_path / "mid.yaml"), "--imgsz", "64", "--out", str(place / "x.onnx"), "--threads", "1"]
        assert exit_status(export.main, argv) == 2
        assert (place / "x.onnx").read_bytes() == previous
        assert temp_files(place) == []
        assert [p.name for p in place.iterdir()] == ["x.onnx"]
    _one_line(capsys, export.main, "error:", str(place / "x.onnx"), "No space left on device")


@pytest.mark.parametrize("failure", ["verification", "interrupt"])
def test_an_export_that_fails_after_writing_keeps_the_previous_file(inputs, tmp_path, capsys, monkeypatch, failure):
    """The file is written, then its verification fails (or Ctrl-C comes): the temporary file goes, the
    previous file stays byte for byte."""
    from uadlib.export import detector
    from uadlib.export.verify import VerificationError

    def fail(path, *args, **kwargs):
        assert Path(path).is_file() and Path(path).name.startswith(".x.onnx.")  # written under a temporary name
        if failure == "interrupt":
            raise KeyboardInterrupt
        raise VerificationError(f"{path}: ONNX output differs from PyTorch by 1 (> 0.0001)")

    monkeypatch.setattr(detector, "compare", fail)
    (tmp_path / "x.onnx").write_bytes(b"the previous file")
    rc = exit_status(export.main, _argv(export.main, inputs, tmp_path))
    assert (tmp_path / "x.onnx").read_bytes() == b"the previous file"
    assert temp_files(tmp_path) == [] and [p.name for p in tmp_path.iterdir()] == ["x.onnx"]
    if failure == "interrupt":
        assert rc == 130
        _one_line(capsys, export.main, "interrupted")
    else:
        assert rc == 1
        _one_line(capsys, export.main, "verification failed", f"{tmp_path / 'x.onnx'}: ONNX output differs")


def test_an_export_replaces_the_previous_file_only_when_it_is_complete(inputs, tmp_path, capsys):
    out = tmp_path / "x.onnx"
    out.write_bytes(b"the previous file")
    assert exit_status(export.main, _argv(export.main, inputs, tmp_path)) == 0
    from uadlib.export import read_metadata

    assert read_metadata(out)["imgsz"] == [64, 64] and "verification" in read_metadata(out)
    assert temp_files(tmp_path) == []
    assert "saved to" in capsys.readouterr().out


# ---------------------------------------------------------------- a run that fails leaves no run folder
def _no_run_folder(project: Path) -> None:
    assert not (project / "run").exists()
    assert not project.exists() or [p.name for p in project.iterdir()] == []


def test_avoid_with_a_calibration_for_another_size_leaves_no_run_folder(inputs, tmp_path, capsys):
    argv = _argv(avoid.main, inputs, tmp_path / "runs")
    argv[argv.index(str(inputs["calib"]))] = str(inputs["calib-160"])
    assert exit_status(avoid.main, argv) == 2
    _one_line(capsys, avoid.main, "calibration is for 160x120")
    _no_run_folder(tmp_path / "runs")


def test_avoid_with_an_unknown_kind_is_a_command_line_error(inputs, tmp_path, capsys):
    argv = [*_argv(avoid.main, inputs, tmp_path / "runs"), "--kind", "tree=rock"]
    assert exit_status(avoid.main, argv) == 2
    _one_line(capsys, avoid.main, "argument --kind", "'rock' is not an obstacle kind", "pole")
    assert not (tmp_path / "runs").exists()


def test_avoid_with_a_kind_for_a_class_the_model_lacks_names_its_classes(inputs, tmp_path, capsys):
    argv = [*_argv(avoid.main, inputs, tmp_path / "runs"), "--kind", "giraffe=tree"]
    assert exit_status(avoid.main, argv) == 2
    _one_line(capsys, avoid.main, "--kind giraffe=tree", "no class 'giraffe'", "pole, tree, car, person")
    _no_run_folder(tmp_path / "runs")


def test_avoid_kind_for_a_class_of_the_model_runs(inputs, tmp_path, capsys):
    argv = [*_argv(avoid.main, inputs, tmp_path / "runs"), "--kind", "Car=tree"]
    assert exit_status(avoid.main, argv) == 0
    assert len((tmp_path / "runs" / "run" / "commands.jsonl").read_text().splitlines()) == 2


@pytest.mark.parametrize("main", [predict.main, track.main], ids=["uad-predict", "uad-track"])
def test_a_run_with_no_usable_frame_leaves_no_run_folder(inputs, tmp_path, capsys, main):
    argv = _argv(main, inputs, tmp_path / "runs")
    argv[argv.index(str(inputs["images"]))] = str(inputs["broken"])
    assert exit_status(main, argv) == 2
    assert "could" in capsys.readouterr().err
    _no_run_folder(tmp_path / "runs")


@pytest.mark.parametrize("box", ["200,200,260,260", "-50,-50,-10,-10", "96,10,120,30"])
def test_track_init_box_outside_the_first_frame_is_one_line(inputs, tmp_path, capsys, box):
    argv = [*_argv(track.main, inputs, tmp_path / "runs"), f"--init-box={box}"]  # = : a box may start with -
    assert exit_status(track.main, argv) == 2
    _one_line(capsys, track.main, f"--init-box {box}", "outside the first frame (96x72 px)")
    _no_run_folder(tmp_path / "runs")


def test_track_init_box_partly_inside_the_frame_runs(inputs, tmp_path, capsys):
    argv = [*_argv(track.main, inputs, tmp_path / "runs"), "--init-box", "80,10,120,40"]
    assert exit_status(track.main, argv) == 0


@pytest.mark.parametrize("main", [predict.main, avoid.main, track.main], ids=["uad-predict", "uad-avoid", "uad-track"])
@pytest.mark.parametrize("name", ["../../x", "a/b", ".."])
def test_a_run_name_that_is_not_one_folder_is_refused(inputs, tmp_path, capsys, main, name):
    argv = _argv(main, inputs, tmp_path / "p" / "q")
    argv[argv.index("run")] = name
    assert exit_status(main, argv) == 2
    _one_line(capsys, main, "error:", repr(name), "plain folder name")
    assert not (tmp_path / "p").exists() and not (tmp_path / "x").exists()


# ---------------------------------------------------------------- strict JSON
def _strict(path: Path):
    def refuse(constant: str):
        raise AssertionError(f"{path.name} holds a bare {constant}")

    return json.loads(path.read_text(), parse_constant=refuse)


@pytest.mark.slow  # a simulated course is built and rendered (about 4 s)
def test_the_simulated_flight_writes_strict_json(tmp_path, capsys):
    argv = ["--sim", "--truth", "--max-steps", "2", "--no-draw", "--quiet", "--project", str(tmp_path), "--name", "f"]
    assert exit_status(avoid.main, argv) == 0
    flight = _strict(tmp_path / "f" / "flight.json")
    summary = _strict(tmp_path / "f" / "summary.json")
    assert flight["steps"] == 2 and summary["flight"] == flight
    assert flight["goal_offset_m"] is None  # a flight that stopped short has no goal offset: null, not NaN


@pytest.mark.parametrize("main", [avoid.main, track.main], ids=["uad-avoid", "uad-track"])
def test_a_run_summary_is_strict_json(inputs, tmp_path, capsys, main):
    assert exit_status(main, _argv(main, inputs, tmp_path)) == 0
    summary = _strict(tmp_path / "run" / "summary.json")
    assert summary["frames"] == (2 if main is avoid.main else 3)


def test_predictions_json_is_strict_and_written_whole(inputs, tmp_path, capsys):
    argv = [*_argv(predict.main, inputs, tmp_path), "--save-json"]
    assert exit_status(predict.main, argv) == 0
    records = _strict(tmp_path / "run" / "predictions.json")
    assert len(records) == 3 and temp_files(tmp_path) == []
