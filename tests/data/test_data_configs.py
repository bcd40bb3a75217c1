"""configs/data/*.yaml: valid schema, clear errors while the data is absent, synthetic specs."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from uadlib.data import DatasetYAMLError, load_dataset_yaml
from uadlib.data.dataset_yaml import _names, expand_path
from uadlib.data.synth import default_root
from uadlib.data.synth.writer import _MAKERS, _full_spec

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs" / "data").glob("*.yaml"))


def test_configs_exist():
    names = {p.stem for p in CONFIGS}
    assert {
        "uad",
        "uad-obstacle",
        "dronevehicle",
        "kitti",
        "pursuit-uav",
        "landing",
        "synth-uad",
        "synth-landing",
    } <= names


@pytest.mark.parametrize("cfg", CONFIGS, ids=lambda p: p.stem)
def test_config_schema(cfg):
    d = yaml.safe_load(cfg.read_text())
    names = _names(d["names"], cfg)
    assert d.get("train") and d.get("val") and d.get("path")
    assert d.get("task", "detect") in ("detect", "obb")
    if "synth" not in d:  # real data sets: absent here, and the error says where and which key
        if (cfg.parent / d["path"]).exists():
            pytest.skip("the data set is present on this machine")
        with pytest.raises(DatasetYAMLError, match="key 'train'"):
            load_dataset_yaml(cfg)
        return
    spec = d["synth"]
    assert (spec["kind"] == "landing") == (d.get("task") == "obb")
    merged = spec.get("merge_classes", False)
    assert len(names) == (1 if merged or spec["kind"] == "pursuit" else 4 if spec["kind"] in ("uad", "flight") else 2)


@pytest.mark.parametrize(
    "stem, kind",
    [("synth-uad", "uad"), ("synth-landing", "landing"), ("synth-flight", "flight"), ("synth-pursuit", "pursuit")],
)
def test_synth_configs_match_the_default_dataset(stem, kind, monkeypatch, tmp_path):
    """The config and default_dataset(kind) describe the same set in the same place (one cache), with
    and without $UADLIB_DATA."""
    monkeypatch.delenv("UADLIB_DATA", raising=False)
    d = yaml.safe_load(next(p for p in CONFIGS if p.stem == stem).read_text())
    maker = _MAKERS[kind]
    assert _full_spec(maker, kind, {k: v for k, v in d["synth"].items() if k != "kind"}) == _full_spec(maker, kind, {})
    assert expand_path(d["path"]) == default_root(kind) == Path.home() / ".cache" / "uadlib" / f"synth-{kind}"
    monkeypatch.setenv("UADLIB_DATA", str(tmp_path))
    assert expand_path(d["path"]) == default_root(kind) == tmp_path / f"synth-{kind}"
