"""measure_precisions: a tiny trained checkpoint's fp32, bf16 and int8 exports evaluated on its validation split
(slow: about a minute on a busy 2-core machine), the records written into the files, and the Detector running a
reduced precision only on a passing record; the default run checks the records with the evaluation stubbed."""

import contextlib
import io
import warnings
from pathlib import Path

import pytest
import torch

from uadlib.data.synth import make_uad_dataset
from uadlib.engine import train
from uadlib.engine.evaluate import val
from uadlib.export import export_detector, read_metadata
from uadlib.export.precision import PRECISION_KEY, measure_precisions, summary, write_metadata
from uadlib.models.zoo import resolve_config
from uadlib.runtime import Detector, RuntimeInputError
from uadlib.runtime.backends import openvino_installed
from uadlib.runtime.backends.cpu import cpu_info


def _tiny_config() -> dict:
    cfg, _ = resolve_config("yolov8.yaml")
    cfg["scales"] = {"t": [0.33, 0.0625, 1024]}
    cfg["scale"] = "t"
    return cfg


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """(data YAML, fp32 ONNX, int8 ONNX) of a two-epoch tiny yolov8 on 8 + 4 synthetic 64-px scenes, one class."""
    root = tmp_path_factory.mktemp("precision")
    data = make_uad_dataset(root / "uad", n_train=8, n_val=4, imgsz=64, seed=0, merge_classes=True)
    torch.manual_seed(0)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a tiny model trains fastest on one thread
    cfg = {"model": _tiny_config(), "data": str(data), "imgsz": 64, "epochs": 2, "batch": 4, "nbs": 4}
    cfg.update(workers=0, project=str(root / "runs"), progress=False, verbose=False, plots=False, val=False)
    best = train({**cfg, "close_mosaic": 0}) / "weights" / "last.pt"
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fp32 = export_detector(best, root / "m.onnx", imgsz=64)
        int8 = export_detector(best, root / "m-int8.onnx", imgsz=64, int8=True, calib=data, calib_images=4)
    torch.set_num_threads(threads)
    return Path(data), fp32, int8


@pytest.fixture(scope="module")
def measured(trained):
    data, fp32, int8 = trained
    return measure_precisions(fp32, data, workers=0)


@pytest.mark.slow
def test_records_carry_each_precisions_map50_against_fp32_on_the_split(trained, measured):
    data, fp32, int8 = trained
    names = [r["precision"] for r in measured]
    assert names == (["fp32", "bf16", "int8"] if openvino_installed() else ["fp32", "int8"])
    reference = val(str(fp32), data, imgsz=64, workers=0, project=None, plots=False).map50
    by = {r["precision"]: r for r in measured}
    assert by["fp32"]["map50"] == reference and by["fp32"]["backend"] == "onnxruntime"
    assert by["int8"]["map50"] == val(str(int8), data, imgsz=64, workers=0, project=None, plots=False).map50
    for r in measured:
        assert r["fp32_map50"] == reference and (r["split"], r["images"], r["data"]) == ("val", 4, data.name)
        assert r["cpu"] == cpu_info().describe()
        assert r["drop_points"] == pytest.approx((reference - r["map50"]) * 100, abs=1e-3)
    assert (by["int8"]["backend"], by["int8"]["compute"], by["int8"]["file"]) == ("onnxruntime", "int8", int8.name)
    if "bf16" in by and not cpu_info().native_bf16:  # OpenVINO computed fp32: the record cannot vouch for bf16
        assert by["bf16"]["compute"] == "fp32" and by["bf16"]["passed"] is False
    assert len(summary(measured)) == len(measured)


@pytest.mark.slow
def test_the_records_are_in_both_files_and_gate_the_detector(trained, measured):
    _, fp32, int8 = trained
    assert read_metadata(fp32)[PRECISION_KEY] == measured == read_metadata(int8)[PRECISION_KEY]
    record = next(r for r in measured if r["precision"] == "int8")
    if record["passed"]:
        assert Detector(int8, precision="int8").precision == "int8"
    else:
        with pytest.raises(RuntimeInputError, match="no passing int8 accuracy record"):
            Detector(int8, precision="int8")
    assert Detector(int8).precision == "int8"  # as exported, loading as before; describe() says if unvouched
    assert Detector(fp32).precision == "fp32"


@pytest.mark.slow
def test_a_passing_record_written_to_the_file_lets_int8_run(trained, tmp_path):
    _, _, int8 = trained
    copy = tmp_path / "vouched-int8.onnx"
    copy.write_bytes(int8.read_bytes())
    good = {"precision": "int8", "backend": "onnxruntime", "compute": "int8", "map50": 0.50, "fp32_map50": 0.502}
    write_metadata(copy, {PRECISION_KEY: [good]})
    det = Detector(copy, precision="int8")
    assert (det.backend, det.precision) == ("onnxruntime", "int8") and "mAP50 0.500 vs fp32 0.502" in det.describe()
    write_metadata(copy, {PRECISION_KEY: [{**good, "map50": 0.49}]})  # 1.2 points below fp32
    with pytest.raises(RuntimeInputError, match="no passing int8"):
        Detector(copy, precision="int8")


def test_measure_precisions_takes_the_fp32_file_and_known_precisions(exported):
    with pytest.raises(ValueError, match="takes the fp32 export, not a fp16 file"):
        measure_precisions(exported("detect", "fp16").path, "unused.yaml", precisions=())
    with pytest.raises(ValueError, match="precisions must be among"):
        measure_precisions(exported("detect").path, "unused.yaml", precisions=("fp16",))


def test_records_are_written_and_gate_bf16_with_the_evaluation_stubbed(exported, tmp_path, monkeypatch):
    """The records' arithmetic and the gate, on the session's yolov8n export: OpenVINO's mAP50 0.3 points under
    onnxruntime's vouches for bf16 only where the engine computed bf16 (a CPU with native bf16)."""
    import uadlib.export.precision as precision

    path = tmp_path / "m.onnx"
    path.write_bytes(exported("detect").path.read_bytes())
    scores = {"onnxruntime": 0.600, "openvino": 0.597}
    monkeypatch.setattr(precision, "evaluate_map50", lambda det, *a: (scores[det.backend], 4, "data.yaml"))
    records = measure_precisions(path, "data.yaml", precisions=("bf16",) if openvino_installed() else ())
    assert read_metadata(path)[PRECISION_KEY] == records and records[0]["precision"] == "fp32"
    if not openvino_installed():
        return
    bf16 = records[1]
    assert (bf16["map50"], bf16["fp32_map50"], bf16["drop_points"]) == (0.597, 0.6, pytest.approx(0.3))
    assert bf16["passed"] is cpu_info().native_bf16 and bf16["compute"] == ("bf16" if bf16["passed"] else "fp32")
    if bf16["passed"]:
        assert Detector(path, precision="bf16").precision == "bf16"
    else:
        with pytest.raises(RuntimeInputError, match="no passing bf16"):
            Detector(path, precision="bf16")


def test_uad_export_measure_precision_records_the_checks(tmp_path, capsys, monkeypatch):
    """uad-export --measure-precision (the evaluation stubbed): the records land in the file and are printed."""
    import uadlib.export.precision as precision
    from uadlib.cli.export import main as uad_export

    monkeypatch.setattr(precision, "evaluate_map50", lambda det, *a: (0.5, 4, "data.yaml"))
    out = tmp_path / "m.onnx"
    argv = ["yolov8n.yaml", "--nc", "1", "--imgsz", "64", "--out", str(out), "--measure-precision", "--data", "d.yaml"]
    assert uad_export(argv) == 0
    text = capsys.readouterr().out
    records = read_metadata(out)[PRECISION_KEY]
    assert [r["precision"] for r in records] == (["fp32", "bf16"] if openvino_installed() else ["fp32"])
    assert "precision checks" in text and "fp32 onnxruntime (computed fp32): mAP50 0.5000" in text
