"""One bad YAML per error kind: the message names the file, the layer and the problem."""

import pytest
import yaml

from uadlib import build_model
from uadlib.models import ConfigError

GOOD_BACKBONE = [
    [-1, 1, "Conv", [16, 3, 2]],
    [-1, 1, "Conv", [32, 3, 2]],
    [-1, 1, "C2f", [32, True]],
    [-1, 1, "Conv", [64, 3, 2]],
]


def _write(tmp_path, cfg, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(cfg))
    return path


def _cfg(**over):
    cfg = {"nc": 2, "backbone": [row[:] for row in GOOD_BACKBONE], "head": [[[2, 3], 1, "Detect", ["nc"]]]}
    cfg.update(over)
    return cfg


def test_good_config_builds(tmp_path):
    model = build_model(_write(tmp_path, _cfg()))
    assert model.stride.tolist() == [4.0, 8.0]


@pytest.mark.parametrize(
    ("mutate", "pattern"),
    [
        (
            lambda c: c["backbone"].__setitem__(1, [-1, 1, "Cnov", [32, 3, 2]]),
            r"bad\.yaml: layer 1: unknown block 'Cnov'; did you mean 'Conv'",
        ),
        (
            lambda c: c["backbone"].__setitem__(1, [-1, 1, "Conv", [32, 3, 2, None, 1, 1, True, 9]]),
            r"bad\.yaml: layer 1 \(Conv\): wrong arguments .*too many positional arguments",
        ),
        (
            lambda c: c["backbone"].__setitem__(1, [3, 1, "Conv", [32, 3, 2]]),
            r"bad\.yaml: layer 1 \(Conv\): 'from' 3 points forward",
        ),
        (
            lambda c: c["backbone"].__setitem__(1, [-5, 1, "Conv", [32, 3, 2]]),
            r"bad\.yaml: layer 1 \(Conv\): 'from' -5 points before the first layer",
        ),
        (
            lambda c: c["backbone"].__setitem__(1, [-1, 1, "Conv", [32.5, 3, 2]]),
            r"bad\.yaml: layer 1 \(Conv\): output channels must be an integer, got 32\.5",
        ),
        (
            lambda c: c["backbone"].__setitem__(1, [-1, 1, "Conv", ["wide", 3, 2]]),
            r"bad\.yaml: layer 1 \(Conv\): output channels must be an integer, got 'wide'",
        ),
        (lambda c: c.pop("nc"), r"bad\.yaml: missing 'nc'"),
        (
            lambda c: c["backbone"].__setitem__(2, [-1, 0, "C2f", [32]]),
            r"bad\.yaml: layer 2 \(C2f\): repeats must be a positive integer",
        ),
        (
            lambda c: c["backbone"].__setitem__(2, [-1, 1, "C2f"]),
            r"bad\.yaml: layer 2: a row must be \[from, repeats, module, args\(, name\)\]",
        ),
        (
            lambda c: c["backbone"].__setitem__(1, [[-1, 0], 1, "Conv", [32, 3, 2]]),
            r"bad\.yaml: layer 1 \(Conv\): takes one input but 'from' lists 2",
        ),
        (
            lambda c: c["head"].append([-1, 1, "Conv", [8]]),
            r"bad\.yaml: layer 4 \(Detect\): a head must be the last layer",
        ),
        (
            lambda c: c.__setitem__("head", [[-1, 1, "Conv", [8]]]),
            r"bad\.yaml: the last layer must be a detection head, got Conv",
        ),
        (
            lambda c: c["backbone"].__setitem__(1, [-1, 1, "Conv", [32, 3, 2, {"kernal": 3}]]),
            r"bad\.yaml: layer 1 \(Conv\): wrong arguments .*unexpected keyword argument 'kernal'",
        ),
        (
            lambda c: c["head"].__setitem__(0, [["p9", 3], 1, "Detect", ["nc"]]),
            r"bad\.yaml: layer 4 \(Detect\): 'from' names unknown layer 'p9'",
        ),
        (lambda c: c.__setitem__("activation", "nn.Swishy()"), r"bad\.yaml: activation: .*unknown activation 'Swishy'"),
        (lambda c: c.__setitem__("scales", {"n": [0.33]}), r"bad\.yaml: scales\['n'\] must be \[depth, width"),
    ],
    ids=[
        "unknown-module",
        "arg-count",
        "from-forward",
        "from-out-of-range",
        "float-channels",
        "string-channels",
        "missing-nc",
        "bad-repeats",
        "short-row",
        "multi-input-to-single",
        "head-not-last",
        "no-head",
        "bad-keyword",
        "unknown-layer-name",
        "bad-activation",
        "bad-scales",
    ],
)
def test_bad_config_message(tmp_path, mutate, pattern):
    cfg = _cfg()
    mutate(cfg)
    with pytest.raises(ConfigError, match=pattern):
        build_model(_write(tmp_path, cfg))


def test_invalid_yaml_names_the_file(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("nc: 2\nbackbone: [[-1, 1, Conv, [16, 3]\n")
    with pytest.raises(ConfigError, match=r"broken\.yaml: invalid YAML"):
        build_model(path)


def test_unknown_zoo_name_suggests():
    with pytest.raises(ConfigError, match=r"'yolov8nn\.yaml' is neither .*did you mean"):
        build_model("yolov8nn.yaml")


def test_named_layers_and_keyword_arguments(tmp_path):
    cfg = _cfg()
    cfg["backbone"][2] = [-1, 1, "C2f", [32, True, {"expansion": 0.25}], "p3"]
    cfg["head"] = [[["p3", 3], 1, "Detect", ["nc"]]]
    model = build_model(_write(tmp_path, cfg))
    assert model.layers[2].name == "p3" and model.layers[4].source == [2, 3]
    assert model.model[2].c == 8  # 32 * 0.25


def test_nc_override_and_scale_selection():
    assert build_model("yolov8s.yaml", nc=3).nc == 3
    n = sum(p.numel() for p in build_model("yolov8n.yaml").parameters())
    s = sum(p.numel() for p in build_model("yolov8s.yaml").parameters())
    assert s > 3 * n


def test_wiring_that_only_a_forward_shows_is_named_at_build_time(tmp_path, capsys):
    """A Concat of a stride-8 and a stride-4 map passes every channel check; the dry run names it."""
    cfg = _cfg(head=[[[-1, 1], 1, "Concat", [1]], [[4], 1, "Detect", ["nc"]]])
    path = _write(tmp_path, cfg)
    pattern = (
        r"bad\.yaml: layer 4 \(Concat, from \[3, 1\]\) cannot take inputs of shapes "
        r"\[\(1, 64, 32, 32\), \(1, 32, 64, 64\)\] in a 256x256 dry run: Sizes of tensors must match"
    )
    with pytest.raises(ConfigError, match=pattern):
        build_model(path)
    from uadlib.cli.info import main as uad_info

    assert uad_info([str(path)]) == 2
    err = capsys.readouterr().err
    assert "layer 4 (Concat" in err and "Traceback" not in err
