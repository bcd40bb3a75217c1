"""End to end on tiny arms: the table's rows and columns, a failing arm beside working ones, resume."""

import csv
import json

import pytest
import yaml

from uadlib.ablate import run

from .conftest import kill_in_epoch, micro_recipe, write_recipe

ARMS = [
    {"name": "base", "model": "yolov8.yaml", "paper": {"mAP50": 76.9}},
    {"name": "eiou-gelu", "model": "yolov8.yaml", "overrides": {"iou_type": "eiou", "activation": "gelu"}},
    {"name": "broken", "model": "yolov8.yaml", "overrides": {"iou_type": "no-such-iou"}},  # fails building its loss
]


@pytest.fixture(scope="module")
def done(tiny_data, tmp_path_factory):
    """The micro recipe run once: two arms that train, one that fails."""
    tmp = tmp_path_factory.mktemp("ablate_run")
    recipe = write_recipe(tmp, micro_recipe(tiny_data, ARMS))
    lines: list[str] = []
    results = run(recipe, project=tmp / "runs", printer=lines.append)
    return recipe, results, lines


def _table(results):
    with open(results / "table.csv", newline="") as f:
        return {r["arm"]: r for r in csv.DictReader(f)}


def test_two_arms_end_to_end(done):
    _, results, lines = done
    assert (results / "table.md").is_file() and (results / "plot.png").is_file()
    rows = _table(results)
    assert list(rows) == ["base", "eiou-gelu", "broken"]
    for name in ("base", "eiou-gelu"):
        r = rows[name]
        assert r["status"] == "done" and r["seeds"] == "1/1"
        assert 0.0 <= float(r["mAP50"]) <= 1.0 and int(r["params"]) > 0 and float(r["cpu_fps"]) > 0
        assert float(r["gflops"]) > 0 and float(r["gflops_conv"]) > 0
        assert (results / "arms" / name / "seed0" / "weights" / "last.pt").is_file()
    header = list(rows["base"])
    assert header[:2] == ["arm", "P"] and {"F1", "mAP50-95", "size_mb", "cpu_ms", "paper_mAP50"} <= set(header)
    # the arms differ by what the recipe says, and by nothing else
    args = [json.loads((results / "arms" / n / "seed0" / "ablate.json").read_text())["config"] for n in rows]
    assert args[1]["iou_type"] == "eiou" and args[1]["model"]["activation"] == "gelu"
    assert {k: v for k, v in args[0].items() if k not in ("iou_type", "model")} == {
        k: v for k, v in args[1].items() if k not in ("iou_type", "model")
    }
    assert any("[1/3] base seed 0: epoch 1/1" in ln for ln in lines)  # progress across arms


def test_failing_arm_is_reported_not_fatal(done):
    _, results, _ = done
    broken = _table(results)["broken"]
    assert broken["status"] == "failed" and "no-such-iou" in broken["error"] and broken["mAP50"] == ""
    assert "Traceback" in (results / "arms" / "broken" / "error.txt").read_text()
    assert "| broken |" in (results / "table.md").read_text()


def test_resume_reuses_finished_arms(done):
    recipe, results, _ = done
    last = results / "arms" / "base" / "seed0" / "weights" / "last.pt"
    before = last.stat().st_mtime_ns
    lines: list[str] = []
    run(recipe, project=results.parent, printer=lines.append, arm="base")
    assert last.stat().st_mtime_ns == before  # nothing trained again
    assert any("base seed 0: epoch 1/1 (reused)" in ln for ln in lines)
    # the same folder with another configuration is refused for that arm (not silently mixed)
    run(recipe, project=results.parent, name=results.name, overrides=["lr0=0.02"], arm="base", printer=lines.append)
    row = _table(results)["base"]
    assert row["status"] == "failed" and "another configuration (lr0: 0.01 -> 0.02)" in row["error"]


def test_the_coco_protocol_re_evaluates_a_finished_arm_without_training_it(done, tmp_path):
    recipe, results, _ = done
    last = results / "arms" / "eiou-gelu" / "seed0" / "weights" / "last.pt"
    before = last.stat().st_mtime_ns
    coco = write_recipe(tmp_path, {**yaml.safe_load(recipe.read_text()), "protocol": "coco"})
    run(coco, project=results.parent, name=results.name, arm="eiou-gelu", printer=lambda _: None)
    record = json.loads((results / "arms" / "eiou-gelu" / "seed0" / "eval.json").read_text())
    assert record["protocol"] == "coco" and 0.0 <= record["mAP50"] <= 1.0
    assert last.stat().st_mtime_ns == before  # evaluated again, not trained again


@pytest.mark.slow
def test_interrupted_arm_continues_from_last_pt(tiny_data, tmp_path, monkeypatch):
    spec = micro_recipe(tiny_data, ARMS[:1])
    spec["train"]["epochs"] = 2
    recipe = write_recipe(tmp_path, spec)
    kill_in_epoch(monkeypatch, 1)
    with pytest.raises(KeyboardInterrupt):
        run(recipe, project=tmp_path / "runs", printer=lambda s: None)
    results = tmp_path / "runs" / "micro"
    status = json.loads((results / "arms" / "base" / "status.json").read_text())
    assert status["state"] == "interrupted"  # said by the arm itself, not guessed from a free lock
    assert _table_after_report(recipe, results)["base"]["status"] == "interrupted"
    monkeypatch.undo()
    run(recipe, project=tmp_path / "runs", printer=lambda s: None)
    with open(results / "arms" / "base" / "seed0" / "results.csv", newline="") as f:
        assert [int(r["epoch"]) for r in csv.DictReader(f)] == [1, 2]  # epoch 1 kept, epoch 2 trained on top
    assert _table(results)["base"]["status"] == "done"


def _table_after_report(recipe, results):
    run(recipe, project=results.parent, report=True, printer=lambda s: None)
    return _table(results)


@pytest.mark.slow
def test_jobs_run_arms_in_parallel_processes(tiny_data, tmp_path):
    recipe = write_recipe(tmp_path, micro_recipe(tiny_data, ARMS))
    lines: list[str] = []
    results = run(recipe, project=tmp_path / "runs", jobs=2, threads=2, printer=lines.append)
    rows = _table(results)
    assert [rows[n]["status"] for n in ("base", "eiou-gelu", "broken")] == ["done", "done", "failed"]
    assert float(rows["base"]["cpu_ms"]) > 0  # profiled by the parent after the pool
    assert "2 jobs, 1 thread(s) each" in lines[0]
    assert (results / "arms" / "base" / "log.txt").read_text().strip().endswith("base: done")
