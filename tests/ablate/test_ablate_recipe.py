"""Recipe parsing: precedence of the keys, model-key edits, one-line errors naming the file and the key,
and the shipped recipes."""

import pytest
import yaml

from uadlib.ablate import RecipeError, parse_recipe, read_recipe
from uadlib.ablate.plan import (
    Settings,
    apply_settings,
    arm_config,
    differences,
    fingerprint,
    make_settings,
    results_dir,
)
from uadlib.core.resources import shipped_file, shipped_names
from uadlib.models.zoo import locate

from .conftest import micro_recipe, write_recipe

ARMS = [
    {"name": "base", "model": "yolov8.yaml"},
    {
        "name": "eiou-gelu",
        "model": "yolov8.yaml",
        "overrides": {"iou_type": "eiou", "activation": "gelu", "lr0": "1e-3"},
    },
    {"name": "no-act", "model": "yolov5s-cbamc3-gelu.yaml", "overrides": {"activation": None}},
]


def test_precedence_and_model_keys(tmp_path):
    recipe = read_recipe(write_recipe(tmp_path, micro_recipe(tmp_path / "d.yaml", ARMS, seeds=[3, 5])))
    base, arm, no_act = recipe.arms
    cfg = arm_config(recipe, base, 5, Settings())
    assert cfg["seed"] == 5 and cfg["epochs"] == 1 and cfg["imgsz"] == 64
    assert cfg["verbose"] is False and cfg["plots"] is False  # the runner reports, not the trainer
    assert cfg["model"]["scale"] == "t" and "activation" not in cfg["model"]  # the recipe's model keys, every arm
    cfg = arm_config(recipe, arm, 3, Settings())
    assert cfg["iou_type"] == "eiou" and cfg["lr0"] == 1e-3  # '1e-3' (a string to YAML 1.1) is a number
    assert cfg["model"]["activation"] == "gelu"
    assert arm_config(recipe, no_act, 3, Settings())["model"].get("activation") is None  # null: the default
    # --paper-data, then --quick, then --set, each on top
    quick = arm_config(recipe, arm, 3, make_settings(recipe, quick=True, overrides=["epochs=3"]))
    assert quick["epochs"] == 3 and quick["iou_type"] == "eiou"
    paper = arm_config(recipe, base, 3, Settings(paper_data=True))
    assert paper["data"] == "uad-obstacle.yaml"


def test_fingerprint_and_folders(tmp_path):
    recipe = parse_recipe(micro_recipe(tmp_path, ARMS), where="r.yaml")
    cfg = arm_config(recipe, recipe.arms[0], 0, Settings())
    assert fingerprint(cfg) == fingerprint({**cfg, "threads": 7, "device": "cpu", "project": "x"})  # run keys
    assert fingerprint(cfg) != fingerprint({**cfg, "epochs": 2})
    assert differences(cfg, {**cfg, "epochs": 2}) == ["epochs: 1 -> 2"]
    assert results_dir(recipe, Settings()).as_posix() == "runs/ablate/micro"
    assert results_dir(recipe, make_settings(recipe, True, True, ["epochs=3"])).name == "micro-quick-paper-epochs3"


def test_seeds_replace_the_recipes(tmp_path):
    recipe = parse_recipe(micro_recipe(tmp_path, ARMS, seeds=[0, 1, 2]), where="r.yaml")
    assert apply_settings(recipe, make_settings(recipe)).seeds == (0, 1, 2)
    for given, seeds, folder in [
        (1, (0,), "micro-seeds1"),
        ("2", (0, 1), "micro-seeds2"),
        ("4,7", (4, 7), "micro-seeds4.7"),
    ]:
        settings = make_settings(recipe, seeds=given)
        assert apply_settings(recipe, settings).seeds == seeds
        assert results_dir(recipe, settings).name == folder  # each set of seeds gets its own folder
    assert apply_settings(recipe, make_settings(recipe, quick=True, seeds="4,7")).seeds == (4,)  # --quick: the first
    for bad in ["0", "x", "1,1", "-2", "3,"]:
        with pytest.raises(RecipeError, match="--seeds"):
            make_settings(recipe, seeds=bad)


BAD = [
    ({"armz": []}, "unknown key 'armz'; did you mean 'arms'?"),
    ({"arms": []}, "key 'arms': expected a non-empty list"),
    ({"arms": [{"model": "yolov8n.yaml"}]}, "arms[0]: key 'name' is missing"),
    ({"arms": [{"name": "a"}, {"name": "a"}]}, "arms[1]: key 'name': 'a' is used twice"),
    ({"arms": [{"name": "a/b"}]}, "arms[0]: key 'name': 'a/b' is not a folder name"),
    ({"arms": [{"name": "a", "override": {}}]}, "arms[0]: unknown key 'override'; did you mean 'overrides'?"),
    ({"arms": [{"name": "a", "overrides": {"iou_typ": "eiou"}}]}, "overrides: unknown key 'iou_typ'; did you mean"),
    ({"arms": [{"name": "a", "overrides": {"lr0": -1}}]}, "(a): overrides: key 'lr0': expected a number > 0"),
    ({"arms": [{"name": "a"}], "seeds": [0, 0]}, "key 'seeds': expected a count or a list of distinct"),
    ({"arms": [{"name": "a"}], "columns": ["mAP5O"]}, "unknown column 'mAP5O'; did you mean 'mAP50'"),
    ({"arms": [{"name": "a"}], "profile": {"threads": 0}}, "key 'profile.threads': expected an integer >= 1"),
    ({"arms": [{"name": "a"}], "quick": {"activation": "gelu"}}, "quick: key 'activation': only training keys"),
    ({"arms": [{"name": "a"}], "train": {"epochs": "many"}}, "train: key 'epochs': expected an integer"),
    ({"arms": [{"name": "a"}], "split": "dev"}, "key 'split': expected train, val or test"),
    ({"arms": [{"name": "a"}], "protocol": "voc"}, "key 'protocol': expected yolo or coco, got 'voc'"),
]


@pytest.mark.parametrize(("data", "message"), BAD)
def test_bad_recipes_one_line(tmp_path, data, message):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(RecipeError) as err:
        read_recipe(path)
    text = str(err.value)
    assert message in text and str(path) in text and "\n" not in text


def test_bad_files(tmp_path):
    with pytest.raises(RecipeError, match="neither a file nor a shipped recipe; did you mean paper000-table3.yaml"):
        read_recipe("paper000-tabel3.yaml")
    (tmp_path / "b.yaml").write_text("arms: [\n")
    with pytest.raises(RecipeError, match="b.yaml: not valid YAML"):
        read_recipe(tmp_path / "b.yaml")
    (tmp_path / "e.yaml").write_text("")
    with pytest.raises(RecipeError, match="e.yaml: expected a mapping"):
        read_recipe(tmp_path / "e.yaml")
    recipe = parse_recipe(micro_recipe(tmp_path, ARMS), where="r.yaml")
    with pytest.raises(RecipeError, match="no arm 'bse'; did you mean 'base'"):
        recipe.arm("bse")
    with pytest.raises(RecipeError, match="--set: key 'activation' is a model key"):
        make_settings(recipe, overrides={"activation": "gelu"})


SHIPPED = shipped_names("ablate")


def test_shipped_recipes_are_there():
    expected = {"paper000-table2.yaml", "paper000-table3.yaml", "paper002-table2.yaml"}
    expected |= {f"paper004-table{i}.yaml" for i in range(2, 7)}
    assert expected <= set(SHIPPED)
    assert read_recipe("paper002-table2").name == "paper002-table2"  # found by name, .yaml optional
    assert len(read_recipe("paper002-table2").arms) == 8  # CBAM, GELU, EfficiCIoU on and off
    rows = [a.name for a in read_recipe("paper000-table2").arms if a.paper]  # every row of paper 000's Table 2
    assert rows == ["Gold-YOLOn", "YOLOv5n", "YOLOv6n", "YOLOv7-tiny", "YOLOv8n", "YOLOv9t", "YOLOv10n", "UAD-YOLOv8"]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_recipe_parses_and_names_zoo_models(name):
    recipe = read_recipe(name)
    assert recipe.paper_data and shipped_file("data", recipe.paper_data) is not None  # the paper's set, named
    data = yaml.safe_load(shipped_file("data", recipe.train["data"]).read_text())
    assert "synth" in data  # the default is a synthetic set, generated on first use
    for arm in recipe.arms:
        cfg = arm_config(recipe, arm, recipe.seeds[0], Settings())
        model = arm.model if isinstance(cfg["model"], dict) else cfg["model"]
        locate(model)  # a zoo name (raises ConfigError otherwise)


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_recipe_models_build(name):
    from uadlib.models import build_model

    recipe = read_recipe(name)
    for arm in recipe.arms:
        build_model(arm_config(recipe, arm, 0, Settings())["model"], nc=2)
