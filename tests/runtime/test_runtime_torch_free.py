"""The deployment side runs a full inference, and uad-predict on an .onnx file, with torch unimportable."""

from __future__ import annotations

import subprocess
import sys

import cv2

CODE = """
import sys
sys.modules['torch'] = None  # any 'import torch' now raises ImportError
import numpy as np
from uadlib.runtime import Detector
onnx_file, image_dir, project = sys.argv[1:4]
det = Detector(onnx_file, threads=1).warmup()
img = np.full((120, 200, 3), 90, np.uint8)
res = det(img)
batch = det([img, img[:, :100]])
assert len(batch) == 2 and res.orig_shape == (120, 200) and res.timing.inference > 0
from uadlib.cli.predict import main
rc = main([image_dir, '--model', onnx_file, '--project', project, '--save-json', '--quiet', '--threads', '1'])
assert rc == 0, rc
loaded = [m for m, v in sys.modules.items() if v is not None and (m == 'torch' or m.startswith('torch.'))]
assert not loaded, loaded
print('torch-free OK', len(res))
"""


def test_inference_and_predict_never_import_torch(det_onnx, tmp_path, make_scene):
    images = tmp_path / "images"
    images.mkdir()
    cv2.imwrite(str(images / "a.jpg"), make_scene(200, 300, 0))
    proc = subprocess.run(
        [sys.executable, "-c", CODE, str(det_onnx), str(images), str(tmp_path / "runs")],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stderr
    assert "torch-free OK" in proc.stdout
    assert (tmp_path / "runs" / "exp" / "predictions.json").is_file()
    assert (tmp_path / "runs" / "exp" / "labels" / "a.txt").is_file()
