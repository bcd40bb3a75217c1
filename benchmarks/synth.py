"""Synthetic-data throughput: scenes per second in one process, and the augmented loader on them.

    python benchmarks/synth.py [--imgsz 320] [--n 200]

Prints, for each generator, images/s in wall-clock time and in process CPU time (the CPU figure
is what a quiet machine's wall clock shows; on a shared machine the wall figure is lower), with
and without JPEG encoding, and the YOLODataset training pipeline's samples/s on a small written
set next to plain image decoding, all measured in this one run. The target is >= 50 images/s at
320 px for generation, and the default flight set written in under 45 s of CPU time.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import cv2
import numpy as np


def _rate(fn, n: int) -> tuple[float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    for i in range(n):
        fn(i)
    return n / (time.perf_counter() - wall), n / (time.process_time() - cpu)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--imgsz", type=int, default=320)
    parser.add_argument("--n", type=int, default=200, help="scenes per measurement")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)  # one process, one thread: the figure a data-loader worker sees
    from uadlib.data import YOLODataset
    from uadlib.data.synth import flight_scene, landing_scene, make_flight_dataset, make_uad_dataset, uad_scene

    print(f"synthetic scenes at {args.imgsz} px, {args.n} per row, one process, one OpenCV thread")
    print(f"{'generator':<28}{'wall img/s':>12}{'cpu img/s':>12}")
    for name, scene in (("uad_scene", uad_scene), ("landing_scene", landing_scene), ("flight_scene", flight_scene)):
        wall, cpu = _rate(lambda i, s=scene: s(np.random.default_rng(i), args.imgsz), args.n)
        print(f"{name:<28}{wall:>12.1f}{cpu:>12.1f}")

        def encoded(i, s=scene):
            img, _ = s(np.random.default_rng(i), args.imgsz)
            cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 92])

        wall, cpu = _rate(encoded, args.n)
        print(f"{name + ' + JPEG':<28}{wall:>12.1f}{cpu:>12.1f}")

    with tempfile.TemporaryDirectory() as tmp:
        cpu = time.process_time()
        make_flight_dataset(f"{tmp}/flight")
        print(f"default flight set (400 + 100 images, 320 px): {time.process_time() - cpu:.1f} s CPU (target < 45)")
        yaml_file = make_uad_dataset(f"{tmp}/uad", n_train=64, n_val=0, imgsz=args.imgsz, seed=0)
        files = sorted((yaml_file.parent / "images" / "train").glob("*.jpg"))
        ds = YOLODataset(files, imgsz=args.imgsz, augment=True, cache_labels=False, verbose=False)
        n = min(args.n, 4 * len(files))
        decode = _rate(lambda i: cv2.imread(str(files[i % len(files)])), n)
        sample = _rate(lambda i: ds[i % len(ds)], n)
        print(f"{'jpeg decode only':<28}{decode[0]:>12.1f}{decode[1]:>12.1f}")
        print(f"{'augmented sample (mosaic)':<28}{sample[0]:>12.1f}{sample[1]:>12.1f}")
        print(f"augmented sample / decode (cpu): {sample[1] / decode[1]:.3f} (a mosaic decodes 4 images)")


if __name__ == "__main__":
    main()
