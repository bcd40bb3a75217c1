"""The golden table: exact parameter counts and pinned GFLOPs of every zoo config."""

from pathlib import Path

import pytest
import yaml

from uadlib import build_model
from uadlib.models.zoo import locate, zoo_files
from uadlib.profile import count_flops_all, count_flops_conv_modules, count_params

GOLDEN = yaml.safe_load((Path(__file__).parent / "golden_counts.yaml").read_text())
CASES = [(name, row) for name, rows in GOLDEN.items() for row in rows]


def test_every_zoo_config_is_in_the_golden_table():
    covered = {locate(name)[0].name for name in GOLDEN}
    assert set(zoo_files()) - covered == set()


@pytest.mark.parametrize(("name", "row"), CASES, ids=[f"{n}-nc{r['nc']}" for n, r in CASES])
def test_golden_counts(name, row):
    model = build_model(name, nc=row["nc"]).eval()
    assert count_params(model) == row["params"]
    if "gflops_conv" in row:
        assert count_flops_conv_modules(model) == pytest.approx(row["gflops_conv"], rel=5e-3)
        assert count_flops_all(model.fuse())["gflops"] == pytest.approx(row["gflops"], rel=5e-3)
    if "reference_gflops" in row:  # the reference counter's figure (MODELS.md), within 2 %
        assert count_flops_conv_modules(model) == pytest.approx(row["reference_gflops"], rel=0.02)
