"""benchmarks/runtime.py --quick: the CPU line with its flags, one row per model, ratios to onnxruntime fp32."""

import importlib.util
import json
from pathlib import Path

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
