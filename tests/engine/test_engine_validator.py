"""The validator: perfect predictions score 1, letterboxes are undone, ONNX and torch agree, uad-val writes."""

import json

import cv2
import numpy as np
import pytest
import torch

from uadlib import build_model
from uadlib.data import YOLODataset, build_dataloader
from uadlib.engine.validator import validate
from uadlib.export import detector_metadata, export_onnx
from uadlib.models import save_checkpoint

IMG = 96


def _write_dataset(root, task="detect"):
    """Three non-square images with known boxes (original pixels) and their label files."""
    (root / "images").mkdir(parents=True)
    (root / "labels").mkdir()
    rng = np.random.default_rng(0)
    truth = {}
    for k in range(3):
        h, w = 72, 96  # letterboxed to 96x96 with 12 px of padding top and bottom
        img = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
        cv2.imwrite(str(root / "images" / f"im{k}.png"), img)
        boxes = np.array([[10 + k, 8, 40 + k, 30], [50, 20, 90, 60 - k]], float)  # xyxy pixels
        cls = np.array([0, 1])
        truth[f"im{k}"] = (boxes, cls)
        with open(root / "labels" / f"im{k}.txt", "w") as f:
            for (x1, y1, x2, y2), c in zip(boxes, cls):
                if task == "obb":
                    corners = np.array([x1, y1, x2, y1, x2, y2, x1, y2]) / np.tile([w, h], 4)
                    values = corners
                else:
                    values = np.array([(x1 + x2) / 2 / w, (y1 + y2) / 2 / h, (x2 - x1) / w, (y2 - y1) / h])
                f.write(f"{c} " + " ".join(f"{v:.6f}" for v in values) + "\n")
    return sorted((root / "images").glob("*.png")), truth


class Oracle:
    """Returns each batch's ground truth as a detector's eval output (score 0.9 for the true class)."""

    def __init__(self, loader, nc, obb=False):
        self.outputs, self.nc, self.names, self.task = [], nc, [f"c{i}" for i in range(nc)], "obb" if obb else "detect"
        for batch in loader:
            b = batch["img"].shape[0]
            width = 4 + nc + (1 if obb else 0)
            out = torch.zeros(b, width, 8)
            for i in range(b):
                sel = batch["batch_idx"] == i
                boxes, cls = batch["bboxes"][sel], batch["cls"][sel].view(-1).long()
                n = len(boxes)
                out[i, :4, :n] = (boxes[:, :4] * IMG).T
                out[i, 4 + cls, torch.arange(n)] = 0.9
                if obb:
                    out[i, -1, :n] = boxes[:, 4]
            self.outputs.append(out)
        self.calls = 0

    def __call__(self, img):
        out = self.outputs[self.calls]
        self.calls += 1
        return out


@pytest.mark.parametrize("task", ["detect", "obb"])
def test_perfect_predictions_score_one_in_original_pixels(tmp_path, task):
    files, truth = _write_dataset(tmp_path / "ds", task)
    ds = YOLODataset(files, imgsz=IMG, task=task, augment=False, nc=2, verbose=False)
    loader = build_dataloader(ds, 2, workers=0, shuffle=False)
    oracle = Oracle(loader, 2, obb=task == "obb")
    r = validate(oracle, loader, save_dir=tmp_path / "val", save_json=True, verbose=False)
    # 0.995, not 1: the papers' AP integrates the envelope down to its (recall 1, precision 0) sentinel
    assert r["map50"] == pytest.approx(0.995) and r["map50_95"] == pytest.approx(0.995)
    assert r["mp"] == pytest.approx(1.0) and r["mr"] == pytest.approx(1.0) and r["n_images"] == 3
    preds = json.loads((tmp_path / "val" / "predictions.json").read_text())
    if task == "detect":  # boxes are back in the 96x72 originals
        got = sorted((p["image_id"], p["category_id"], *p["bbox"]) for p in preds)
        want = sorted(
            (k, int(c), b[0], b[1], b[2] - b[0], b[3] - b[1]) for k, (bs, cs) in truth.items() for b, c in zip(bs, cs)
        )
        for g, w in zip(got, want):
            assert g[:2] == w[:2] and np.allclose(g[2:], w[2:], atol=0.05)
    saved = json.loads((tmp_path / "val" / "metrics.json").read_text())
    assert saved["map50"] == pytest.approx(0.995) and "curves" not in saved


def test_shifted_predictions_lose_map50_95_but_keep_map50(tmp_path):
    files, _ = _write_dataset(tmp_path / "ds")
    ds = YOLODataset(files, imgsz=IMG, augment=False, nc=2, verbose=False)
    loader = build_dataloader(ds, 3, workers=0, shuffle=False)
    oracle = Oracle(loader, 2)
    for out in oracle.outputs:
        out[:, 0] += 3.0  # 3 px shift of ~30 px boxes: IoU ~0.8
    r = validate(oracle, loader, verbose=False)
    assert r["map50"] == pytest.approx(0.995) and 0.3 < r["map50_95"] < 0.9


def test_onnx_and_torch_validate_alike(tmp_path):
    files, _ = _write_dataset(tmp_path / "ds")
    ds = YOLODataset(files, imgsz=IMG, augment=False, nc=2, verbose=False)
    loader = build_dataloader(ds, 2, workers=0, shuffle=False)
    torch.manual_seed(0)
    model = build_model("yolov8n.yaml", nc=2).eval()
    with torch.no_grad():  # give the random model confident, varied outputs
        for conv in model.head.cv3:
            conv[-1].bias.fill_(0.0)
    path = export_onnx(model, torch.zeros(1, 3, IMG, IMG), tmp_path / "m.onnx", metadata=detector_metadata(model, IMG))
    from uadlib.engine.onnx_backend import OnnxDetector

    onnx_model = OnnxDetector(path)
    assert onnx_model.names == model.names and onnx_model.imgsz == (IMG, IMG)
    a = validate(model, loader, verbose=False)
    b = validate(onnx_model, loader, verbose=False)
    assert a["map50_95"] == pytest.approx(b["map50_95"], abs=1e-3)
    with pytest.raises(ValueError, match="exported for 96x96 input"):
        onnx_model(torch.zeros(1, 3, 64, 64))


def test_uad_val_cli_writes_metrics(tmp_path, capsys):
    from uadlib.cli.val import main

    files, _ = _write_dataset(tmp_path / "ds")
    (tmp_path / "data.yaml").write_text(f"path: {tmp_path / 'ds'}\ntrain: images\nval: images\nnames: [a, b]\n")
    ckpt = save_checkpoint(tmp_path / "w.pt", build_model("yolov8n.yaml", nc=2))
    rc = main(
        [
            str(ckpt),
            "--data",
            str(tmp_path / "data.yaml"),
            "--imgsz",
            str(IMG),
            "--batch",
            "2",
            "--workers",
            "0",
            "--project",
            str(tmp_path / "runs"),
            "--no-plots",
        ]
    )
    assert rc == 0
    assert (tmp_path / "runs" / "exp" / "metrics.json").exists()
    assert "mAP50" in capsys.readouterr().out
    assert main([str(tmp_path / "missing.pt")]) == 2
