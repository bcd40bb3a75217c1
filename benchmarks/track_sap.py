"""Search area proposal vs full-frame detection at several detector inputs (paper 001, Sec. 2.2): speed and accuracy.

By default the shipped pursuit detector (``--weights``, ``weights/uad-yolov8-pursuit.pt``) is exported
with the library's exporter, into a temporary folder, once per input size: ``--full-sizes`` for the
full-frame baseline (square sides, and ``native``, the frame's own size, 480x640 for 640x480 frames)
and ``--sap-sizes`` for the search-area-proposal tracker, whose crops are letterboxed into that input.
All methods then run **interleaved** over the same sequences: frame by frame, each method takes its
turn, in an order that rotates every frame, so load from other jobs on the machine falls on all of
them alike. Printed, as markdown:

- the speed-accuracy table: far (> 5 m) and near (<= 5 m) detection recall and mean IoU, frames per
  second (wall clock, tracking only: rendering excluded) and the process CPU time per frame (all of the
  process's threads; the fair figure where other jobs share the cores);
- the per-distance detail (mean IoU, success at IoU > 0.5 / 0.7, recall) of every method;
- the CPU model and the load average at start and end.

Detection recall: frames where the tracker's detector found the target (IoU >= 0.5 with the truth)
over the frames where the target is in view; mean IoU counts a lost frame 0. The SAP tracker starts
from the first true box.

    python benchmarks/track_sap.py [--weights W.pt] [--seeds 4] [--frames 150] [--threads 2]
    python benchmarks/track_sap.py --model det.onnx                 # one ONNX file, full frame and SAP
    python benchmarks/track_sap.py --truth [--loop] [--plot docs/img/track_sap_iou_truth.png]

``--truth`` replaces the detector by the ground-truth stand-in of :mod:`uadlib.sim.pursuit.loop`
(true boxes, jitter, misses, a resolution limit in detector-input pixels): its numbers describe the
tracker and the loop, not a trained detector. ``--sequences DIR`` reads sequences written by
``uad-synth pursuit`` instead of rendering them. ``--loop`` also flies the closed pursuit loop
(servo, Eqs. 4-7) with SAP and the first ``--sap-sizes`` detector.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uadlib.sim.pursuit.loop import TruthBoxDetector, iou_xyxy, simulate_pursuit
from uadlib.track import FullFrameTracker, SearchAreaConfig, SearchAreaTracker, ServoConfig
from uadlib.worlds.pursuit.world import PursuitWorld

SPLITS = (("<= 5 m", lambda d: d <= 5.0), ("> 5 m", lambda d: d > 5.0))
NEAR, FAR = SPLITS[0][0], SPLITS[1][0]
DEFAULT_WEIGHTS = Path(__file__).resolve().parents[1] / "weights" / "uad-yolov8-pursuit.pt"


@dataclass(frozen=True)
class Method:
    """One row of the table: ``kind`` "full" or "sap", the detector input ``imgsz`` (h, w)."""

    kind: str
    imgsz: tuple[int, int]

    @property
    def name(self) -> str:
        h, w = self.imgsz
        size = str(h) if h == w else f"{w}x{h}"
        return f"{'full frame' if self.kind == 'full' else 'SAP'} {size}"


def parse_size(text: str, frame_wh: tuple[int, int]) -> tuple[int, int]:
    """``"native"`` -> the frame's (h, w); ``"N"`` -> (N, N); ``"HxW"`` -> (H, W)."""
    if text == "native":
        return int(frame_wh[1]), int(frame_wh[0])
    parts = text.lower().split("x")
    if len(parts) not in (1, 2) or not all(p.isdigit() and int(p) > 0 for p in parts):
        raise ValueError(f"detector input size must be N, HxW or native, got {text!r}")
    h = int(parts[0])
    return h, int(parts[-1])


def methods_for(full_sizes: list[str], sap_sizes: list[str], frame_wh: tuple[int, int]) -> list[Method]:
    """The table's methods: full frame at each of ``full_sizes``, then SAP at each of ``sap_sizes`` (no repeats)."""
    out: list[Method] = []
    for kind, sizes in (("full", full_sizes), ("sap", sap_sizes)):
        for text in sizes:
            m = Method(kind, parse_size(text, frame_wh))
            if m not in out:
                out.append(m)
    return out


class SequenceTruth:
    """The truth of a recorded sequence as a 'world' for the stand-in detector: the box of frame ``index``."""

    def __init__(self, boxes: np.ndarray):
        self.boxes, self.index = boxes, 0

    def target_box(self):
        b = self.boxes[self.index]
        return None if not np.isfinite(b).all() else b


def _sequences(args) -> list:
    if args.sequences:
        from uadlib.worlds.pursuit.sequences import load_sequences

        return load_sequences(args.sequences)[: args.seeds]
    from uadlib.worlds.pursuit.sequences import make_pursuit_sequence

    return [make_pursuit_sequence(seed, args.frames, tuple(args.size)) for seed in range(args.seeds)]


def export_models(weights: str | os.PathLike, sizes: list[tuple[int, int]], folder: str | os.PathLike) -> dict:
    """(h, w) -> ONNX path: ``weights`` exported (and verified) by the library's exporter at each size."""
    from uadlib.export import export_detector

    out = {}
    for h, w in sizes:
        out[(h, w)] = export_detector(weights, Path(folder) / f"detector-{h}x{w}.onnx", imgsz=(h, w))
    return out


def _empty_record(n: int) -> dict:
    return {"boxes": np.full((n, 4), np.nan), "detected": np.zeros(n, bool), "seconds": 0.0, "cpu": 0.0}


def track_interleaved(trackers: dict[str, object], sequences: list, truths: dict | None = None) -> dict[str, list]:
    """Run every tracker over every sequence, frame by frame in turn; per method, one record per sequence.

    The order of the methods rotates every frame, so none always runs right after the same other one.
    A record holds the per-frame boxes (NaN when lost), detection flags, wall seconds and process CPU
    seconds of the ``update`` calls. ``truths`` (method -> :class:`SequenceTruth`) are the stand-ins' worlds.
    """
    names = list(trackers)
    records: dict[str, list] = {m: [] for m in names}
    for seq in sequences:
        n = len(seq)
        rec = {m: _empty_record(n) for m in names}
        first = seq.boxes[0]
        for m in names:
            if truths:
                truths[m].boxes = seq.boxes
            trackers[m].reset(first if np.isfinite(first).all() else None)
        for t in range(n):
            k = t % len(names)
            for m in names[k:] + names[:k]:
                if truths:
                    truths[m].index = t
                w0, c0 = time.perf_counter(), time.process_time()
                state = trackers[m].update(seq.frames[t])
                rec[m]["cpu"] += time.process_time() - c0
                rec[m]["seconds"] += time.perf_counter() - w0
                if not state.lost:
                    rec[m]["boxes"][t] = state.xyxy
                rec[m]["detected"][t] = trackers[m].last_detected
        for m in names:
            records[m].append(rec[m])
    return records


def measures(records: list[dict], sequences: list) -> dict:
    """Per split: mean IoU, success > 0.5 / > 0.7, recall, frames; overall: fps and CPU ms per frame."""
    ious = np.concatenate([iou_xyxy(r["boxes"], s.boxes) for r, s in zip(records, sequences)])
    found = np.concatenate([r["detected"] for r in records]) & (ious >= 0.5)
    dist = np.concatenate([s.distances for s in sequences]).astype(np.float64)
    visible = np.concatenate([np.isfinite(s.boxes).all(1) for s in sequences])
    out: dict = {}
    for name, select in SPLITS:
        m = visible & select(dist)
        k = max(int(m.sum()), 1)
        out[name] = {
            "frames": int(m.sum()),
            "iou": float(ious[m].sum() / k),
            "s50": float((ious[m] > 0.5).sum() / k),
            "s70": float((ious[m] > 0.7).sum() / k),
            "recall": float(found[m].sum() / k),
        }
    frames = max(sum(len(s) for s in sequences), 1)
    out["fps"] = frames / max(sum(r["seconds"] for r in records), 1e-9)
    out["cpu_ms"] = 1e3 * sum(r.get("cpu", 0.0) for r in records) / frames
    return out


def speed_accuracy_table(results: dict[str, dict], inputs: dict[str, str] | None = None) -> str:
    """The markdown speed-accuracy table: one row per method of ``results`` (as :func:`measures` gives)."""
    inputs = inputs or {}
    lines = [
        "| method | detector input | far recall | far mean IoU | near recall | near mean IoU | frames/s "
        "| CPU ms / frame |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for method, m in results.items():
        lines.append(
            f"| {method} | {inputs.get(method, '')} | {m[FAR]['recall']:.3f} | {m[FAR]['iou']:.3f} "
            f"| {m[NEAR]['recall']:.3f} | {m[NEAR]['iou']:.3f} | {m['fps']:.1f} | {m['cpu_ms']:.1f} |"
        )
    return "\n".join(lines)


def detail_table(results: dict[str, dict]) -> str:
    """The markdown per-distance detail: frames, mean IoU, success rates and recall per method."""
    lines = [
        "| distance | method | frames | mean IoU | success IoU>0.5 | success IoU>0.7 | detection recall |",
        "|---|---|---|---|---|---|---|",
    ]
    for split, _ in SPLITS:
        for method, m in results.items():
            r = m[split]
            lines.append(
                f"| {split} | {method} | {r['frames']} | {r['iou']:.3f} | {r['s50']:.3f} | {r['s70']:.3f} "
                f"| {r['recall']:.3f} |"
            )
    return "\n".join(lines)


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def load_average() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "n/a"


def run_loop(args, make_detector: Callable[[PursuitWorld, int], object], label: str) -> None:
    """The closed loop with SAP: centred share while locked, losses of lock, IoU, per world."""
    print(f"\n### Closed pursuit loop ({label}, {args.loop_frames} frames per seed)\n")
    print("| seed | locked | centred while locked | losses of lock | mean IoU | distance (m) |")
    print("|---|---|---|---|---|---|")
    rows, seed = [], -1
    while len(rows) < args.loop_seeds:
        seed += 1
        world = PursuitWorld(seed, tuple(args.size))
        if world.target_box() is None:  # the target starts out of view: the loop has nothing to lock onto
            continue
        tracker = SearchAreaTracker(make_detector(world, seed), SearchAreaConfig())
        # the stand-in reads the world, not the pixels: the frames are rendered only for a real detector
        run = simulate_pursuit(world, tracker, ServoConfig(), args.loop_frames, not args.truth, args.reference_distance)
        s = run.summary()
        rows.append((s["locked_fraction"], s["centred_while_locked"], s["losses_of_lock"], s["mean_iou"]))
        lo, hi = s["distance_m"]
        print(f"| {seed} | {rows[-1][0]:.3f} | {rows[-1][1]:.3f} | {rows[-1][2]} | {rows[-1][3]:.3f} | {lo}-{hi} |")
    mean = np.mean(rows, 0)
    total_losses = int(sum(r[2] for r in rows))
    print(f"| all | {mean[0]:.3f} | {mean[1]:.3f} | {total_losses} (total) | {mean[3]:.3f} | |")


def plot_iou(path: str, records: dict[str, dict], seq, label: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.2))
    for method, r in records.items():
        ax.plot(iou_xyxy(r["boxes"], seq.boxes), label=method, lw=1.2)
    ax2 = ax.twinx()
    ax2.plot(seq.distances, color="grey", ls=":", lw=1, label="distance")
    ax2.set_ylabel("distance (m)")
    ax.set_xlabel("frame")
    ax.set_ylabel("IoU")
    ax.set_ylim(0, 1)
    ax.legend(loc="lower left", fontsize=7)
    ax.set_title(f"IoU over sequence {seq.name} ({label})")
    fig.tight_layout()
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    fig.savefig(path, dpi=110)


def _build_trackers(args, methods: list[Method], onnx: dict) -> tuple[dict, dict | None, dict]:
    """Method name -> tracker, the stand-ins' truths (``--truth``) and method name -> detector file."""
    from uadlib.runtime import Detector

    trackers, truths, files = {}, ({} if args.truth else None), {}
    for m in methods:
        if args.truth:
            truths[m.name] = SequenceTruth(np.zeros((1, 4)))
            det = TruthBoxDetector(
                truths[m.name], recall=0.95, jitter=0.05, min_input_px=args.min_input_px, input_size=max(m.imgsz)
            )
        else:
            det = Detector(onnx[m.imgsz], conf=args.conf, threads=args.threads)
            det(np.zeros((args.size[1], args.size[0], 3), np.uint8))  # warm-up: the first run allocates
            files[m.name] = os.path.basename(onnx[m.imgsz])
        cls = FullFrameTracker if m.kind == "full" else SearchAreaTracker
        trackers[m.name] = cls(det, SearchAreaConfig(conf=args.conf))
    return trackers, truths, files


def compare(args, methods: list[Method], onnx: dict, label: str) -> tuple[dict, list]:
    """The interleaved run and its tables; returns the records of every method and the sequences."""
    sequences = _sequences(args)
    trackers, truths, _ = _build_trackers(args, methods, onnx)
    print(f"CPU: {cpu_model()} ({os.cpu_count()} logical cores); detector threads {args.threads}")
    print(f"load average at start (1, 5, 15 min): {load_average()}")
    records = track_interleaved(trackers, sequences, truths)
    print(f"load average at end (1, 5, 15 min): {load_average()}")
    results = {name: measures(recs, sequences) for name, recs in records.items()}
    inputs = {m.name: f"{m.imgsz[1]}x{m.imgsz[0]}" for m in methods}
    frames = sum(len(s) for s in sequences)
    print(f"\n### Speed and accuracy ({label}; {len(sequences)} sequences, {frames} frames, interleaved)\n")
    print(speed_accuracy_table(results, inputs))
    print(f"\n### Per distance ({label})\n")
    print(detail_table(results))
    return records, sequences


def _main_methods(args) -> tuple[list[Method], dict, str]:
    """The methods and their (not yet exported) ONNX map for ``--model`` / ``--truth`` / ``--weights``."""
    frame_wh = tuple(args.size)
    if args.model:
        from uadlib.runtime import Detector

        imgsz = tuple(Detector(args.model, threads=1).imgsz)
        methods = [Method("full", imgsz), Method("sap", imgsz)]
        return methods, {imgsz: args.model}, f"detector {os.path.basename(args.model)}"
    methods = methods_for(args.full_sizes, args.sap_sizes, frame_wh)
    label = "ground-truth stand-in detector" if args.truth else f"{os.path.basename(args.weights)}, exported per input"
    return methods, {}, label


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--weights", default=str(DEFAULT_WEIGHTS), help="detector checkpoint, exported at each size")
    src.add_argument("--model", help="one ONNX detector for both full frame and SAP (no export)")
    src.add_argument("--truth", action="store_true", help="the ground-truth stand-in instead of a detector")
    ap.add_argument("--full-sizes", nargs="+", default=["320", "480", "640", "native"], metavar="N|HxW|native")
    ap.add_argument("--sap-sizes", nargs="+", default=["320"], metavar="N|HxW|native")
    ap.add_argument("--sequences", help="a folder of sequences written by uad-synth pursuit")
    ap.add_argument("--seeds", type=int, default=4, help="sequences (default 4)")
    ap.add_argument("--frames", type=int, default=150, help="frames per rendered sequence (default 150)")
    ap.add_argument("--size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    ap.add_argument("--conf", type=float, default=0.25)
    ap.add_argument("--threads", type=int, default=2, help="onnxruntime threads per detector (default 2)")
    ap.add_argument("--min-input-px", type=float, default=8.0, help="--truth: smallest side found, input px")
    ap.add_argument("--loop", action="store_true", help="also fly the closed loop (SAP, the first --sap-sizes)")
    ap.add_argument("--loop-only", action="store_true", help="fly the closed loop only (no sequence comparison)")
    ap.add_argument("--loop-seeds", type=int, default=8, help="worlds whose target starts in view (default 8)")
    ap.add_argument("--loop-frames", type=int, default=300)
    ap.add_argument("--reference-distance", type=float, default=5.0, help="--loop: servo reference distance (m)")
    ap.add_argument("--plot", help="write the IoU over the first sequence, every method, here")
    args = ap.parse_args()
    try:
        methods, onnx, label = _main_methods(args)
    except ValueError as e:
        ap.error(str(e))
    with tempfile.TemporaryDirectory(prefix="track_sap_") as tmp:
        if not args.truth and not args.model:
            sizes = sorted({m.imgsz for m in methods})
            if args.loop_only:
                sizes = [m.imgsz for m in methods if m.kind == "sap"][:1]
            t0 = time.perf_counter()
            onnx = export_models(args.weights, sizes, tmp)
            print(f"exported {len(onnx)} detectors in {time.perf_counter() - t0:.0f} s")
        if not args.loop_only:
            records, sequences = compare(args, methods, onnx, label)
            if args.plot:
                plot_iou(args.plot, {m: r[0] for m, r in records.items()}, sequences[0], label)
                print(f"\nwrote {args.plot}")
        if args.loop or args.loop_only:
            sap = next(m for m in methods if m.kind == "sap")
            run_loop(args, _loop_detector(args, onnx.get(sap.imgsz)), label)


def _loop_detector(args, onnx_path) -> Callable[[PursuitWorld, int], object]:
    if args.truth:
        return lambda world, seed: TruthBoxDetector(world, seed=seed)
    from uadlib.runtime import Detector

    detector = Detector(onnx_path, conf=args.conf, threads=args.threads)
    return lambda world, seed: detector


if __name__ == "__main__":
    main()
