"""Render the example images of docs/data.md from the synthetic generators and the loader.

    python datasets/render_examples.py [--out docs/img]

Writes ``data_synth_uad.jpg`` and ``data_synth_landing.jpg`` (scenes with their labels
drawn) and ``data_train_mosaic.jpg`` (training samples after mosaic and the other
augmentations, as the trainer receives them).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import cv2
import numpy as np

UAD_COLOURS = [(0, 0, 255), (0, 200, 0), (255, 80, 0), (0, 220, 255)]  # pole, tree, car, person (BGR)
LANDING_COLOURS = [(0, 0, 255), (0, 255, 0)]  # vehicle, mark


def _grid(tiles: list[np.ndarray], cols: int) -> np.ndarray:
    rows = [np.hstack(tiles[i : i + cols]) for i in range(0, len(tiles), cols)]
    return np.vstack(rows)


def _draw_xywh(img: np.ndarray, labels: np.ndarray) -> np.ndarray:
    out, (h, w) = img.copy(), img.shape[:2]
    for c, x, y, bw, bh in labels:
        p1 = (int((x - bw / 2) * w), int((y - bh / 2) * h))
        p2 = (int((x + bw / 2) * w), int((y + bh / 2) * h))
        cv2.rectangle(out, p1, p2, UAD_COLOURS[int(c) % 4], 1)
    return out


def _draw_corners(img: np.ndarray, labels: np.ndarray) -> np.ndarray:
    out, (h, w) = img.copy(), img.shape[:2]
    for row in labels:
        pts = np.round(row[1:].reshape(4, 2) * [w, h]).astype(np.int32)
        cv2.polylines(out, [pts], True, LANDING_COLOURS[int(row[0]) % 2], 1, cv2.LINE_AA)
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/img")
    args = parser.parse_args(argv)
    from uadlib.data import YOLODataset, load_dataset_yaml
    from uadlib.data.synth import landing_scene, make_uad_dataset, uad_scene

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    quality = [cv2.IMWRITE_JPEG_QUALITY, 88]
    tiles = [_draw_xywh(*uad_scene(np.random.default_rng(i), 320)) for i in range(8)]
    cv2.imwrite(str(out / "data_synth_uad.jpg"), _grid(tiles, 4), quality)
    tiles = [_draw_corners(*landing_scene(np.random.default_rng(i), 320)) for i in range(8)]
    cv2.imwrite(str(out / "data_synth_landing.jpg"), _grid(tiles, 4), quality)
    with tempfile.TemporaryDirectory() as tmp:
        d = load_dataset_yaml(make_uad_dataset(Path(tmp) / "uad", n_train=16, n_val=0, imgsz=320))
        ds = YOLODataset(d["train"], imgsz=320, augment=True, cache_labels=False, verbose=False, seed=1)
        tiles = []
        for i in range(8):
            s = ds[i]
            img = np.ascontiguousarray(s["img"].numpy().transpose(1, 2, 0)[..., ::-1])
            lab = np.concatenate((s["cls"].numpy(), s["bboxes"].numpy()), 1)
            tiles.append(_draw_xywh(img, lab))
        cv2.imwrite(str(out / "data_train_mosaic.jpg"), _grid(tiles, 4), quality)
    print(f"wrote example images to {out}")


if __name__ == "__main__":
    main()
