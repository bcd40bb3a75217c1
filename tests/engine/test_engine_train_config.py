"""The training config: paper defaults, overrides parsed as YAML scalars, unknown keys with suggestions."""

from pathlib import Path

import pytest
import yaml

from uadlib.engine.config import (
    DEFAULTS,
    TrainConfigError,
    dump_config,
    parse_overrides,
    read_config_file,
    resolve_config,
)
from uadlib.engine.criterion import build_criterion, loss_class
from uadlib.losses import AnchorLoss, DetectionLoss, OBBLoss, v5_scaled_gains
from uadlib.models import build_model


def test_defaults_are_paper_000_section_4_2_1():
    cfg = resolve_config()
    assert cfg["optimizer"] == "SGD"
    assert cfg["lr0"] == 0.01
    assert cfg["momentum"] == 0.937
    assert cfg["weight_decay"] == 0.0005
    assert cfg["batch"] == 8
    assert cfg["epochs"] == 300
    assert cfg["imgsz"] == 640
    assert cfg["data"] is None  # the synthetic UAD set


def test_overrides_are_yaml_scalars():
    got = parse_overrides(["lr0=1e-3", "cos_lr=true", "weights=null", "name=run7", "device=0", "balance=[4, 1, 0.4]"])
    assert got == {"lr0": 1e-3, "cos_lr": True, "weights": None, "name": "run7", "device": 0, "balance": [4, 1, 0.4]}
    cfg = resolve_config(None, ["lr0=1e-3", "device=0", "epochs=5"])
    assert cfg["lr0"] == 1e-3 and cfg["device"] == "0" and cfg["epochs"] == 5 and isinstance(cfg["epochs"], int)


@pytest.mark.parametrize("where", ["dict", "override", "cli"])
def test_unknown_key_suggests_the_close_match(where):
    with pytest.raises(TrainConfigError, match=r"unknown key 'lr'; did you mean .*'lr0'"):
        if where == "dict":
            resolve_config({"lr": 0.1})
        elif where == "override":
            resolve_config(None, {"lr": 0.1})
        else:
            resolve_config(None, ["lr=0.1"])


def test_unknown_key_in_a_recipe_names_the_file(tmp_path):
    recipe = tmp_path / "r.yaml"
    recipe.write_text("epochs: 3\nmomentun: 0.9\n")
    with pytest.raises(TrainConfigError, match=r"r\.yaml: unknown key 'momentun'.*'momentum'"):
        resolve_config(recipe)


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("epochs", 0, "expected an integer >= 1"),
        ("epochs", 2.5, "expected an integer"),
        ("lr0", 0.0, "expected a number > 0"),
        ("lr0", "fast", "expected a number"),
        ("optimizer", "AdamWW", "did you mean 'AdamW'"),
        ("cos_lr", "yes please", "expected true or false"),
        ("mosaic", -1, "expected a number >= 0"),
    ],
)
def test_bad_values_are_rejected_with_the_key(key, value, message):
    with pytest.raises(TrainConfigError, match=rf"key '{key}'.*{message}"):
        resolve_config({key: value})


def test_recipe_paths_fall_back_to_the_recipe_folder(tmp_path, monkeypatch):
    (tmp_path / "data.yaml").write_text("names: [a]\ntrain: x\n")
    recipe = tmp_path / "sub" / "r.yaml"
    recipe.parent.mkdir()
    recipe.write_text(yaml.safe_dump({"data": "../data.yaml", "epochs": 2}))
    monkeypatch.chdir(tmp_path / "sub" / "..")  # the working directory is not the recipe's folder
    cfg = resolve_config(recipe, {"batch": 4})
    assert Path(cfg["data"]).resolve() == (tmp_path / "data.yaml").resolve()
    assert cfg["epochs"] == 2 and cfg["batch"] == 4


def test_dump_round_trips_every_key():
    cfg = resolve_config(None, {"lr0": 0.02})
    back = yaml.safe_load(dump_config(cfg))
    assert list(back) == list(DEFAULTS)
    assert back == cfg


def test_the_loss_follows_the_head():
    v8 = build_model("yolov8n.yaml", nc=2)
    obb = build_model("yolov8n-obb.yaml", nc=2)
    v5 = build_model("yolov5n.yaml", nc=3)
    assert loss_class(v8) is DetectionLoss and loss_class(obb) is OBBLoss and loss_class(v5) is AnchorLoss
    cfg = resolve_config(None, {"imgsz": 320, "box": 0.05, "iou_type": "efficiciou"})
    crit = build_criterion(v5, cfg)
    want = v5_scaled_gains(3, 3, 320, box=0.05, obj=1.0, cls=0.5)
    assert crit.hyp["box"] == pytest.approx(want["box"]) and crit.hyp["obj"] == pytest.approx(want["obj"])
    assert crit.hyp["iou_type"] == "efficiciou"
    crit8 = build_criterion(v8, resolve_config(None, {"box": 5.0}))
    assert crit8.hyp["box"] == 5.0 and crit8.hyp["dfl"] == DetectionLoss.DEFAULTS["dfl"]
    with pytest.raises(ValueError, match=r"\['obj'\] do not apply to DetectionLoss"):
        build_criterion(v8, resolve_config(None, {"obj": 1.0}))


def test_shipped_recipes_resolve_by_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no recipes/ folder here: the name resolves to the installed recipe
    by_name, bare = read_config_file("quickstart.yaml"), read_config_file("quickstart")
    assert by_name == bare and by_name["name"] == "quickstart" and by_name["weights"] == "uad-yolov8-flight.pt"
    (tmp_path / "quickstart.yaml").write_text("epochs: 7\n")
    assert read_config_file("quickstart.yaml") == {"epochs": 7}  # a local file wins over the shipped one


def test_unknown_recipe_name_suggests_the_shipped_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(
        TrainConfigError,
        match=r"quikstart.yaml is neither a file nor a shipped recipe; did you mean "
        r"quickstart.yaml\?",
    ):
        read_config_file("quikstart.yaml")
