"""The committed reproduction files (docs/reproductions/<recipe>.{table,curves}.csv) keep their interface:
the curves' columns, one row per arm, seed and epoch, and a table row for every arm of the recipe."""

import csv
from pathlib import Path

import pytest

from uadlib.ablate.recipe import read_recipe

ROOT = Path(__file__).resolve().parents[2]
CURVES = sorted((ROOT / "docs" / "reproductions").glob("*.curves.csv"))


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_there_are_reproduction_files():
    assert CURVES


@pytest.mark.parametrize("curves", CURVES, ids=lambda p: p.name)
def test_curves_and_table_match_their_recipe(curves):
    name = curves.name.removesuffix(".curves.csv")
    recipe = read_recipe(ROOT / "recipes" / "ablate" / f"{name}.yaml")
    arms = [a.name for a in recipe.arms]
    with open(curves, newline="") as f:
        assert next(csv.reader(f)) == ["arm", "seed", "epoch", "mAP50", "mAP50-95"]
    epochs: dict[tuple[str, int], list[int]] = {}
    for row in _rows(curves):
        assert row["arm"] in arms and int(row["seed"]) in recipe.seeds
        assert 0.0 <= float(row["mAP50"]) <= 1.0 and 0.0 <= float(row["mAP50-95"]) <= float(row["mAP50"])
        epochs.setdefault((row["arm"], int(row["seed"])), []).append(int(row["epoch"]))
    for seen in epochs.values():  # every epoch once, in order
        assert seen == list(range(1, len(seen) + 1))
    table = _rows(curves.with_name(f"{name}.table.csv"))
    assert [r["arm"] for r in table] == arms
    for row in table:
        done = int(row["seeds"].split("/")[0])
        assert done == 0 or 0.0 < float(row["mAP50"]) <= 1.0
