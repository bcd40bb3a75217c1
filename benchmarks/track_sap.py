"""Search area proposal vs full-frame detection on pursuit sequences (paper 001, Sec. 2.2), same detector.

Prints, as markdown, split by target distance (<= 5 m, > 5 m): mean IoU (a lost frame counts 0),
success rates (IoU > 0.5, > 0.7), detection recall (frames where the tracker's detector found the
target, IoU >= 0.5 with the truth, over the frames where the target is in view) and the trackers'
frames per second (tracking only, rendering excluded), SAP and full-frame side by side in one run.
With ``--loop`` it also flies the closed pursuit loop (servo, Eqs. 4-7) and prints its measures.
``--plot`` writes the IoU over one sequence with and without SAP.

    python benchmarks/track_sap.py --model runs/train/pursuit/weights/best.onnx [--seeds 4] [--frames 150]
    python benchmarks/track_sap.py --truth [--loop] [--plot docs/img/track_sap_iou.png]

``--truth`` replaces the detector by the ground-truth stand-in of :mod:`uadlib.sim.pursuit.loop`
(true boxes, jitter, misses, a resolution limit in detector-input pixels): its numbers describe the
tracker and the loop, not a trained detector. ``--sequences DIR`` reads sequences written by
``uad-synth pursuit`` instead of rendering them.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from uadlib.sim.pursuit.loop import TruthBoxDetector, iou_xyxy, simulate_pursuit
from uadlib.track import FullFrameTracker, SearchAreaConfig, SearchAreaTracker, ServoConfig
from uadlib.worlds.pursuit.world import PursuitWorld

SPLITS = (("<= 5 m", lambda d: d <= 5.0), ("> 5 m", lambda d: d > 5.0))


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


def _detector(args, truth: SequenceTruth | None):
    if truth is not None:
        return TruthBoxDetector(truth, recall=0.95, jitter=0.05, min_input_px=args.min_input_px, input_size=640)
    from uadlib.runtime import Detector

    return Detector(args.model, conf=args.conf, threads=args.threads)


def track_sequence(tracker, seq, truth: SequenceTruth | None) -> dict:
    """Run one tracker over one sequence: per-frame boxes, detection flags and the tracking time."""
    n = len(seq)
    boxes, detected = np.full((n, 4), np.nan), np.zeros(n, bool)
    first = seq.boxes[0]
    tracker.reset(first if np.isfinite(first).all() else None)
    seconds = 0.0
    for t in range(n):
        if truth is not None:
            truth.index = t
        t0 = time.perf_counter()
        state = tracker.update(seq.frames[t])
        seconds += time.perf_counter() - t0
        if not state.lost:
            boxes[t] = state.xyxy
        detected[t] = tracker.last_detected
    return {"boxes": boxes, "detected": detected, "seconds": seconds}


def measures(records: list[dict], sequences: list) -> dict:
    """Per split: mean IoU, success > 0.5 / > 0.7, recall, frames; and frames per second overall."""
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
    frames = sum(len(s) for s in sequences)
    out["fps"] = frames / max(sum(r["seconds"] for r in records), 1e-9)
    return out


def print_table(results: dict[str, dict], label: str) -> None:
    print(f"\n### SAP vs full-frame detection ({label})\n")
    print("| distance | method | frames | mean IoU | success IoU>0.5 | success IoU>0.7 | detection recall |")
    print("|---|---|---|---|---|---|---|")
    for split, _ in SPLITS:
        for method, m in results.items():
            r = m[split]
            print(
                f"| {split} | {method} | {r['frames']} | {r['iou']:.3f} | {r['s50']:.3f} | {r['s70']:.3f} "
                f"| {r['recall']:.3f} |"
            )
    fps = {k: v["fps"] for k, v in results.items()}
    print("\nframes per second (tracking only): " + ", ".join(f"{k} {v:.1f}" for k, v in fps.items()))
    if "full" in fps and "sap" in fps:
        print(f"SAP / full-frame speed ratio: {fps['sap'] / fps['full']:.2f}")


def run_loop(args) -> None:
    """The closed loop with the ground-truth stand-in or ``--model``: centred share while locked, losses, IoU."""
    label = "ground-truth stand-in detector" if args.truth else f"detector {os.path.basename(args.model)}"
    print(f"\n### Closed pursuit loop ({label}, {args.loop_frames} frames per seed)\n")
    print("| seed | locked | centred while locked | losses of lock | mean IoU | distance (m) |")
    print("|---|---|---|---|---|---|")
    rows, seed = [], -1
    while len(rows) < args.loop_seeds:
        seed += 1
        world = PursuitWorld(seed, tuple(args.size))
        if world.target_box() is None:  # the target starts out of view: the loop has nothing to lock onto
            continue
        detector = TruthBoxDetector(world, seed=seed) if args.truth else _detector(args, None)
        tracker = SearchAreaTracker(detector, SearchAreaConfig())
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
    ax.legend(loc="lower left")
    ax.set_title(f"IoU over sequence {seq.name} ({label})")
    fig.tight_layout()
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", help="ONNX detector trained on the pursuit set")
    ap.add_argument("--truth", action="store_true", help="the ground-truth stand-in instead of --model")
    ap.add_argument("--sequences", help="a folder of sequences written by uad-synth pursuit")
    ap.add_argument("--seeds", type=int, default=4, help="sequences (default 4)")
    ap.add_argument("--frames", type=int, default=150, help="frames per rendered sequence (default 150)")
    ap.add_argument("--size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    ap.add_argument("--conf", type=float, default=0.25)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--min-input-px", type=float, default=8.0, help="--truth: smallest side found, input px")
    ap.add_argument("--loop", action="store_true", help="also fly the closed loop (with the same detector)")
    ap.add_argument("--loop-only", action="store_true", help="fly the closed loop only (no sequence comparison)")
    ap.add_argument("--loop-seeds", type=int, default=8, help="worlds whose target starts in view (default 8)")
    ap.add_argument("--loop-frames", type=int, default=300)
    ap.add_argument("--reference-distance", type=float, default=5.0, help="--loop: servo reference distance (m)")
    ap.add_argument("--plot", help="write the IoU over the first sequence with and without SAP here")
    args = ap.parse_args()
    if bool(args.model) == bool(args.truth):
        ap.error("give --model X.onnx or --truth")
    if args.loop_only:
        run_loop(args)
        return
    sequences = _sequences(args)
    results, per_seq = {}, {}
    for method, cls in (("full", FullFrameTracker), ("sap", SearchAreaTracker)):
        records = []
        for seq in sequences:
            truth = SequenceTruth(seq.boxes) if args.truth else None
            records.append(track_sequence(cls(_detector(args, truth), SearchAreaConfig()), seq, truth))
        results[method], per_seq[method] = measures(records, sequences), records[0]
    label = "ground-truth stand-in detector" if args.truth else f"detector {os.path.basename(args.model)}"
    print_table(results, f"{label}; {len(sequences)} sequences of {sum(len(s) for s in sequences)} frames")
    if args.plot:
        plot_iou(args.plot, per_seq, sequences[0], label)
        print(f"\nwrote {args.plot}")
    if args.loop:
        run_loop(args)


if __name__ == "__main__":
    main()
