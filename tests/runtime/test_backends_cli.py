"""uad-predict --backend / --precision: the engine named on stderr, the same labels, one-line refusals."""

import cv2
import pytest

from uadlib.cli.predict import main
from uadlib.runtime.backends import openvino_installed


def _run(capsys, *argv):
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as e:
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture
def image(tmp_path, make_scene):
    path = tmp_path / "a.jpg"
    cv2.imwrite(str(path), make_scene(200, 300, 0))
    return path


@pytest.mark.skipif(not openvino_installed(), reason="openvino is not installed")
def test_openvino_writes_the_labels_onnxruntime_writes(capsys, image, det_onnx, tmp_path):
    labels = {}
    for backend in ("onnxruntime", "openvino"):
        project = tmp_path / backend
        rc, out, err = _run(capsys, image, "--model", det_onnx, "--backend", backend, "--project", project)
        assert rc == 0, err
        assert f"uad-predict: {backend} fp32: " in err
        labels[backend] = sorted((project / "exp" / "labels" / "a.txt").read_text().splitlines())
    a, b = labels["onnxruntime"], labels["openvino"]
    assert len(a) == len(b) > 0 and [x.split()[0] for x in a] == [x.split()[0] for x in b]


def test_refusals_are_one_line_with_status_2(capsys, image, det_onnx, det_pt, tmp_path):
    cases = [
        # bf16 runs in OpenVINO only: without it, that is what the one line says
        (
            ("--model", det_onnx, "--precision", "bf16"),
            "no passing bf16 accuracy record" if openvino_installed() else "uadlib[openvino]",
        ),
        (("--model", det_onnx, "--precision", "int8"), "uad-export --int8"),
        (("--model", det_pt, "--backend", "openvino"), "apply to an exported model"),
        (("--model", det_onnx, "--backend", "tensorrt"), "--backend"),
    ]
    if not openvino_installed():
        cases.append((("--model", det_onnx, "--backend", "openvino"), "uadlib[openvino]"))
    for argv, needle in cases:
        rc, _, err = _run(capsys, image, *argv, "--project", tmp_path / "runs", "--quiet")
        assert rc == 2 and needle in err and err.count("\n") == 1, err
    assert not (tmp_path / "runs").exists()
