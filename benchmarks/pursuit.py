"""The pursuit world's numbers and picture: target size against range, range coverage, rendering cost.

    python benchmarks/pursuit.py [--sequences 16] [--frames 150] [--figure docs/img/pursuit-frames.jpg] [--dataset]

Prints, for ``--sequences`` scripted sequences of ``--frames`` frames at 640x480 (70 degrees across):
the share of frames with the target nearer than 5 m and in view, the range's minimum and maximum per
sequence, and the median box width and height by range band (from the renderer's boxes, no images
needed); then the wall and process CPU seconds of one 640x480 frame, one 320x240 frame and one
dataset image (``pursuit_scene`` at 320, half crops), measured side by side in this run. Writes the
mosaic of the nearest and farthest frames of the first four sequences that keep the target in view,
with their boxes (each far target also shown enlarged), to ``--figure``.
With ``--dataset``, also writes the default detector set (400 + 100 images at 320) to a temporary
folder and prints its wall and CPU time and the percentiles of its label sizes.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

BANDS = ((1.0, 2.0), (2.0, 5.0), (5.0, 8.0), (8.0, 12.5))


def _truth(seed: int, frames: int):
    from uadlib.worlds.pursuit import PursuitWorld

    world = PursuitWorld(seed, follower="scripted")
    d, boxes = np.empty(frames), np.full((frames, 4), np.nan)
    for k in range(frames):
        world.seek(k)
        d[k] = world.target_distance()
        box = world.target_box()
        if box is not None:
            boxes[k] = box
    return d, boxes


def _timed(fn, n: int) -> tuple[float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - wall) / n, (time.process_time() - cpu) / n


def _tile(seed: int, frame: int, label: str) -> np.ndarray:
    from uadlib.worlds.pursuit import PursuitWorld

    world = PursuitWorld(seed, follower="scripted")
    world.seek(frame)
    img, box, dist = world.render(), world.target_box(), world.target_distance()
    big = img.copy()
    if box is not None:
        x1, y1, x2, y2 = box
        cv2.rectangle(big, (int(x1) - 2, int(y1) - 2), (int(np.ceil(x2)) + 1, int(np.ceil(y2)) + 1), (0, 0, 255), 2)
    tile = cv2.resize(big, (320, 240), interpolation=cv2.INTER_AREA)
    if box is not None and box[2] - box[0] < 40:  # far: an enlarged inset of the unmarked frame
        cx, cy = int((box[0] + box[2]) / 2), int((box[1] + box[3]) / 2)
        x0, y0 = int(np.clip(cx - 24, 0, 640 - 48)), int(np.clip(cy - 18, 0, 480 - 36))
        inset = cv2.resize(img[y0 : y0 + 36, x0 : x0 + 48], (144, 108), interpolation=cv2.INTER_NEAREST)
        tile[4:112, 320 - 148 : 320 - 4] = inset
        cv2.rectangle(tile, (320 - 149, 3), (320 - 4, 112), (255, 255, 255), 1)
    size = "" if box is None else f", box {box[2] - box[0]:.0f}x{box[3] - box[1]:.0f} px"
    cv2.putText(tile, f"{label}: {dist:.1f} m{size}", (6, 232), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1)
    return tile


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", type=int, default=16)
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--figure", default="docs/img/pursuit-frames.jpg")
    parser.add_argument("--dataset", action="store_true", help="also time the default detector dataset")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    from uadlib.data.synth import pursuit_scene
    from uadlib.worlds.pursuit import PursuitWorld

    truths = [_truth(seed, args.frames) for seed in range(args.sequences)]
    d = np.concatenate([t[0] for t in truths])
    boxes = np.concatenate([t[1] for t in truths])
    seen = ~np.isnan(boxes[:, 0])
    print(f"{args.sequences} scripted sequences x {args.frames} frames, 640x480, 70 deg horizontal view")
    print(f"frames nearer than 5 m: {np.mean(d <= 5):.3f}; target in view: {seen.mean():.3f}")
    lo, hi = [t[0].min() for t in truths], [t[0].max() for t in truths]
    print(f"per-sequence range: min {min(lo):.2f}-{max(lo):.2f} m, max {min(hi):.2f}-{max(hi):.2f} m")
    print(f"{'range band (m)':<16}{'frames':>8}{'median w px':>13}{'median h px':>13}")
    wh = boxes[:, 2:] - boxes[:, :2]
    for a, b in BANDS:
        band = seen & (d >= a) & (d < b)
        if band.any():
            w, h = np.median(wh[band], axis=0)
            print(f"{f'{a:g}-{b:g}':<16}{int(band.sum()):>8}{w:>13.1f}{h:>13.1f}")

    world_640, world_320 = PursuitWorld(0, follower="scripted"), PursuitWorld(0, (320, 240), follower="scripted")
    world_640.render()  # builds the texture pyramid once

    def frame(world):
        def run(i):
            world.seek(i + 1)
            world.render()

        return run

    rows = [
        ("640x480 frame", _timed(frame(world_640), 10)),
        ("320x240 frame", _timed(frame(world_320), 10)),
        ("dataset image (320)", _timed(lambda i: pursuit_scene(np.random.default_rng(i), 320), 10)),
    ]
    print(f"{'render':<24}{'wall s':>10}{'cpu s':>10}")
    for name, (wall, cpu) in rows:
        print(f"{name:<24}{wall:>10.3f}{cpu:>10.3f}")
    print(f"320x240 / 640x480 frame cost (cpu): {rows[1][1][1] / rows[0][1][1]:.2f}")

    picks = []
    steady = [seed for seed, (_, b) in enumerate(truths) if not np.isnan(b[:, 0]).any()][:4]  # always in view
    for seed in steady:
        dist = truths[seed][0]
        picks += [(seed, int(np.argmin(dist)), "near"), (seed, int(np.argmax(dist)), "far")]
    tiles = [_tile(seed, k, label) for seed, k, label in picks]
    mosaic = np.vstack([np.hstack(tiles[i : i + 4]) for i in range(0, len(tiles), 4)])
    Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(args.figure, mosaic, [cv2.IMWRITE_JPEG_QUALITY, 85])
    print(f"wrote {args.figure} ({mosaic.shape[1]}x{mosaic.shape[0]})")
    if args.dataset:
        _dataset()


def _dataset() -> None:
    from uadlib.data.synth import make_pursuit_dataset

    with tempfile.TemporaryDirectory() as tmp:
        wall, cpu = time.perf_counter(), time.process_time()
        yaml_file = make_pursuit_dataset(Path(tmp) / "set")
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        rows = [p.read_text().split() for p in sorted((yaml_file.parent / "labels").rglob("*.txt"))]
    sizes = np.array([[float(r[3]) * 320, float(r[4]) * 240] for r in rows if r])
    print(f"default dataset (400 + 100 at 320x240): wall {wall:.1f} s, cpu {cpu:.1f} s; {len(rows) - len(sizes)} empty")
    q = (5, 25, 50, 75, 95)
    print(f"label width px at percentiles {q}: {np.percentile(sizes[:, 0], q).round(1).tolist()}")
    print(f"label height px at percentiles {q}: {np.percentile(sizes[:, 1], q).round(1).tolist()}")
    print(f"labels under 8 px wide: {np.mean(sizes[:, 0] < 8):.3f}; over 64 px wide: {np.mean(sizes[:, 0] > 64):.3f}")


if __name__ == "__main__":
    main()
