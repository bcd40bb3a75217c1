"""V4's deployment time by deformable-conv export form, against yolov8n-p2, in one interleaved run.

Run through ``python benchmarks/dcn.py --v4``. For each input size, yolov8n-p2 and UAD-YOLOv8 V4 (the
shipped trained ``weights/uad-yolov8-flight.pt``, so the offsets are real ones; yolov8n-p2 random with
the same number of classes; BN folded, batch 1) are exported with ``uadlib.export.export_detector``, V4
once per deformable-conv form (``DeformConv``, ``GridSample``, ``GridSampleConv`` and, as measured
alternatives only, ``GridSample`` per kernel tap and the traced gather); every file runs in onnxruntime
and, where OpenVINO is installed, in OpenVINO at fp32, one thread, interleaved (a change of machine load
hits all alike). The deformable convs' share of V4's time is read from each backend's own per-node
profile of the ``DeformConv`` file (onnxruntime ``enable_profiling``, OpenVINO ``PERF_COUNT``).
"""

from __future__ import annotations

import contextlib
import json
import statistics
import tempfile
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from uadlib import build_model
from uadlib.export import export_detector
from uadlib.export.verify import ort_session
from uadlib.nn.dcn import deform_convs, grid_sample
from uadlib.nn.dcn.geometry import _base_grid
from uadlib.runtime.backends import load_backend, openvino_installed
from uadlib.runtime.backends.cpu import cpu_info

FORMS = ("DeformConv", "GridSample", "GridSampleConv", "GridSample-per-tap", "Gather")
WEIGHTS = str(Path(__file__).resolve().parents[1] / "weights" / "uad-yolov8-flight.pt")


def _per_tap(x, offset, weight, mask, stride, padding, dilation, groups, offset_groups, out_hw):
    """GridSample once per kernel tap (K small grids), then the same mask and MatMul as the GridSample form."""
    b, c_in, h, w = x.shape
    c_out, cpg, kh, kw = weight.shape
    taps, (ho, wo), g = kh * kw, out_hw, offset_groups
    by, bx = _base_grid(out_hw, (kh, kw), stride, padding, dilation, offset)
    off = offset.view(b * g, taps, 2, ho, wo)
    xs = x.reshape(b * g, c_in // g, h, w)
    cols = []
    for k in range(taps):
        gx = (off[:, k, 1] + bx[..., 0, k]) * (2.0 / w) + (1.0 / w - 1.0)
        gy = (off[:, k, 0] + by[..., 0, k]) * (2.0 / h) + (1.0 / h - 1.0)
        grid = torch.stack((gx, gy), dim=-1)
        cols.append(F.grid_sample(xs, grid, mode="bilinear", padding_mode="zeros", align_corners=False))
    col = torch.stack(cols, dim=2).view(b, g, c_in // g, taps, ho * wo)
    if mask is not None:
        col = col * mask.view(b, g, 1, taps, ho * wo)
    col = col.reshape(b, groups, cpg * taps, ho * wo)
    return torch.matmul(weight.reshape(groups, c_out // groups, cpg * taps), col).view(b, c_out, ho, wo)


def _random_offsets(model: torch.nn.Module) -> None:
    """Offsets of about a pixel: the offset predictors start at zero, which would sample on the grid only."""
    for m in model.modules():
        pred = getattr(m, "conv_offset", None)
        if isinstance(pred, torch.nn.Conv2d):
            torch.nn.init.normal_(pred.weight, std=pred.weight[0].numel() ** -0.5)


@contextlib.contextmanager
def _form(form: str, model: torch.nn.Module) -> Iterator[str]:
    """The ``deform_op`` to export with; the per-tap and Gather forms swap the traced strategy while exporting."""
    if form == "Gather":  # the differentiable gather traced (Gather, Mul, MatMul)
        mods = deform_convs(model)
        before = [m.sampling for m in mods]
        for m in mods:
            m.sampling = "gather"
        try:
            yield "GridSample"
        finally:
            for m, old in zip(mods, before):
                m.sampling = old
        return
    if form != "GridSample-per-tap":
        yield form
        return
    saved = grid_sample._conv_grid_sample
    grid_sample._conv_grid_sample = _per_tap  # looked up at call time by deform_conv2d
    try:
        yield "GridSample"
    finally:
        grid_sample._conv_grid_sample = saved


def _models(weights: str | None) -> tuple[torch.nn.Module, torch.nn.Module, str]:
    """(yolov8n-p2, V4, what V4 is): the trained V4 of ``weights`` where the file exists (real offsets),
    else a random V4 with offsets of about a pixel; yolov8n-p2 random, with V4's number of classes."""
    from uadlib.export.detector import load_detector

    torch.manual_seed(0)
    if weights and Path(weights).is_file():
        v4, what = load_detector(weights)[0], f"V4 = {Path(weights).name} (trained)"
    else:
        v4, what = build_model("uad-yolov8-v4.yaml", nc=1), "V4 random, offsets of about a pixel"
        _random_offsets(v4)
    p2 = build_model("yolov8n-p2.yaml", nc=int(v4.nc))
    return p2.eval(), v4.eval(), what


def export_all(sizes: list[int], out: Path, weights: str | None) -> tuple[dict[tuple[str, int], Path], str]:
    """({(model label, imgsz): ONNX file}, what V4 is): yolov8n-p2 and V4 in every form, at every size."""
    p2, v4, what = _models(weights)
    files = {}
    for imgsz in sizes:
        for model, forms in ((p2, (None,)), (v4, FORMS)):
            for form in forms:
                label = "yolov8n-p2" if form is None else f"V4 {form}"
                path = out / f"{label.replace(' ', '-')}-{imgsz}.onnx"
                with warnings.catch_warnings(), _form(form or "GridSample", model) as op:
                    warnings.simplefilter("ignore")
                    export_detector(model, path, imgsz=imgsz, deform_op=op if form else None)
                files[(label, imgsz)] = path
    return files, what


def parity(files: dict, sizes: list[int]) -> dict[tuple[str, int], float]:
    """Largest |diff| / max |reference| of each V4 form's output against the DeformConv file, in onnxruntime."""
    out = {}
    for imgsz in sizes:
        x = np.random.default_rng(1).random((1, 3, imgsz, imgsz), dtype=np.float32)
        ref_sess = ort_session(files[("V4 DeformConv", imgsz)], 1)
        ref = ref_sess.run(None, {ref_sess.get_inputs()[0].name: x})[0]
        for form in FORMS[1:]:
            sess = ort_session(files[(f"V4 {form}", imgsz)], 1)
            got = sess.run(None, {sess.get_inputs()[0].name: x})[0]
            out[(form, imgsz)] = float(np.abs(got - ref).max() / np.abs(ref).max())
    return out


def build_runs(files: dict, backends: list[str]) -> dict[tuple[str, int, str], Callable[[], object]]:
    runs = {}
    for (label, imgsz), path in files.items():
        x = np.random.default_rng(0).random((1, 3, imgsz, imgsz), dtype=np.float32)
        for backend in backends:
            engine = load_backend(backend, path, 1, "fp32", spinning=False)  # no busy workers between calls
            runs[(label, imgsz, backend)] = lambda e=engine, v=x: e.run(v)
    return runs


def time_interleaved(runs: dict, rounds: int) -> dict:
    """The median ms of each run, timed round by round in turn (benchmarks/runtime.py's interleaving)."""
    from runtime import time_interleaved as interleaved  # benchmarks/ is on sys.path when a script runs

    return {k: statistics.median(v) for k, v in interleaved(runs, rounds).items()}


def ort_share(path: Path, op: str = "DeformConv", calls: int = 5) -> float:
    """Fraction of onnxruntime's node time (one thread) spent in nodes of type ``op``."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads, opts.inter_op_num_threads = 1, 1
    opts.enable_profiling = True
    opts.profile_file_prefix = str(path.with_suffix(""))
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    inp = sess.get_inputs()[0]
    x = np.random.default_rng(0).random([int(d) for d in inp.shape], dtype=np.float32)
    for _ in range(calls):
        sess.run(None, {inp.name: x})
    events = json.loads(Path(sess.end_profiling()).read_text())
    nodes = [e for e in events if e.get("cat") == "Node" and e["name"].endswith("_kernel_time")]
    total = sum(e["dur"] for e in nodes)
    return sum(e["dur"] for e in nodes if e["args"].get("op_name") == op) / max(total, 1)


def ov_share(path: Path, node_type: str = "DeformableConvolution", calls: int = 5) -> float:
    """Fraction of OpenVINO's per-node time (fp32, one thread) in nodes of ``node_type``."""
    from uadlib.runtime.backends.openvino import compile_config, core

    config = {**compile_config(1, "fp32"), "PERF_COUNT": True}
    compiled = core().compile_model(str(path), "CPU", config)
    req = compiled.create_infer_request()
    x = np.random.default_rng(0).random(tuple(compiled.inputs[0].shape), dtype=np.float32)
    spent: dict[bool, float] = {True: 0.0, False: 0.0}
    for _ in range(calls):
        req.infer({0: x})
        for info in req.profiling_info:
            spent[node_type.lower() in info.node_type.lower()] += info.real_time.total_seconds()
    return spent[True] / max(spent[True] + spent[False], 1e-12)


def report(sizes: list[int], rounds: int, keep: str | None = None, weights: str | None = WEIGHTS) -> list[str]:
    """Markdown lines: shares, then V4 per form against yolov8n-p2 per backend (ms and ratio)."""
    torch.set_num_threads(1)
    backends = ["onnxruntime"] + (["openvino"] if openvino_installed() else [])
    lines = [f"# CPU: {cpu_info().describe()}; fp32, batch 1, one thread, {rounds} interleaved rounds (median)"]
    with tempfile.TemporaryDirectory(prefix="uadlib-dcn-v4-") as tmp:
        out = Path(keep or tmp)
        out.mkdir(parents=True, exist_ok=True)
        files, what = export_all(sizes, out, weights)
        diffs = parity(files, sizes)
        shares = {(s, "onnxruntime"): ort_share(files[("V4 DeformConv", s)]) for s in sizes}
        if "openvino" in backends:
            shares.update({(s, "openvino"): ov_share(files[("V4 DeformConv", s)]) for s in sizes})
        med = time_interleaved(build_runs(files, backends), rounds)
    lines.append(f"# {what}")
    lines.append("Share of V4's time (DeformConv export) in its deformable convs, from each backend's node profile:")
    lines += [f"  {b} {s} px: {shares[(s, b)]:.0%}" for s in sizes for b in backends]
    lines.append("max |diff| / max |output| against the DeformConv file, onnxruntime:")
    lines += [f"  {f} {s} px: {d:.1e}" for (f, s), d in diffs.items()]
    head = "| model | px | " + " | ".join(f"{b} fp32" for b in backends) + " |"
    lines += [head, "|" + "---|" * (2 + len(backends))]
    for label in ["yolov8n-p2"] + [f"V4 {f}" for f in FORMS]:
        for s in sizes:
            cells = [
                f"{med[(label, s, b)]:.1f} ms, {med[(label, s, b)] / med[('yolov8n-p2', s, b)]:.2f}×" for b in backends
            ]
            lines.append(f"| {label} | {s} | " + " | ".join(cells) + " |")
    return lines
