"""The plateau stop, the per-seed training record, the curves file and the neighbouring-arm test."""

import csv
import json
import os

import pytest
import torch

from uadlib.ablate import run
from uadlib.ablate.recipe import RecipeError, parse_recipe
from uadlib.engine import loop as loop_module

from .conftest import kill_in_epoch, micro_recipe, write_recipe

ARMS = [{"name": "a", "model": "yolov8.yaml"}, {"name": "b", "model": "yolov8.yaml", "overrides": {"lr0": 0.02}}]
# a window of one epoch and a tolerance no pair of mAP values can exceed here: flat after two epochs
EASY = {"window": 1, "tolerance": 0.99}


@pytest.fixture(scope="module")
def flat(tiny_data, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plateau")
    spec = micro_recipe(tiny_data, ARMS, seeds=(0, 1), plateau=EASY)
    spec["train"]["epochs"] = 5
    recipe = write_recipe(tmp, spec)
    lines: list[str] = []
    results = run(recipe, project=tmp / "runs", printer=lines.append)
    return recipe, results, lines


def _csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow  # shares a two-arm, two-seed ablation (about 14 s)
def test_a_flat_curve_stops_the_seed_and_says_so(flat):
    _, results, _ = flat
    for arm in ("a", "b"):
        for seed in (0, 1):
            run_dir = results / "arms" / arm / f"seed{seed}"
            record = json.loads((run_dir / "eval.json").read_text())
            assert record["stopped"] == "plateau"
            assert record["epochs_trained"] == 2 and record["epochs_max"] == 5
            assert record["train_s"] > 0
            assert json.loads((run_dir / "plateau.json").read_text())["epoch"] == 2
            assert len(_csv(run_dir / "results.csv")) == 2


@pytest.mark.slow  # shares a two-arm, two-seed ablation (about 14 s)
def test_the_table_records_epochs_plateau_and_time(flat):
    _, results, _ = flat
    rows = {r["arm"]: r for r in _csv(results / "table.csv")}
    assert float(rows["a"]["epochs"]) == 2.0 and rows["a"]["plateau"] == "2/2"
    assert float(rows["a"]["train_min"]) > 0
    # CPU time leaves out what the process did not run for: at most the wall time on every core
    assert 0 < float(rows["a"]["train_cpu_min"]) <= 1.05 * (os.cpu_count() or 1) * float(rows["a"]["train_min"])
    assert "plateau" in (results / "table.md").read_text()


@pytest.mark.slow  # shares a two-arm, two-seed ablation (about 14 s)
def test_curves_hold_every_arm_seed_and_epoch(flat):
    _, results, _ = flat
    rows = _csv(results / "curves.csv")
    assert list(rows[0]) == ["arm", "seed", "epoch", "mAP50", "mAP50-95"]
    assert [(r["arm"], r["seed"], r["epoch"]) for r in rows] == [
        (a, str(s), str(e)) for a in ("a", "b") for s in (0, 1) for e in (1, 2)
    ]
    seed_csv = _csv(results / "arms" / "b" / "seed1" / "results.csv")
    assert float(rows[-1]["mAP50"]) == pytest.approx(float(seed_csv[-1]["metrics/mAP50"]), rel=1e-5)


@pytest.mark.slow  # shares a two-arm, two-seed ablation (about 14 s)
def test_neighbouring_arms_are_compared_with_welch(flat):
    _, results, lines = flat
    rows = {r["arm"]: r for r in _csv(results / "table.csv")}
    assert rows["a"]["vs_prev"] == ""  # the first row has no row above
    p = float(rows["b"]["vs_prev_p"])
    assert 0.0 <= p <= 1.0 and float(rows["b"]["vs_prev_df"]) > 0
    said = [s for s in lines if "b vs a:" in s]
    assert len(said) == 1 and "Welch t =" in said[0] and "spread" in said[0]


@pytest.mark.slow  # shares a two-arm, two-seed ablation (about 14 s)
def test_a_seed_stopped_at_its_plateau_is_not_trained_on_after_a_kill(flat, monkeypatch):
    recipe, results, _ = flat
    seed = results / "arms" / "a" / "seed0"
    (seed / "eval.json").unlink()  # killed after the plateau epoch, before its evaluation was written

    def no_training(self, epoch):
        raise AssertionError("a seed at its plateau trained again")

    monkeypatch.setattr(loop_module.EpochLoop, "run", no_training)
    run(recipe, project=results.parent, printer=lambda s: None)
    assert json.loads((seed / "eval.json").read_text())["epochs_trained"] == 2


@pytest.mark.slow  # shares a two-arm, two-seed ablation (about 14 s)
def test_changing_the_plateau_is_a_changed_configuration(flat, tmp_path):
    recipe, results, _ = flat
    import yaml

    spec = yaml.safe_load(recipe.read_text())
    spec["plateau"] = {"window": 2, "tolerance": 0.5}
    changed = write_recipe(tmp_path, spec)
    run(changed, project=results.parent, printer=lambda s: None)
    status = json.loads((results / "arms" / "a" / "status.json").read_text())
    assert status["state"] == "failed" and "another configuration" in status["error"] and "plateau" in status["error"]


@pytest.mark.slow  # a two-seed training (about 4 s)
def test_without_a_plateau_the_seed_runs_its_epochs(tiny_data, tmp_path):
    spec = micro_recipe(tiny_data, ARMS[:1])
    spec["train"]["epochs"] = 2
    results = run(write_recipe(tmp_path, spec), project=tmp_path / "runs", printer=lambda s: None)
    record = json.loads((results / "arms" / "a" / "seed0" / "eval.json").read_text())
    assert record["stopped"] == "epochs" and record["epochs_trained"] == 2
    assert not (results / "arms" / "a" / "seed0" / "plateau.json").exists()


@pytest.mark.slow  # shares a two-arm, two-seed ablation (about 14 s)
def test_extra_epochs_do_not_reopen_a_seed_at_its_plateau(flat, tmp_path, monkeypatch):
    recipe, results, _ = flat
    import yaml

    spec = yaml.safe_load(recipe.read_text())
    spec["train"]["extra_epochs"] = 3  # a budget key: not part of the fingerprint, so no "another configuration"

    def no_training(self, epoch):
        raise AssertionError("a seed at its plateau trained again")

    monkeypatch.setattr(loop_module.EpochLoop, "run", no_training)
    run(write_recipe(tmp_path, spec), project=results.parent, printer=lambda s: None)
    status = json.loads((results / "arms" / "b" / "status.json").read_text())
    assert status["state"] == "done"
    assert json.loads((results / "arms" / "b" / "seed1" / "eval.json").read_text())["epochs_trained"] == 2


@pytest.mark.slow  # a one-seed training of 2 epochs, then 1 more (about 5 s)
def test_a_seed_stopped_at_its_epochs_trains_on_when_extra_epochs_allow_more(tiny_data, tmp_path):
    spec = micro_recipe(tiny_data, ARMS[:1])
    spec["train"]["epochs"] = 2
    results = run(write_recipe(tmp_path, spec), project=tmp_path / "runs", printer=lambda s: None)
    seed = results / "arms" / "a" / "seed0"
    before = json.loads((seed / "eval.json").read_text())
    assert before["stopped"] == "epochs" and before["epochs_trained"] == 2
    spec["train"]["extra_epochs"] = 1
    run(write_recipe(tmp_path, spec), project=tmp_path / "runs", printer=lambda s: None)
    after = json.loads((seed / "eval.json").read_text())
    assert after["fingerprint"] == before["fingerprint"]
    assert after["stopped"] == "epochs" and after["epochs_trained"] == 3 and after["epochs_max"] == 3
    assert [int(r["epoch"]) for r in _csv(seed / "results.csv")] == [1, 2, 3]


@pytest.mark.slow  # a one-seed training of 2 epochs, then 1 more twice, and one of 4 straight (about 20 s)
def test_a_plateau_stop_todays_criterion_does_not_see_trains_on(tiny_data, tmp_path, monkeypatch):
    from uadlib.ablate import arm as arm_module

    spec = micro_recipe(tiny_data, ARMS[:1], plateau={"window": 2, "tolerance": 0.99})
    spec["train"]["epochs"] = 4
    recipe = write_recipe(tmp_path, spec)
    # a stop at epoch 2 by a looser criterion (as earlier versions' curve-only one stopped at a dip)
    loose = arm_module.plateau_epoch
    monkeypatch.setattr(arm_module, "plateau_epoch", lambda run, p: 2 if len(arm_module.curve(run)) >= 2 else None)
    results = run(recipe, project=tmp_path / "runs", printer=lambda s: None)
    seed = results / "arms" / "a" / "seed0"
    before = json.loads((seed / "eval.json").read_text())
    assert before["stopped"] == "plateau" and before["epochs_trained"] == 2
    monkeypatch.setattr(arm_module, "plateau_epoch", loose)
    # today's criterion needs two windows of 2 epochs: not met by the 2 epochs trained
    assert arm_module.plateau_epoch(seed, {"window": 2, "tolerance": 0.99, "metric": "mAP50"}) is None
    kill_in_epoch(monkeypatch, 3)
    with pytest.raises(KeyboardInterrupt):
        run(recipe, project=tmp_path / "runs", printer=lambda s: None)
    assert [int(r["epoch"]) for r in _csv(seed / "results.csv")] == [1, 2, 3]
    monkeypatch.undo()
    # the interrupted continuation goes on: the stopped seed's evaluation does not pass for it
    run(recipe, project=tmp_path / "runs", printer=lambda s: None)
    after = json.loads((seed / "eval.json").read_text())
    assert after["fingerprint"] == before["fingerprint"]
    assert after["epochs_trained"] == 4
    assert [int(r["epoch"]) for r in _csv(seed / "results.csv")] == [1, 2, 3, 4]
    # ... exactly as a seed that never stopped at epoch 2
    straight = run(recipe, project=tmp_path / "straight", printer=lambda s: None) / "arms" / "a" / "seed0"
    cols = ["metrics/mAP50", "metrics/mAP50-95", "train/box_loss"]
    for col in cols:
        got = [float(r[col]) for r in _csv(seed / "results.csv")]
        assert got == pytest.approx([float(r[col]) for r in _csv(straight / "results.csv")], rel=1e-5, abs=1e-7)
    a = torch.load(straight / "weights" / "last.pt", weights_only=True)["train_state"]["model"]
    b = torch.load(seed / "weights" / "last.pt", weights_only=True)["train_state"]["model"]
    for key in a:
        torch.testing.assert_close(b[key], a[key], rtol=1e-6, atol=1e-7)


def _parse(plateau):
    return parse_recipe({"arms": [{"name": "a"}], "plateau": plateau}, where="r.yaml").plateau


def test_plateau_key_forms():
    assert _parse(None) is None
    assert _parse(7) == {"window": 7, "tolerance": 0.01, "metric": "mAP50"}
    assert _parse({"tolerance": 0.005, "metric": "mAP50-95"}) == {"window": 5, "tolerance": 0.005, "metric": "mAP50-95"}
    # min_epochs only when given: recipes without it keep their fingerprints
    assert _parse({"min_epochs": 60}) == {"window": 5, "tolerance": 0.01, "metric": "mAP50", "min_epochs": 60}


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (0, "plateau.window"),
        ({"window": 2.5}, "plateau.window"),
        ({"tolerance": 1.5}, "plateau.tolerance"),
        ({"metric": "F1"}, "plateau.metric"),
        ({"windw": 3}, "did you mean 'window'"),
        ({"min_epochs": -1}, "plateau.min_epochs"),
        ({"min_epochs": 2.5}, "plateau.min_epochs"),
        ("five", "expected a mapping"),
    ],
)
def test_bad_plateau_values_are_one_line_errors(value, message):
    with pytest.raises(RecipeError, match=message) as info:
        _parse(value)
    assert str(info.value).startswith("r.yaml: ") and "\n" not in str(info.value)


def test_a_report_on_a_folder_that_does_not_exist_makes_none(tiny_data, tmp_path):
    recipe = write_recipe(tmp_path, micro_recipe(tiny_data, ARMS[:1]))
    with pytest.raises(RecipeError, match="no results folder .*run the recipe first"):
        run(recipe, project=tmp_path / "runs", report=True, printer=lambda s: None)
    assert not (tmp_path / "runs").exists()


@pytest.mark.slow  # a one-seed training of 2 epochs, then 1 more, and one of 3 straight (about 15 s)
def test_raising_min_epochs_trains_a_stopped_seed_on_exactly_and_lowering_it_is_refused(tiny_data, tmp_path):
    spec = micro_recipe(tiny_data, ARMS[:1], plateau=EASY)
    spec["train"]["epochs"] = 4
    results = run(write_recipe(tmp_path, spec), project=tmp_path / "runs", printer=lambda s: None)
    seed = results / "arms" / "a" / "seed0"
    assert json.loads((seed / "eval.json").read_text())["epochs_trained"] == 2  # flat after two epochs
    later = {**spec, "plateau": {**EASY, "min_epochs": 3}}
    run(write_recipe(tmp_path, later), project=tmp_path / "runs", printer=lambda s: None)
    after = json.loads((seed / "eval.json").read_text())
    assert after["stopped"] == "plateau" and after["epochs_trained"] == 3
    straight = run(write_recipe(tmp_path, later), project=tmp_path / "straight", printer=lambda s: None)
    a = torch.load(straight / "arms" / "a" / "seed0" / "weights" / "last.pt", weights_only=True)["train_state"]
    b = torch.load(seed / "weights" / "last.pt", weights_only=True)["train_state"]
    for key in a["model"]:
        torch.testing.assert_close(b["model"][key], a["model"][key], rtol=1e-6, atol=1e-7)
    run(write_recipe(tmp_path, spec), project=tmp_path / "runs", printer=lambda s: None)  # min_epochs lowered
    status = json.loads((results / "arms" / "a" / "status.json").read_text())
    assert status["state"] == "failed" and "trained 3 epochs, past epoch 2" in status["error"]
    assert json.loads((seed / "eval.json").read_text()) == after  # nothing was touched
