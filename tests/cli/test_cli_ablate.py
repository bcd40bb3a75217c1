"""uad-ablate: bad recipes and options get one line and exit status 2; --emit, --report and a failed arm's
exit status. Training end to end is in tests/ablate."""

from __future__ import annotations

import re
import subprocess

import pytest
import yaml

from uadlib.cli.ablate import main

RECIPE = {
    "name": "cli",
    "train": {"data": "synth-uad-obstacle.yaml", "imgsz": 64, "epochs": 1},
    "arms": [{"name": "a", "model": "yolov8n.yaml"}, {"name": "b", "model": "uad-yolov8-v4.yaml"}],
}


@pytest.fixture
def recipe(tmp_path):
    path = tmp_path / "cli.yaml"
    path.write_text(yaml.safe_dump(RECIPE))
    return path


def _one_line_error(capsys, code, *parts):
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    for part in parts:
        assert part in err, err


@pytest.mark.parametrize(
    ("edit", "parts"),
    [
        ({"arms": [{"name": "a", "overrides": {"iou_typ": "eiou"}}]}, ["arms[0] (a): overrides", "'iou_typ'"]),
        ({"arms": [{"name": "a", "model": "yolov8q.yaml"}]}, ["arm 'a': key 'model'", "yolov8q.yaml"]),
        ({"train": {"data": "no-such-data.yaml"}}, ["arm 'a'", "key 'data'", "no-such-data.yaml"]),
        ({"seeds": -1}, ["key 'seeds'"]),
    ],
)
def test_bad_recipe_exit_2(tmp_path, capsys, edit, parts):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**RECIPE, **edit}))
    _one_line_error(capsys, main([str(path), "--project", str(tmp_path / "runs")]), str(path), *parts)
    assert not (tmp_path / "runs").exists()  # refused before anything was written


def test_bad_options_exit_2(recipe, tmp_path, capsys):
    _one_line_error(capsys, main([str(tmp_path / "nope.yaml")]), "nope.yaml", "neither a file nor a shipped recipe")
    _one_line_error(capsys, main([str(recipe), "--arm", "c", "--project", str(tmp_path)]), "no arm 'c'")
    _one_line_error(capsys, main([str(recipe), "--set", "epochz=3", "--project", str(tmp_path)]), "'epochz'")
    _one_line_error(capsys, main([str(recipe), "--seeds", "a,b", "--project", str(tmp_path)]), "--seeds", "'a,b'")
    with pytest.raises(SystemExit) as e:
        main([str(recipe), "--jobs", "0"])
    _one_line_error(capsys, e.value.code, "--jobs", "expected a positive integer")
    with pytest.raises(SystemExit) as e:
        main([str(recipe), "--report", "--arm", "a"])
    _one_line_error(capsys, e.value.code, "--report")


def test_emit_slurm(recipe, tmp_path, capsys):
    assert main([str(recipe), "--emit", "slurm", "--quick", "--project", str(tmp_path / "runs")]) == 0
    script = tmp_path / "runs" / "cli-quick" / "slurm.sh"
    assert str(script) in capsys.readouterr().out
    subprocess.run(["bash", "-n", str(script)], check=True)
    text = script.read_text()
    lo, hi = map(int, re.search(r"--array=(\d+)-(\d+)", text).groups())
    assert hi - lo + 1 == len(RECIPE["arms"]) and "ARMS=(a b)" in text
    assert f"uad-ablate {recipe.resolve()} --project" in text and "--quick" in text


def test_emit_passes_the_seeds_on(recipe, tmp_path, capsys):
    assert main([str(recipe), "--emit", "slurm", "--seeds", "2,5", "--project", str(tmp_path)]) == 0
    text = (tmp_path / "cli-seeds2.5" / "slurm.sh").read_text()
    assert "--seeds 2,5" in text  # every array task trains the same seeds


def test_shipped_recipe_by_name(tmp_path, capsys):
    assert main(["paper000-table3.yaml", "--emit", "slurm", "--project", str(tmp_path)]) == 0
    text = (tmp_path / "paper000-table3" / "slurm.sh").read_text()
    assert "--array=0-4" in text and "uad-ablate paper000-table3.yaml --project" in text


def test_report_of_an_empty_folder(recipe, tmp_path, capsys):
    (tmp_path / "cli").mkdir()
    assert main([str(recipe), "--report", "--project", str(tmp_path)]) == 0
    md = (tmp_path / "cli" / "table.md").read_text()
    assert "| a |" in md and "| b |" in md and md.count("pending") == 2


def test_report_of_a_missing_folder_is_one_line_and_makes_nothing(recipe, tmp_path, capsys):
    assert main([str(recipe), "--report", "--project", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("uad-ablate: error: --report: no results folder") and "\n" not in err
    assert not (tmp_path / "none").exists()
