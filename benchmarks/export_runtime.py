"""Exported detectors in onnxruntime (and OpenCV DNN) against PyTorch eager, side by side in one run (docs/export.md).

    python benchmarks/export_runtime.py [--imgsz 640] [--threads 2] [--rounds 10] [--calib synth-uad.yaml]
                                 [--models a.yaml ...] [--quant-models a.yaml ...] [--json out.json]

For every model (default: yolov8n, yolov8n-p2, UAD-YOLOv8 V1 and V4; random weights, nc=1, BN
folded, batch 1): PyTorch eager (inference mode), the default ONNX export in onnxruntime (opset
17; models with deformable convs: the ``DeformConv`` operator at opset 19) and, for models with
deformable convs, the GridSample export (opset 17).  For ``--quant-models`` (default yolov8n and
V4) also fp16 and int8 (calibrated on ``--calib-images`` images of ``--calib``).  Every export goes
through ``uadlib.export.export_detector`` (so it is verified against PyTorch first).  OpenCV's DNN
module loads each file if it can; its output is compared with onnxruntime's (max |diff|).  Also
one DCNv2 block at the shapes of V4's deformable bottlenecks at 640 px: eager, GridSample and
DeformConv in onnxruntime.

Timing: one warm-up call per variant, then ``--rounds`` rounds in which every variant of every
model runs once, in the same order (interleaved, so that a change in machine load hits all variants
alike), each call after a 50 ms pause (onnxruntime sessions run without busy-waiting worker threads,
so no variant is timed while another one's threads still spin); the figure is the median over
rounds, the minimum is printed too.  Ratios are of medians.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from uadlib import build_model
from uadlib.export import export_detector
from uadlib.export.verify import file_size_mb, ort_session
from uadlib.nn.dcn import deform_convs

MODELS = ["yolov8n.yaml", "yolov8n-p2.yaml", "uad-yolov8-v1.yaml", "uad-yolov8-v4.yaml"]
QUANT = ["yolov8n.yaml", "uad-yolov8-v4.yaml"]
PAUSE_S = 0.05


def export_variants(name: str, model, imgsz: int, out: Path, quant: bool, calib: str, calib_images: int) -> dict:
    """variant -> ONNX path: fp32 (default opset), fp32-GridSample (DCN models), fp16, int8."""
    paths = {}
    kw = dict(imgsz=imgsz)
    stem = Path(name).stem
    paths["ort fp32"] = export_detector(model, out / f"{stem}.onnx", **kw)
    if deform_convs(model):
        paths["ort fp32 GridSample"] = export_detector(model, out / f"{stem}-gs.onnx", deform_op="GridSample", **kw)
    if quant:
        paths["ort fp16"] = export_detector(model, out / f"{stem}-fp16.onnx", half=True, **kw)
        paths["ort int8"] = export_detector(
            model, out / f"{stem}-int8.onnx", int8=True, calib=calib, calib_images=calib_images, **kw
        )
    return paths


def _cv2_reason(e: Exception) -> str:
    text = " ".join(str(e).replace(">", " ").split())
    if "Unsupported operations:" in text:
        return "unsupported operations: " + text.split("Unsupported operations:")[1].strip()[:120]
    return text[-160:]


def cv2_net(path: Path, threads: int):
    """(net, None) or (None, why it cannot be loaded)."""
    import cv2

    cv2.setNumThreads(threads)
    try:
        net = cv2.dnn.readNetFromONNX(str(path))
        return net, None
    except cv2.error as e:
        return None, _cv2_reason(e)


def runners(model, paths: dict, x: np.ndarray, threads: int) -> tuple[dict, dict]:
    """variant -> zero-argument callable; and the OpenCV report per exported file."""
    xt = torch.from_numpy(x)

    def eager():
        with torch.inference_mode():
            return model(xt)

    run = {"eager": eager}
    ref = {}
    cv = {}
    for variant, path in paths.items():
        sess = ort_session(path, threads, spinning=False)
        name = sess.get_inputs()[0].name
        run[variant] = lambda s=sess, n=name: s.run(None, {n: x})[0]
        ref[variant] = run[variant]()
        net, why = cv2_net(path, threads)
        if net is None:
            cv[variant] = {"loads": False, "why": why}
            continue
        try:
            net.setInput(x)
            got = net.forward()
        except Exception as e:  # cv2.error at forward time
            cv[variant] = {"loads": True, "runs": False, "why": _cv2_reason(e)}
            continue
        diff = float(np.abs(got - ref[variant]).max()) if got.shape == ref[variant].shape else float("nan")
        cv[variant] = {"loads": True, "runs": True, "max_diff_vs_ort": diff}
        run[f"cv2 {variant[4:]}"] = lambda n=net: (n.setInput(x), n.forward())[1]
    return run, cv


def time_interleaved(run: dict, rounds: int) -> dict[str, list[float]]:
    for fn in run.values():
        fn()  # warm-up
    times = {k: [] for k in run}
    for _ in range(rounds):
        for k, fn in run.items():
            time.sleep(PAUSE_S)  # let the previous variant's worker threads go idle
            t0 = time.perf_counter()
            fn()
            times[k].append((time.perf_counter() - t0) * 1e3)
    return times


DCN_SHAPES = ((8, 320), (32, 80), (64, 40))  # (channels, H = W): V4's deformable bottlenecks at 640 px


def dcn_block_variants(x_shapes, out: Path, threads: int) -> dict:
    """One DCNv2 block (c -> c, 3x3, random offsets) per shape: eager, GridSample and DeformConv in ORT."""
    from uadlib.nn.dcn import onnx_export_op
    from uadlib.nn.dcn_block import DCNv2

    run = {}
    for c, hw in x_shapes:
        torch.manual_seed(0)
        block = DCNv2(c, c).eval()
        block.fuse()
        torch.nn.init.normal_(block.conv_offset.weight, std=0.05)
        x = torch.rand(1, c, hw, hw)
        xn = x.numpy()

        def eager(b=block, t=x):
            with torch.inference_mode():
                return b(t)

        run[(f"DCNv2 c={c} {hw}x{hw}", "eager")] = eager
        with torch.no_grad():
            want = block(x).numpy()
        for op, opset in (("GridSample", 17), ("DeformConv", 19)):
            path = out / f"dcn-{c}-{hw}-{op}.onnx"
            with onnx_export_op(block, op), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                torch.onnx.export(block, (x,), str(path), dynamo=False, opset_version=opset, input_names=["x"])
            sess = ort_session(path, threads, spinning=False)
            assert np.abs(sess.run(None, {"x": xn})[0] - want).max() < 1e-3 * max(1.0, np.abs(want).max())
            run[(f"DCNv2 c={c} {hw}x{hw}", f"ort {op}")] = lambda s=sess, v=xn: s.run(None, {"x": v})[0]
    return run


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--imgsz", type=int, default=640)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--models", nargs="+", default=MODELS)
    ap.add_argument("--quant-models", nargs="*", default=QUANT)
    ap.add_argument("--calib", default="synth-uad.yaml")
    ap.add_argument("--calib-images", type=int, default=32)
    ap.add_argument("--out-dir", default=None, help="keep the exported files here (default: a temporary folder)")
    ap.add_argument("--json", default=None, help="also write every figure to this JSON file")
    ap.add_argument("--no-dcn-shapes", action="store_true", help="skip the single deformable-conv blocks")
    args = ap.parse_args(argv)

    torch.set_num_threads(args.threads)
    import cv2
    import onnxruntime

    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, {args.threads} threads; "
        f"torch {torch.__version__}, onnxruntime {onnxruntime.__version__}, OpenCV {cv2.__version__}; "
        f"{args.imgsz} px, batch 1, {args.rounds} interleaved rounds (median, min in ms)"
    )
    tmp = tempfile.TemporaryDirectory(prefix="uadlib-runtime-")
    out = Path(args.out_dir or tmp.name)
    out.mkdir(parents=True, exist_ok=True)
    x = np.random.default_rng(0).random((1, 3, args.imgsz, args.imgsz), dtype=np.float32)
    run, cv, sizes = {}, {}, {}
    for name in args.models:
        torch.manual_seed(0)
        model = build_model(name, nc=1).eval().fuse()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            paths = export_variants(
                name, model, args.imgsz, out, name in args.quant_models, args.calib, args.calib_images
            )
        r, cv[name] = runners(model, paths, x, args.threads)
        run.update({(name, k): fn for k, fn in r.items()})
        sizes[name] = {k: file_size_mb(p) for k, p in paths.items()}
    if not args.no_dcn_shapes:
        run.update(dcn_block_variants(DCN_SHAPES, out, args.threads))
    times = time_interleaved(run, args.rounds)  # every variant of every model, round by round
    results = {}
    blocks = sorted({n for n, _ in times if n.startswith("DCNv2")}, key=lambda n: list(times).index((n, "eager")))
    if blocks:
        print("\n## one DCNv2 block (conv + offsets + mask, BN folded), batch 1")
        print("| block | eager ms | ORT GridSample ms | ORT DeformConv ms | GridSample / DeformConv |")
        print("|---|---|---|---|---|")
        for n in blocks:
            e, g, d = (statistics.median(times[(n, k)]) for k in ("eager", "ort GridSample", "ort DeformConv"))
            print(f"| {n} | {e:.2f} | {g:.2f} | {d:.2f} | {g / d:.2f} |")
            results[n] = {"eager": e, "ort GridSample": g, "ort DeformConv": d}
    for name in args.models:
        med = {k: statistics.median(v) for (n, k), v in times.items() if n == name}
        results[name] = {
            "median_ms": med,
            "min_ms": {k: min(v) for (n, k), v in times.items() if n == name},
            "size_mb": sizes[name],
            "opencv": cv[name],
        }
        print(f"\n## {name}")
        print("| variant | median ms | min ms | × eager | file MB |")
        print("|---|---|---|---|---|")
        for k in med:
            size = sizes[name].get(k)
            print(
                f"| {k} | {med[k]:.1f} | {results[name]['min_ms'][k]:.1f} | {med[k] / med['eager']:.2f} | "
                f"{'' if size is None else f'{size:.2f}'} |"
            )
        for k, rep in cv[name].items():
            state = (
                f"runs, max |diff| vs onnxruntime {rep['max_diff_vs_ort']:.2g}"
                if rep.get("runs")
                else f"{'loads but fails' if rep['loads'] else 'cannot load'}: {rep['why']}"
            )
            print(f"OpenCV DNN, {k[4:]}: {state}")
        if "ort int8" in med:
            print(
                f"int8 speed-up over fp32 in onnxruntime: {med['ort fp32'] / med['ort int8']:.2f}x; "
                f"fp16: {med['ort fp32'] / med['ort fp16']:.2f}x"
            )
        if "ort fp32 GridSample" in med:
            print(f"DeformConv graph vs GridSample graph: {med['ort fp32 GridSample'] / med['ort fp32']:.2f}x faster")
    p2, v4 = results.get("yolov8n-p2.yaml"), results.get("uad-yolov8-v4.yaml")
    if p2 and v4:
        ratio = v4["median_ms"]["ort fp32"] / p2["median_ms"]["ort fp32"]
        print(f"\nV4 in onnxruntime / yolov8n-p2 in onnxruntime: {ratio:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
