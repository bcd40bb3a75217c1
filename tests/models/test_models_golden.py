"""The golden table: exact parameter counts and pinned GFLOPs of every zoo config."""

from pathlib import Path

import pytest
import yaml

from uadlib import build_model
from uadlib.models.zoo import locate, zoo_files
from uadlib.profile import count_flops_all, count_flops_conv_modules, count_params

GOLDEN = yaml.safe_load((Path(__file__).parent / "golden_counts.yaml").read_text())
ROWS = [(name, i, row) for name, rows in GOLDEN.items() for i, row in enumerate(rows)]
PARAMS = [pytest.param(name, row, id=f"{name}-nc{row['nc']}") for name, _, row in ROWS]
# the GFLOPs counts (traced forwards at 640, ~3 s each) of the papers' models' first rows run by default;
# the comparison zoo's and the other class counts run under -m slow (every parameter count runs by default)
PAPERS = {"yolov8n.yaml", "yolov8n-obb.yaml", "yolov5s.yaml", "uad-yolov8-v4.yaml", "yolov8n-obb-cbam.yaml"}
GFLOPS = [
    pytest.param(name, row, marks=[pytest.mark.slow] if i or name not in PAPERS else [], id=f"{name}-nc{row['nc']}")
    for name, i, row in ROWS
    if "gflops_conv" in row or "reference_gflops" in row
]


def test_every_zoo_config_is_in_the_golden_table():
    covered = {locate(name)[0].name for name in GOLDEN}
    assert set(zoo_files()) - covered == set()


@pytest.mark.parametrize(("name", "row"), PARAMS)
def test_golden_params(name, row):
    assert count_params(build_model(name, nc=row["nc"])) == row["params"]


@pytest.mark.parametrize(("name", "row"), GFLOPS)
def test_golden_gflops(name, row):
    model = build_model(name, nc=row["nc"]).eval()
    if "gflops_conv" in row:
        assert count_flops_conv_modules(model) == pytest.approx(row["gflops_conv"], rel=5e-3)
        assert count_flops_all(model.fuse())["gflops"] == pytest.approx(row["gflops"], rel=5e-3)
    if "reference_gflops" in row:  # the reference counter's figure (MODELS.md), within 2 %
        assert count_flops_conv_modules(model) == pytest.approx(row["reference_gflops"], rel=0.02)
