"""Detector's backends and precisions: the choice rules (records, CPU flags, installed engines), the default
path unchanged (onnxruntime fp32), OpenVINO matching onnxruntime at fp32, and the one-line refusals."""

import shutil
import subprocess
import sys

import numpy as np
import onnx
import pytest

from uadlib.runtime import Detector, RuntimeInputError
from uadlib.runtime.backends import OPENVINO_EXTRA, openvino_installed
from uadlib.runtime.backends.choice import MAX_MAP50_DROP, choose, passing_record, record_passes
from uadlib.runtime.backends.cpu import CpuInfo, cpu_info, parse_cpuinfo

PLAIN = CpuInfo("plain", frozenset({"avx2"}))
BF16 = CpuInfo("bf16", frozenset({"avx2", "avx512f", "avx512_bf16", "avx512_vnni"}))
needs_openvino = pytest.mark.skipif(not openvino_installed(), reason="openvino is not installed")


def rec(precision="bf16", backend="openvino", map50=0.60, fp32=0.602, compute=None):
    return {
        "precision": precision,
        "backend": backend,
        "map50": map50,
        "fp32_map50": fp32,
        "compute": compute or precision,
    }


def pick(backend="auto", precision="auto", stored="fp32", records=(), ir=False, cpu=PLAIN, openvino=True, **kw):
    return choose(backend, precision, stored=stored, records=list(records), ir=ir, cpu=cpu, openvino=openvino, **kw)


# ---------------------------------------------------------------------------------------------- rules
def test_a_record_passes_only_within_half_a_point_of_a_nonzero_fp32_at_its_own_precision():
    assert record_passes(rec(map50=0.60, fp32=0.60 + MAX_MAP50_DROP - 1e-9))
    assert not record_passes(rec(map50=0.60, fp32=0.60 + MAX_MAP50_DROP + 1e-4))
    assert record_passes(rec(map50=0.70, fp32=0.60))  # better than fp32 is fine
    assert not record_passes(rec(map50=0.0, fp32=0.0))  # a model that detects nothing vouches for nothing
    assert not record_passes(rec(compute="fp32"))  # OpenVINO ran fp32 where bf16 was asked: bf16 unmeasured
    assert not record_passes({"precision": "bf16", "map50": "x"})
    assert passing_record([rec(backend="onnxruntime"), rec()], "bf16", "openvino") == rec()
    assert passing_record("not a list", "bf16", "openvino") is None


def test_auto_is_fp32_in_onnxruntime_without_native_bf16_even_with_a_passing_record():
    c = pick(records=[rec()])
    assert (c.backend, c.precision, c.hint) == ("onnxruntime", "fp32", "fp32")
    assert "no native bf16" in c.reason


def test_auto_takes_vouched_bf16_in_openvino_on_a_bf16_cpu_and_says_why_otherwise():
    c = pick(records=[rec()], cpu=BF16)
    assert (c.backend, c.precision, c.hint) == ("openvino", "bf16", "bf16")
    assert "mAP50 0.600 vs fp32 0.602" in c.reason
    failed = pick(records=[rec(map50=0.5)], cpu=BF16)
    assert (failed.backend, failed.precision) == ("onnxruntime", "fp32") and "no passing bf16" in failed.reason
    absent = pick(records=[rec()], cpu=BF16, openvino=False)
    assert absent.precision == "fp32" and "not installed" in absent.reason
    assert pick(backend="onnxruntime", records=[rec()], cpu=BF16).precision == "fp32"
    assert pick(ir=True).backend == "openvino"


def test_asked_reduced_precisions_need_their_record_and_engine():
    with pytest.raises(RuntimeInputError, match="no passing bf16 accuracy record"):
        pick(precision="bf16")
    with pytest.raises(RuntimeInputError, match="no passing bf16"):
        pick(precision="bf16", records=[rec(map50=0.1)])
    assert pick(precision="bf16", records=[rec()]).backend == "openvino"
    assert pick(precision="bf16", vouch=False).precision == "bf16"  # measuring it
    with pytest.raises(RuntimeInputError, match="OpenVINO only"):
        pick(backend="onnxruntime", precision="bf16", records=[rec()])
    with pytest.raises(RuntimeInputError, match=r"uad-export --int8"):
        pick(precision="int8")
    with pytest.raises(RuntimeInputError, match="no passing int8 accuracy record for onnxruntime"):
        pick(precision="int8", stored="int8")
    ok = pick(precision="int8", stored="int8", records=[rec("int8", "onnxruntime")])
    assert (ok.backend, ok.precision, ok.hint) == ("onnxruntime", "int8", "fp32")
    as_exported = pick(stored="int8")  # an int8 file loads as before, and says it is not vouched for
    assert as_exported.precision == "int8" and "no passing accuracy record" in as_exported.reason
    with pytest.raises(RuntimeInputError, match="stored at int8"):
        pick(precision="fp32", stored="int8")


def test_bad_names_an_ir_in_onnxruntime_and_a_missing_openvino_are_one_line_errors():
    for kw, pattern in (
        ({"backend": "tensorrt"}, "backend must be one of auto, onnxruntime, openvino"),
        ({"precision": "fp8"}, "precision must be one of auto, fp32, bf16, int8"),
        ({"backend": "onnxruntime", "ir": True}, "runs in OpenVINO only"),
        ({"backend": "openvino", "openvino": False}, r"uadlib\[openvino\]"),
    ):
        with pytest.raises(RuntimeInputError, match=pattern) as e:
            pick(**kw)
        assert "\n" not in str(e.value)


def test_cpu_flags_are_read_from_cpuinfo_text():
    text = "processor : 0\nmodel name : Some CPU\nflags : fpu avx2 avx512f avx512_bf16\nprocessor : 1\nflags : fpu\n"
    info = parse_cpuinfo(text)
    assert info.model == "Some CPU" and info.flags == {"avx2", "avx512f", "avx512_bf16"}
    assert info.native_bf16 and not info.int8_dot
    assert "avx512_bf16 yes" in info.describe() and "avx512_vnni no" in info.describe()
    assert not parse_cpuinfo("").native_bf16
    assert isinstance(cpu_info().describe(), str)


# ---------------------------------------------------------------------------------------------- Detector
def test_the_default_detector_is_onnxruntime_fp32_with_its_reason(det_onnx):
    det = Detector(det_onnx)
    assert (det.backend, det.precision) == ("onnxruntime", "fp32")
    assert det.session is not None and det.providers == ["CPUExecutionProvider"]
    assert det.describe().startswith("onnxruntime fp32: ")
    if not cpu_info().native_bf16:
        assert "no native bf16" in det.describe()
    assert "backend='onnxruntime'" in repr(det)


def test_a_missing_openvino_is_named_in_one_line(det_onnx, monkeypatch):
    import uadlib.runtime.detector as detector_module

    monkeypatch.setattr(detector_module, "openvino_installed", lambda: False)
    with pytest.raises(RuntimeInputError) as e:
        Detector(det_onnx, backend="openvino")
    assert str(e.value) == OPENVINO_EXTRA


def _with_records(src, dst, records):
    import json

    proto = onnx.load(str(src))
    proto.metadata_props.add(key="precision_checks", value=json.dumps(records))
    onnx.save(proto, str(dst))
    return dst


@needs_openvino
@pytest.mark.parametrize("fixture", ["det_onnx", "det_onnx_b1"])  # every zoo export: tests/export
def test_openvino_fp32_matches_onnxruntime(fixture, request, images):
    path = request.getfixturevalue(fixture)
    ort, ov = Detector(path, threads=1), Detector(path, threads=1, backend="openvino")
    assert (ov.backend, ov.precision, ov.session, ov.providers) == ("openvino", "fp32", None, [])
    assert (ov.names, ov.task, ov.imgsz, ov.fixed_batch) == (ort.names, ort.task, ort.imgsz, ort.fixed_batch)
    x = np.random.default_rng(0).random((1, 3, *ort.imgsz), dtype=np.float32)
    want, got = ort.forward(x), ov.forward(x)
    groups = {"boxes": slice(0, 4), "scores": slice(4, 4 + ort.nc), "rest": slice(4 + ort.nc, None)}
    for sl in groups.values():
        w, g = want[:, sl], got[:, sl]
        if w.size:
            assert np.abs(g - w).max() / max(np.abs(w).max(), 1.0) <= 1e-4
    a, b = ort(images[0]), ov(images[0])
    assert len(a) > 0 and sorted(d.cls for d in a) == sorted(d.cls for d in b)  # NMS may order near-ties apart


# Two OpenVINO detectors destroyed in the order they were made, then a signal that Python handles. Each
# Core's CPU plugin used to leave the thread on the first one's alternate signal stack, already freed, so the
# handler's frame could not be written and the process died of SIGSEGV (as after a PyTorch DataLoader's
# SIGCHLD handler, on the next child process's exit).
SIGNAL_AFTER_TWO_DETECTORS = """
import gc, os, signal, sys
import numpy as np
from uadlib.runtime import Detector

x = np.zeros((1, 3, 160, 160), np.float32)
first = Detector(sys.argv[1], threads=1, backend="openvino")
first.forward(x)
second = Detector(sys.argv[1], threads=1, backend="openvino")
second.forward(x)
del first
gc.collect()
del second
gc.collect()
handled = []
signal.signal(signal.SIGUSR1, lambda *_: handled.append(True))
os.kill(os.getpid(), signal.SIGUSR1)
print("handled" if handled else "not handled")
"""


@needs_openvino
def test_signals_are_handled_after_openvino_detectors_are_gone(det_onnx):
    cmd = [sys.executable, "-c", SIGNAL_AFTER_TWO_DETECTORS, str(det_onnx)]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert (run.returncode, run.stdout.strip()) == (0, "handled"), run.stderr[-800:]


@needs_openvino
def test_bf16_runs_with_a_passing_record_and_says_what_the_cpu_computed(det_onnx, tmp_path):
    with pytest.raises(RuntimeInputError, match="no passing bf16 accuracy record"):
        Detector(det_onnx, precision="bf16")
    vouched = _with_records(det_onnx, tmp_path / "vouched.onnx", [rec()])
    det = Detector(vouched, precision="bf16")
    assert (det.backend, det.precision) == ("openvino", "bf16")
    if not cpu_info().native_bf16:  # OpenVINO compiles fp32 whatever the hint: the line says so
        assert det.engine.precision == "fp32" and "computes at fp32" in det.describe()
    auto = Detector(vouched)
    assert auto.precision == ("bf16" if cpu_info().native_bf16 else "fp32")


@needs_openvino
def test_openvino_refuses_providers_and_a_broken_file_in_one_line(det_onnx, tmp_path):
    with pytest.raises(RuntimeInputError, match="providers are onnxruntime"):
        Detector(det_onnx, backend="openvino", providers=["CPUExecutionProvider"])
    broken = tmp_path / "broken.onnx"
    broken.write_bytes(b"not a model")
    with pytest.raises(RuntimeInputError, match="not a model OpenVINO can read"):
        Detector(broken, backend="openvino")
    xml = tmp_path / "lonely.xml"
    shutil.copy(det_onnx, tmp_path / "x.onnx")
    xml.write_text("<net/>")
    with pytest.raises(RuntimeInputError, match="lonely.bin are missing"):
        Detector(xml)
