"""benchmarks/runtime.py --quick: the CPU line with its flags, one row per model, ratios to onnxruntime fp32."""

import importlib.util
import json
import statistics
from pathlib import Path

import pytest

from uadlib.runtime.backends import openvino_installed

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "runtime.py"


def test_quick_run_prints_the_cpu_and_the_ratio_table(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("runtime_benchmark", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "figures.json"
    assert module.main(["--quick", "--precisions", "fp32", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("# CPU: ") and "avx512_bf16" in text and "amx_bf16" in text
    rows = json.loads(out.read_text())["rows"]
    backends = [r["backend"] for r in rows]
    assert backends == (["onnxruntime", "openvino"] if openvino_installed() else ["onnxruntime"])
    assert rows[0]["ratio"] == 1.0 and all(r["median_ms"] > 0 and r["imgsz"] == 64 for r in rows)
    assert "| yolov8n | 64 | 1 | " in text
    assert all(r["ratio_iqr"][0] <= r["ratio"] <= r["ratio_iqr"][1] for r in rows)


def test_ratios_are_paired_by_round():
    """The machine slows down in the third round, between the reference's call and the other's, and stays
    slow: paired by round the other is half the reference throughout; the ratio of the two medians says 2."""
    spec = importlib.util.spec_from_file_location("runtime_benchmark", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    reference = [10.0, 10.0, 10.0, 40.0, 40.0]
    other = [5.0, 5.0, 20.0, 20.0, 20.0]
    assert statistics.median(other) / statistics.median(reference) == 2.0
    assert module.paired_ratio(other, reference)[0] == 0.5
    assert module.paired_ratio([6.0, 5.0, 4.0], [10.0, 10.0, 10.0]) == (0.5, 0.45, 0.55)


def test_versus_pairs_each_model_with_the_baseline_in_the_same_configuration():
    spec = importlib.util.spec_from_file_location("runtime_benchmark", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    times = {
        ("a.yaml", 64, 1, "onnxruntime", "fp32"): [10.0, 20.0, 10.0],
        ("b.yaml", 64, 1, "onnxruntime", "fp32"): [12.0, 24.0, 12.0],
        ("a.yaml", 64, 1, "openvino", "fp32"): [8.0, 8.0, 8.0],
        ("b.yaml", 64, 1, "openvino", "fp32"): [16.0, 16.0, 16.0],
    }
    rows, data = module.versus_table(times, "a.yaml")
    assert rows[2] == "| b | 64 | 1 | 1.20× [1.20-1.20] | 2.00× [2.00-2.00] |" and len(rows) == 3
    assert [d["ratio"] for d in data] == [1.2, 2.0]


def test_versus_must_name_a_model_that_runs(capsys):
    spec = importlib.util.spec_from_file_location("runtime_benchmark", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(SystemExit) as exit_info:  # --quick runs yolov8n only: checked after it sets the models
        module.parse(["--quick", "--versus", "yolov8n-p2.yaml"])
    assert exit_info.value.code == 2
    assert "--versus yolov8n-p2.yaml is not one of the models run (yolov8n.yaml)" in capsys.readouterr().err
