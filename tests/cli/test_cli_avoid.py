"""uad-avoid on files: stereo pairs in, one JSON command per frame out, overlays and a summary; bad input
gets one line and exit status 2."""

from __future__ import annotations

import json

import cv2
import pytest
import torch

from uadlib import build_model
from uadlib.cli.avoid import main
from uadlib.export import detector_metadata, export_onnx
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.stereo import save_calibration
from uadlib.worlds.obstacles import Pose, StereoRig, pole, render_stereo

RIG = StereoRig().scaled(160, 120)


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """A tiny untrained detector: what it finds does not matter here, only that the pipeline runs it."""
    torch.manual_seed(0)
    net = build_model("yolov8n.yaml", nc=4).eval()
    net.names = ["pole", "tree", "car", "person"]
    path = tmp_path_factory.mktemp("avoid_model") / "det.onnx"
    return export_onnx(net, torch.zeros(1, 3, 96, 128), path, metadata=detector_metadata(net, (96, 128)))


@pytest.fixture(scope="module")
def stereo_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("avoid_frames")
    for i, z in enumerate((6.0, 4.0)):
        frame = render_stereo([pole(0.0, z, radius=0.2)], RIG, Pose(), seed=i)
        for side, image in (("left", frame.left), ("right", frame.right)):
            (root / side).mkdir(exist_ok=True)
            cv2.imwrite(str(root / side / f"{i:06d}.png"), image)
    save_calibration(rig_calibration(RIG), root / "calib.yaml")
    return root


def test_folders_give_one_json_command_per_frame(model, stereo_dir, tmp_path, capsys):
    rc = main(
        [str(stereo_dir / "left"), str(stereo_dir / "right"), "--model", str(model), "--calib",
         str(stereo_dir / "calib.yaml"), "--project", str(tmp_path), "--name", "run", "--threads", "1"]
    )  # fmt: skip
    out = capsys.readouterr().out.splitlines()
    assert rc == 0
    commands = [json.loads(line) for line in out if line.startswith("{")]
    assert [c["frame"] for c in commands] == ["000000", "000001"]
    assert all(c["action"] in ("continue", "slow", "avoid", "hover_rotate") for c in commands)
    run = tmp_path / "run"
    assert len((run / "commands.jsonl").read_text().splitlines()) == 2
    assert sorted(p.name for p in (run / "overlays").iterdir()) == ["000000.jpg", "000001.jpg"]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["frames"] == 2 and sum(summary["actions"].values()) == 2
    assert any("frames/s" in line for line in out)


def test_a_closed_stdout_does_not_take_the_finished_run_with_it(model, stereo_dir, tmp_path, close_stdout):
    close_stdout()
    try:
        main(
            [str(stereo_dir / "left"), str(stereo_dir / "right"), "--model", str(model), "--calib",
             str(stereo_dir / "calib.yaml"), "--project", str(tmp_path), "--name", "run", "--threads", "1",
             "--quiet"]
        )  # fmt: skip
    except BrokenPipeError:
        pass  # the report could not be printed; what matters is what stays on disk
    run = tmp_path / "run"
    assert len((run / "commands.jsonl").read_text().splitlines()) == 2
    assert json.loads((run / "summary.json").read_text())["frames"] == 2


def test_a_video_overlay_can_be_asked_for(model, stereo_dir, tmp_path, capsys):
    left, right = stereo_dir / "left" / "000000.png", stereo_dir / "right" / "000000.png"
    rc = main(
        [str(left), str(right), "--model", str(model), "--calib", str(stereo_dir / "calib.yaml"), "--video",
         "--quiet", "--project", str(tmp_path), "--name", "v"]
    )  # fmt: skip
    assert rc == 0
    assert not any(line.startswith("{") for line in capsys.readouterr().out.splitlines())
    assert any(p.name.startswith("overlay.") for p in (tmp_path / "v").iterdir())


@pytest.mark.parametrize("truth", [True, False])
def test_sim_flies_the_pipeline_in_closed_loop(model, tmp_path, capsys, truth):
    detector = ["--truth"] if truth else ["--model", str(model)]
    rc = main(["--sim", *detector, "--seed", "3", "--max-steps", "3", "--save-frames", "--project", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0
    run = tmp_path / "exp"
    assert len([line for line in out.splitlines() if line.startswith("{")]) == 3
    flight = json.loads((run / "flight.json").read_text())
    assert flight["steps"] == 3 and flight["outcome"] == "stuck" and not flight["collided"]
    assert sum(flight["commands"].values()) == 3
    summary = json.loads((run / "summary.json").read_text())
    assert summary["frames"] == 3 and summary["flight"] == flight
    assert len(list((run / "left").glob("*.png"))) == 3 and (run / "calib.yaml").is_file()
    assert ("ground-truth boxes" in out) == truth and ("detector: det.onnx" in out) == (not truth)
    # the saved pairs replay through the file mode with the same commands
    if truth:
        return
    rc = main([str(run / "left"), str(run / "right"), "--model", str(model), "--calib", str(run / "calib.yaml"),
               "--project", str(tmp_path), "--name", "replay", "--quiet"])  # fmt: skip
    assert rc == 0
    replay = [json.loads(line)["command"] for line in (tmp_path / "replay" / "commands.jsonl").read_text().splitlines()]
    flown = [json.loads(line)["command"] for line in (run / "commands.jsonl").read_text().splitlines()]
    assert [c["action"] for c in replay] == [c["action"] for c in flown]


@pytest.mark.parametrize(
    "case, expect",
    [
        ("no_model", "need --model"),
        ("missing_model", "no such"),
        ("not_onnx", "not"),
        ("missing_calib", "nope.yaml"),
        ("bad_calib", "bad.yaml"),
        ("mixed", "not a mix"),
        ("sim_with_files", "--sim renders its own"),
        ("truth_without_sim", "--truth applies to --sim only"),
        ("steps_without_sim", "--max-steps applies to --sim only"),
        ("no_inputs", "give LEFT and RIGHT"),
        ("bad_kind", "CLASS=KIND"),
        ("calib_of_another_size", "calibration is for 320x240"),
    ],
)
def test_bad_input_gets_one_line_and_status_2(model, stereo_dir, tmp_path, capsys, case, expect):
    left, right = str(stereo_dir / "left"), str(stereo_dir / "right")
    calib = str(stereo_dir / "calib.yaml")
    (tmp_path / "bad.onnx").write_bytes(b"definitely not a protobuf")
    (tmp_path / "bad.yaml").write_text("image_size: [1, 2]\n")
    args = {
        "no_model": [left, right, "--calib", calib],
        "missing_model": [left, right, "--model", str(tmp_path / "nope.onnx"), "--calib", calib],
        "not_onnx": [left, right, "--model", str(tmp_path / "bad.onnx"), "--calib", calib],
        "missing_calib": [left, right, "--model", str(model), "--calib", str(tmp_path / "nope.yaml")],
        "bad_calib": [left, right, "--model", str(model), "--calib", str(tmp_path / "bad.yaml")],
        "mixed": [left, str(stereo_dir / "right" / "000000.png"), "--model", str(model), "--calib", calib],
        "sim_with_files": ["--sim", left, right, "--model", str(model)],
        "truth_without_sim": [left, right, "--truth", "--model", str(model), "--calib", calib],
        "steps_without_sim": [left, right, "--max-steps", "3", "--model", str(model), "--calib", calib],
        "no_inputs": ["--model", str(model)],
        "bad_kind": [left, right, "--model", str(model), "--calib", calib, "--kind", "pole"],
        "calib_of_another_size": [left, right, "--model", str(model), "--calib", str(tmp_path / "big.yaml"), "--quiet"],
    }[case]
    save_calibration(rig_calibration(StereoRig().scaled(320, 240)), tmp_path / "big.yaml")
    with pytest.raises(SystemExit) as exit_info:
        raise SystemExit(main([*args, "--project", str(tmp_path / "runs")]))
    err = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2
    assert len(err.splitlines()) == 1 and expect in err and "Traceback" not in err


def test_the_library_run_is_what_the_command_runs(model, stereo_dir, tmp_path):
    """uadlib.avoid.run: open the input, run it into a folder; the same commands as uad-avoid's."""
    from uadlib.avoid.run import open_stereo_run, run_stereo
    from uadlib.avoid.settings import AvoidSettings, replace_section

    settings = replace_section(
        AvoidSettings(),
        "camera",
        left=str(stereo_dir / "left"),
        right=str(stereo_dir / "right"),
        calib=str(stereo_dir / "calib.yaml"),
    )
    settings = replace_section(settings, "detector", model=str(model), threads=1)
    seen: list[dict] = []
    run = open_stereo_run(settings)
    assert run.total == 2 and not run.live
    summary = run_stereo(run, tmp_path / "lib", on_record=seen.append, max_frames=1)
    assert summary["frames"] == 1 and [r["frame"] for r in seen] == ["000000"]
    assert main(
        [str(stereo_dir / "left"), str(stereo_dir / "right"), "--model", str(model), "--calib",
         str(stereo_dir / "calib.yaml"), "--project", str(tmp_path), "--name", "cli", "--threads", "1", "--quiet"]
    ) == 0  # fmt: skip
    first = json.loads((tmp_path / "cli" / "commands.jsonl").read_text().splitlines()[0])
    assert first["command"] == seen[0]["command"]


def test_the_library_run_names_a_missing_setting():
    from uadlib.avoid.run import open_stereo_run
    from uadlib.avoid.settings import AvoidSettings

    with pytest.raises(ValueError, match="camera.left is not set"):
        open_stereo_run(AvoidSettings())
