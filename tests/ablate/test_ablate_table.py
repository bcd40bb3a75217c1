"""The table from a results folder written by hand: mean ± sample std, rows of every state, the columns,
CSV values; the progress estimate; the SLURM and torchrun scripts."""

import csv
import io
import json
import math
import re
import subprocess

import pytest

from uadlib.ablate import collect, parse_recipe
from uadlib.ablate.emit import slurm_script, torchrun_script
from uadlib.ablate.plan import Settings
from uadlib.ablate.progress import Progress, duration
from uadlib.ablate.stats import plateau_at, plateau_reached, welch
from uadlib.ablate.table import csv_text, markdown, mean_std, significance_lines, write_table
from uadlib.core.files import RunLock

from .conftest import micro_recipe

ARMS = [{"name": n, "paper": {"mAP50": 76.9}} if n == "A" else {"name": n} for n in ("A", "B", "C", "D")]
PROFILE = {
    "params": 3_011_043,
    "size_mb": 6.1,
    "gflops": 8.9,
    "gflops_conv": 8.2,
    "gflops_imgsz": 640,
    "cpu_ms": 50.0,
    "cpu_fps": 20.0,
    "latency_imgsz": 320,
    "threads": 1,
    "cpu": "test CPU",
}


def _write(path, obj):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj))


def _metrics(m50):
    return {"P": 0.8, "R": 0.6, "F1": 0.6857, "mAP50": m50, "mAP50-95": m50 / 2}


@pytest.fixture
def folder(tmp_path):
    """A: done with two seeds; B: failed after one; C: 'running' but its process is gone; D: never started."""
    arms = tmp_path / "arms"
    for seed, m50 in ((0, 0.5), (1, 0.7)):
        _write(arms / "A" / f"seed{seed}" / "eval.json", _metrics(m50))
    _write(arms / "A" / "profile.json", PROFILE)
    _write(arms / "A" / "status.json", {"state": "done", "error": ""})
    _write(arms / "B" / "seed0" / "eval.json", _metrics(0.4))
    _write(arms / "B" / "status.json", {"state": "failed", "error": "ValueError: iou_type 'x' | not known"})
    _write(arms / "C" / "status.json", {"state": "running", "error": ""})
    return tmp_path


def test_mean_std_by_hand():
    assert mean_std([0.5]) == (0.5, None)
    m, s = mean_std([0.5, 0.7, 0.9])
    assert m == pytest.approx(0.7) and s == pytest.approx(math.sqrt((0.04 + 0 + 0.04) / 2))  # n - 1


def test_rows_of_every_state(folder):
    recipe = parse_recipe(micro_recipe(folder, ARMS, seeds=[0, 1]), where="r.yaml")
    rows = {r["arm"]: r for r in collect(recipe, folder)}
    assert list(rows) == ["A", "B", "C", "D"]
    a = rows["A"]
    assert a["status"] == "done" and a["seeds"] == "2/2"
    assert a["mAP50"] == pytest.approx(0.6) and a["mAP50_std"] == pytest.approx(math.sqrt(0.02))
    assert a["params"] == 3_011_043 and a["gflops_conv"] == 8.2
    assert rows["B"]["status"] == "failed" and rows["B"]["seeds"] == "1/2" and rows["B"]["mAP50_std"] is None
    assert rows["C"]["status"] == "interrupted"  # its lock is free: the process that wrote 'running' ended
    assert rows["D"]["status"] == "pending" and "mAP50" not in rows["D"]
    with RunLock(folder / "arms" / "C"):  # held: the arm is really running
        assert {r["arm"]: r for r in collect(recipe, folder)}["C"]["status"] == "running"


def _curve(path, values):
    rows = ["epoch,metrics/mAP50,metrics/mAP50-95"] + [f"{i + 1},{v},{v / 2}" for i, v in enumerate(values)]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(rows) + "\n")


def test_only_seeds_whose_evaluation_stands_are_counted(tmp_path):
    """Seed 0 stopped at a dip (the curve's windows level, its best so far still rising), seed 1 on a flat
    curve, seed 2 stopped at a dip and being trained on (its plateau.json removed), seed 3 trained on
    past the 4 epochs its evaluation counts: only seed 1 is a result, and the arm is partial."""
    dip, flat = [0.1, 0.2, 0.3, 0.2, 0.1, 0.4], [0.3] * 6
    assert plateau_reached(dip, 2, 0.01) and plateau_at(dip, 2, 0.01) is None
    arms = tmp_path / "arms"
    for seed, values in ((0, dip), (1, flat), (2, dip), (3, flat)):
        run = arms / "A" / f"seed{seed}"
        stopped, epochs = ("epochs", 4) if seed == 3 else ("plateau", 6)
        record = {**_metrics(0.1 + 0.1 * seed), "stopped": stopped, "epochs_trained": epochs, "train_s": 60.0}
        _write(run / "eval.json", record)
        _curve(run / "results.csv", values)
        if seed < 2:
            _write(run / "plateau.json", {"epoch": 6, "window": 2, "tolerance": 0.01, "metric": "mAP50"})
    _write(arms / "A" / "status.json", {"state": "done", "error": ""})
    spec = micro_recipe(tmp_path, ARMS[:1], seeds=[0, 1, 2, 3], plateau={"window": 2, "tolerance": 0.01})
    row = collect(parse_recipe(spec, where="r.yaml"), tmp_path)[0]
    assert row["seeds"] == "1/4" and row["status"] == "partial" and row["plateau"] == "1/1"
    assert row["per_seed"] == [pytest.approx(0.2)] and row["mAP50_std"] is None


def test_train_loss_is_the_mean_of_each_seeds_last_window(tmp_path):
    """The column sums every train/*_loss column and averages the plateau window's last epochs per seed
    (hand-computed), then mean ± std over seeds; an arm whose results.csv has no loss columns gets none."""
    arms = tmp_path / "arms"
    head = "epoch,train/box_loss,train/cls_loss,train/dfl_loss,metrics/mAP50,metrics/mAP50-95"
    per_seed = {
        0: [(3.0, 2.0, 1.0), (2.0, 1.0, 1.0), (1.0, 1.0, 1.0)],
        1: [(9.0, 9.0, 9.0), (2.0, 2.0, 1.0), (2.0, 1.0, 2.0)],
    }
    for seed, losses in per_seed.items():
        run = arms / "A" / f"seed{seed}"
        lines = [head] + [f"{i + 1},{b},{c},{d},0.3,0.15" for i, (b, c, d) in enumerate(losses)]
        run.mkdir(parents=True)
        (run / "results.csv").write_text("\n".join(lines) + "\n")
        _write(run / "eval.json", {**_metrics(0.3), "stopped": "epochs", "epochs_trained": 3, "train_s": 6.0})
        _write(arms / "B" / f"seed{seed}" / "eval.json", _metrics(0.3))
    for name in ("A", "B"):
        _write(arms / name / "status.json", {"state": "done", "error": ""})
    spec = micro_recipe(
        tmp_path, [{"name": "A"}, {"name": "B"}], seeds=[0, 1], plateau={"window": 2, "tolerance": 0.01}
    )
    recipe = parse_recipe(spec, where="r.yaml")
    rows = collect(recipe, tmp_path)
    # seed 0: (4 + 3) / 2 = 3.5; seed 1: (5 + 5) / 2 = 5.0 (the first epoch is outside the window)
    assert rows[0]["train_loss"] == pytest.approx(4.25)
    assert rows[0]["train_loss_std"] == pytest.approx(math.sqrt(2 * 0.75**2))
    assert "train_loss" not in rows[1]
    md = markdown(recipe, rows)
    assert "Train loss (last 2 epochs)" in md and "4.250 ± 1.061" in md
    assert "train_loss_std" in csv_text(recipe, rows).splitlines()[0]


def test_every_arm_is_compared_with_its_neighbour_and_with_the_first(tmp_path):
    arms = tmp_path / "arms"
    seeds = {"A": (0.50, 0.60), "B": (0.55, 0.65), "C": (0.70, 0.80)}
    for name, values in seeds.items():
        for seed, m50 in enumerate(values):
            _write(arms / name / f"seed{seed}" / "eval.json", _metrics(m50))
        _write(arms / name / "status.json", {"state": "done", "error": ""})
    spec = micro_recipe(tmp_path, [{"name": n} for n in seeds], seeds=[0, 1])
    rows = {r["arm"]: r for r in collect(parse_recipe(spec, where="r.yaml"), tmp_path)}
    c = rows["C"]
    assert (c["vs_prev_arm"], c["vs_first_arm"]) == ("B", "A")
    assert c["vs_first"] == pytest.approx(welch(seeds["C"], seeds["A"]).diff)
    assert c["vs_first_p"] == pytest.approx(welch(seeds["C"], seeds["A"]).p)
    assert c["vs_prev_p"] == pytest.approx(welch(seeds["C"], seeds["B"]).p)
    lines = significance_lines(list(rows.values()))
    assert [line.split(":")[0] for line in lines] == ["B vs A", "C vs B", "C vs A"]  # B vs A said once
    text = csv_text(parse_recipe(spec, where="r.yaml"), list(rows.values()))
    assert "vs_first_p" in text.splitlines()[0]


def test_an_arm_without_results_is_passed_over_by_its_neighbour_test(tmp_path):
    """B has no seeds yet: C is tested against A, the nearest row above with results, and the cell names A."""
    arms = tmp_path / "arms"
    seeds = {"A": (0.50, 0.60), "C": (0.70, 0.80)}
    for name, values in seeds.items():
        for seed, m50 in enumerate(values):
            _write(arms / name / f"seed{seed}" / "eval.json", _metrics(m50))
    spec = micro_recipe(tmp_path, [{"name": n} for n in "ABC"], seeds=[0, 1])
    recipe = parse_recipe(spec, where="r.yaml")
    rows = collect(recipe, tmp_path)
    c = rows[2]
    assert c["vs_prev_arm"] == "A" and c["vs_prev_adjacent"] is False
    assert c["vs_prev_p"] == pytest.approx(welch(seeds["C"], seeds["A"]).p)
    assert "vs_prev" not in rows[1]
    md_row = next(line for line in markdown(recipe, rows).splitlines() if line.startswith("| C |"))
    assert "(vs A, p " in md_row
    table = list(csv.DictReader(io.StringIO(csv_text(recipe, rows))))
    assert table[2]["vs_prev_arm"] == "A"
    assert [line.split(":")[0] for line in significance_lines(rows)] == ["C vs A"]  # said once


def test_markdown_and_csv(folder):
    recipe = parse_recipe(micro_recipe(folder, ARMS, seeds=[0, 1]), where="r.yaml")
    paths = write_table(recipe, folder)
    md = paths["md"].read_text()
    lines = [ln for ln in md.splitlines() if ln.startswith("|")]
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    assert head[0] == "Arm" and head[-2:] == ["Seeds", "Status"]
    assert "GFLOPs@640 (all ops)" in head and "GFLOPs@640 (conv/linear, papers')" in head
    assert "CPU latency (ms) @320, 1 thr" in head and "paper mAP50" in head
    assert not any("GPU" in h for h in head)  # no arm was timed on a GPU
    assert len(lines) == 2 + 4  # heading, rule, one row per arm
    row_a = [c.strip() for c in lines[2].strip("|").split("|")]
    assert row_a[head.index("mAP50 (%)")] == "60.0 ± 14.1" and row_a[head.index("Params (M)")] == "3.01"
    assert row_a[head.index("paper mAP50")] == "76.9"
    row_b = lines[3]
    assert "failed: ValueError: iou_type 'x' / not known" in row_b  # a '|' in an error cannot break the table
    assert "40.0 |" in row_b  # its one finished seed, without a spread
    rows = list(csv.DictReader(io.StringIO(paths["csv"].read_text())))
    assert [r["arm"] for r in rows] == ["A", "B", "C", "D"]
    assert float(rows[0]["mAP50"]) == pytest.approx(0.6) and float(rows[0]["mAP50_std"]) == pytest.approx(0.141421356)
    assert rows[0]["params"] == "3011043" and rows[3]["mAP50"] == "" and rows[3]["status"] == "pending"
    assert "gpu_fps" not in rows[0] and rows[0]["paper_mAP50"] == "76.9"


def test_columns_follow_the_recipe(folder):
    recipe = parse_recipe(micro_recipe(folder, ARMS, seeds=[0, 1], columns=["mAP50", "params"]), where="r.yaml")
    rows = collect(recipe, folder)
    head = markdown(recipe, rows).splitlines()[2]
    assert head == "| Arm | mAP50 (%) | Params (M) | paper mAP50 | Seeds | Status |"
    assert csv_text(recipe, rows).splitlines()[0] == "arm,mAP50,mAP50_std,params,paper_mAP50,seeds,status,error"


def test_progress_estimate():
    lines = []
    board = Progress([("a", 0, 4), ("b", 0, 4)], printer=lines.append)
    assert board.left_s() is None
    board.update("a", 0, 1, 4, 10.0)
    assert board.left_s() == pytest.approx(3 * 10 + 4 * 10)  # b has no epoch yet: the mean of all epochs
    board.update("b", 0, 1, 4, 2.0)
    assert board.left_s() == pytest.approx(3 * 10 + 3 * 2)  # each arm at its own pace
    assert lines[-1] == "uad-ablate: [2/2] b seed 0: epoch 1/4 (2.0 s); 2/8 epochs, about 36 s left"
    assert Progress([("a", 0, 4)], jobs=2).jobs == 2
    assert duration(95) == "1 min 35 s" and duration(4000) == "1 h 6 min" and duration(3) == "3 s"


def test_scripts(tmp_path):
    recipe = parse_recipe(micro_recipe(tmp_path, ARMS, slurm={"time": "02:00:00", "gres": "gpu:1"}), where="r.yaml")
    script = slurm_script(recipe, tmp_path / "res", Settings(quick=True), "/x/my recipe.yaml")
    (tmp_path / "s.sh").write_text(script)
    subprocess.run(["bash", "-n", str(tmp_path / "s.sh")], check=True)
    lo, hi = map(int, re.search(r"#SBATCH --array=(\d+)-(\d+)", script).groups())
    assert hi - lo + 1 == len(recipe.arms) == 4
    assert "ARMS=(A B C D)" in script and "#SBATCH --time=02:00:00" in script and "#SBATCH --gres=gpu:1" in script
    assert "uad-ablate '/x/my recipe.yaml' --project" in script and '--quick --arm "$ARM"' in script
    # the array really indexes the arms: run the script's own lines with a task id, uad-ablate stubbed by echo
    body = script.replace("uad-ablate ", "echo ")
    env = {"SLURM_ARRAY_TASK_ID": "2", "PATH": "/usr/bin:/bin"}
    out = subprocess.run(["bash", "-c", body], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and "--arm C" in out.stdout
    torch_script = torchrun_script(recipe, tmp_path / "res", Settings(), "r.yaml")
    (tmp_path / "t.sh").write_text(torch_script)
    subprocess.run(["bash", "-n", str(tmp_path / "t.sh")], check=True)
    assert "torchrun --standalone" in torch_script and "for ARM in A B C D" in torch_script


def test_curves_plot_draws_a_panel_per_arm_with_curves(tmp_path):
    pytest.importorskip("matplotlib")
    from uadlib.ablate.plot import plot_curves

    rising = [(e, 0.1 * e, 0.05 * e) for e in range(1, 6)]
    out = plot_curves({"A": {0: rising, 1: rising[:3]}, "B": {0: rising}, "C": {0: []}}, tmp_path / "c.png")
    assert out == tmp_path / "c.png" and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plot_curves({"A": {0: []}}, tmp_path / "none.png") is None and not (tmp_path / "none.png").exists()


def test_plateau_epoch_waits_for_min_epochs(tmp_path):
    from uadlib.ablate.arm import plateau_epoch

    _curve(tmp_path / "results.csv", [0.3] * 6)
    rule = {"window": 2, "tolerance": 0.01, "metric": "mAP50"}
    assert plateau_epoch(tmp_path, rule) == 4
    assert plateau_epoch(tmp_path, {**rule, "min_epochs": 5}) == 5
    assert plateau_epoch(tmp_path, {**rule, "min_epochs": 7}) is None
