"""The results folder -> the table: one row per arm, mean ± sample standard deviation over its seeds.

Rows come from the files the arms wrote (``eval.json`` per seed, ``profile.json`` and ``status.json``
per arm), so ``--report`` can build the table while arms still run elsewhere. An arm that failed,
is running, or has not started keeps its row, with the state in the ``status`` column.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

from uadlib.ablate.arm import arm_dir, at_plateau, curve, describes, final_train_loss, read_json, results_rows
from uadlib.ablate.recipe import COLUMNS, Recipe
from uadlib.ablate.stats import welch
from uadlib.core.files import RunDirLocked, RunLock, atomic_write

METRICS = ("P", "R", "F1", "mAP50", "mAP50-95")
SPREAD = (*METRICS, "train_loss")  # shown as mean ± std over the seeds
PERCENT = ("P", "R", "mAP50", "mAP50-95")  # shown as percentages, like the papers' tables


def mean_std(values: list[float]) -> tuple[float, float | None]:
    """Mean and sample standard deviation (n - 1 in the denominator; None for one value)."""
    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, None
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))


def _state(folder: Path) -> dict[str, Any]:
    """The arm's status; a ``running`` record whose lock is free belongs to a process that died."""
    status = read_json(folder / "status.json") or {"state": "pending", "error": ""}
    if status.get("state") == "running":
        try:
            with RunLock(folder):
                status = {**status, "state": "interrupted"}
        except RunDirLocked:
            pass
    return status


def collect(recipe: Recipe, results: Path) -> list[dict[str, Any]]:
    """One record per arm: ``arm``, ``status``, ``seeds`` (done/total), metric means and stds, profile."""
    rows = []
    for arm in recipe.arms:
        folder = arm_dir(results, arm.name)
        evals: list[dict[str, Any]] = []
        losses: list[float] = []
        for s in recipe.seeds:
            run = folder / f"seed{s}"
            e = read_json(run / "eval.json")
            # Not a result: a seed trained on since its evaluation, or stopped at a plateau today's
            # criterion does not see (it trains on at the next run).
            if (
                e is None
                or not describes(e, run)
                or (e.get("stopped") == "plateau" and not at_plateau(run, recipe.plateau))
            ):
                continue
            evals.append(e)
            if (loss := final_train_loss(results_rows(run), loss_window(recipe))) is not None:
                losses.append(loss)
        status = _state(folder)
        state = status.get("state", "pending")
        if state == "done" and len(evals) < len(recipe.seeds):
            state = "partial"
        row: dict[str, Any] = {
            "arm": arm.name,
            "status": state,
            "error": status.get("error", "") or "",
            "seeds": f"{len(evals)}/{len(recipe.seeds)}",
        }
        for key in METRICS:
            if evals:
                row[key], row[f"{key}_std"] = mean_std([float(e[key]) for e in evals])
        row["per_seed"] = [float(e["mAP50"]) for e in evals]
        if evals and len(losses) == len(evals):
            row["train_loss"], row["train_loss_std"] = mean_std(losses)
        trained = [e for e in evals if "epochs_trained" in e]
        if trained:
            row["epochs"] = mean_std([float(e["epochs_trained"]) for e in trained])[0]
            row["train_min"] = mean_std([float(e["train_s"]) / 60 for e in trained])[0]
            if all("train_cpu_s" in e for e in trained):
                row["train_cpu_min"] = mean_std([float(e["train_cpu_s"]) / 60 for e in trained])[0]
            row["plateau"] = f"{sum(e.get('stopped') == 'plateau' for e in trained)}/{len(trained)}"
        prof: dict[str, Any] = read_json(folder / "profile.json") or {}
        for key in ("params", "size_mb", "gflops", "gflops_conv", "cpu_ms", "cpu_fps", "gpu_fps"):
            if key in prof:
                row[key] = prof[key]
        row["profile"] = prof
        row["paper"] = dict(arm.paper)
        rows.append(row)
    # Each arm against its neighbour above, and against the first arm. Rows without two results (an arm
    # pending or failed) are passed over: the neighbour is the nearest row above that can be tested.
    for i, row in enumerate(rows[1:], start=1):
        above = next((r for r in reversed(rows[:i]) if len(r["per_seed"]) >= 2), rows[i - 1])
        _compare(row, above, "vs_prev")
        row["vs_prev_adjacent"] = above is rows[i - 1]
        _compare(row, rows[0], "vs_first")
    return rows


COMPARISONS = ("vs_prev", "vs_first")


def loss_window(recipe: Recipe) -> int:
    """The epochs the train-loss column averages: the plateau's window, else the last 5."""
    return int(recipe.plateau["window"]) if recipe.plateau else 5


def _compare(row: dict[str, Any], other: dict[str, Any], key: str) -> None:
    """Welch's test of ``row``'s seeds against ``other``'s, as ``key`` (the difference), ``key_t``, ``key_df``,
    ``key_p`` and ``key_arm`` (the other arm); nothing when either has fewer than two seeds."""
    test = welch(row["per_seed"], other["per_seed"])
    if test is not None:
        row.update({key: test.diff, f"{key}_t": test.t, f"{key}_df": test.df, f"{key}_p": test.p})
        row[f"{key}_arm"] = other["arm"]


def significance_lines(rows: list[dict[str, Any]], alpha: float = 0.05) -> list[str]:
    """One sentence per neighbouring pair of arms, then per arm against the first one further down: the
    mAP50 difference and whether it exceeds the seeds' spread."""
    out = []
    for key in COMPARISONS:
        for row in rows:
            if key not in row or (key == "vs_first" and row["vs_first_arm"] == row.get("vs_prev_arm")):
                continue
            verdict = "beyond the seeds' spread" if row[f"{key}_p"] < alpha else "within the seeds' spread"
            out.append(
                f"{row['arm']} vs {row[f'{key}_arm']}: {100 * row[key]:+.1f} mAP50 points, "
                f"Welch t = {row[f'{key}_t']:.2f}, df = {row[f'{key}_df']:.1f}, p = {row[f'{key}_p']:.3f}: "
                f"{verdict} (alpha {alpha})"
            )
    return out


def _cell(row: dict[str, Any], key: str) -> str:
    if key not in row or row[key] is None:
        return "–"
    v, std = row[key], row.get(f"{key}_std")
    scale = 100.0 if key in PERCENT else 1.0
    if key in SPREAD:
        digits = 3 if key in ("F1", "train_loss") else 1
        text = f"{v * scale:.{digits}f}"
        return text + (f" ± {std * scale:.{digits}f}" if std is not None else "")
    if key in COMPARISONS:
        star = "*" if row[f"{key}_p"] < 0.05 else ""
        against = f"vs {row['vs_prev_arm']}, " if key == "vs_prev" and not row.get("vs_prev_adjacent", True) else ""
        return f"{100 * v:+.1f}{star} ({against}p {row[f'{key}_p']:.3f})"
    if key == "epochs":
        return f"{v:.1f}" + (f" ({row['plateau']} plateau)" if row.get("plateau") else "")
    if key == "params":
        return f"{v / 1e6:.2f}"
    if key in ("size_mb", "gflops", "gflops_conv", "cpu_ms"):
        return f"{v:.2f}"
    return f"{v:.1f}"


def _heading(key: str, prof: dict[str, Any], recipe: Recipe) -> str:
    text = COLUMNS[key]
    if key == "train_loss":
        text = f"Train loss (last {loss_window(recipe)} epochs)"
    if key in ("gflops", "gflops_conv") and prof:
        text = text.replace("GFLOPs", f"GFLOPs@{prof['gflops_imgsz']}")
    if key in ("cpu_ms", "cpu_fps") and prof:
        text += f" @{prof['latency_imgsz']}, {prof['threads']} thr"
    if key == "gpu_fps" and prof:
        text += f" @{prof['latency_imgsz']}"
    return text


def _columns(recipe: Recipe, rows: list[dict[str, Any]]) -> list[str]:
    """The recipe's columns; GPU FPS only where some arm was timed on a GPU."""
    return [c for c in recipe.columns if c != "gpu_fps" or any("gpu_fps" in r for r in rows)]


def paper_keys(rows: list[dict[str, Any]]) -> list[str]:
    return list(dict.fromkeys(k for r in rows for k in r["paper"]))


def markdown(recipe: Recipe, rows: list[dict[str, Any]], note: str = "") -> str:
    """The table in Markdown, with the settings it was measured at and the papers' numbers beside it."""
    cols = _columns(recipe, rows)
    prof: dict[str, Any] = next((r["profile"] for r in rows if r["profile"]), {})
    papers = paper_keys(rows)
    head = ["Arm", *(_heading(c, prof, recipe) for c in cols), *(f"paper {k}" for k in papers), "Seeds", "Status"]
    lines = [f"# {recipe.title}", ""]
    if note:
        lines += [note, ""]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        status = r["status"] + (f": {r['error']}" if r["error"] else "")
        cells = [r["arm"], *(_cell(r, c) for c in cols), *(str(r["paper"].get(k, "–")) for k in papers)]
        lines.append("| " + " | ".join([*cells, r["seeds"], status.replace("|", "/")]) + " |")
    if prof:
        where = f"CPU latency: median of {recipe.profile['runs']} runs on {prof.get('cpu', 'CPU')}"
        lines += ["", f"{where}, batch 1. Metrics: mean ± sample std over seeds where there are several."]
    if "train_loss" in cols and any("train_loss" in r for r in rows):
        lines += [
            "",
            f"Train loss: each seed's summed training losses averaged over its last {loss_window(recipe)} epochs, "
            "how closely it fits the training set where it stopped; comparable between arms whose heads "
            "share strides and loss terms.",
        ]
    if any(c in cols and any(c in r for r in rows) for c in COMPARISONS):
        lines += [
            "",
            "Δ: the row's mean mAP50 minus the row above's (or the first row's), in points; where rows without "
            "results lie between, the nearest row above with results, named in the cell; p: Welch's two-sided "
            "t-test over the seeds (unequal variances, Welch-Satterthwaite degrees of freedom); * marks p < 0.05.",
        ]
    return "\n".join(lines) + "\n"


def csv_text(recipe: Recipe, rows: list[dict[str, Any]]) -> str:
    """The table as CSV: raw values (fractions, parameter counts), a ``_std`` column beside each metric."""
    cols = _columns(recipe, rows)
    fields = ["arm"]
    for c in cols:
        fields += [c, f"{c}_std"] if c in SPREAD else [c]
        if c in COMPARISONS:
            fields += [f"{c}_t", f"{c}_df", f"{c}_p", f"{c}_arm"]
        if c == "epochs":
            fields += ["plateau"]
    papers = paper_keys(rows)
    fields += [f"paper_{k}" for k in papers] + ["seeds", "status", "error"]
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        rec = {k: ("" if r.get(k) is None else r.get(k, "")) for k in fields}
        rec.update({f"paper_{k}": r["paper"].get(k, "") for k in papers})
        writer.writerow(rec)
    return out.getvalue()


def write_table(recipe: Recipe, results: Path, note: str = "") -> dict[str, Path]:
    """Write table.md, table.csv, curves.csv, and plot.png and curves.png (when matplotlib is there) into
    ``results``; returns their paths."""
    from uadlib.ablate.plot import plot_curves, plot_table

    rows = collect(recipe, results)
    paths = {"md": results / "table.md", "csv": results / "table.csv", "curves": results / "curves.csv"}
    texts = {"md": markdown(recipe, rows, note), "csv": csv_text(recipe, rows), "curves": curves_text(recipe, results)}
    for key, text in texts.items():
        with atomic_write(paths[key], "w", encoding="utf-8", fsync=False) as f:
            f.write(text)
    plot = plot_table(rows, results / "plot.png", recipe.title)
    if plot is not None:
        paths["plot"] = plot
    per_arm = {
        arm.name: {seed: curve(arm_dir(results, arm.name) / f"seed{seed}") for seed in recipe.seeds}
        for arm in recipe.arms
    }
    plot = plot_curves(per_arm, results / "curves.png", recipe.title)
    if plot is not None:
        paths["curves_plot"] = plot
    return paths


def curves_text(recipe: Recipe, results: Path) -> str:
    """Every arm's validation curve per seed as CSV: ``arm,seed,epoch,mAP50,mAP50-95``, one row per epoch."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["arm", "seed", "epoch", "mAP50", "mAP50-95"])
    for arm in recipe.arms:
        for seed in recipe.seeds:
            for epoch, m50, m5095 in curve(arm_dir(results, arm.name) / f"seed{seed}"):
                writer.writerow([arm.name, seed, epoch, f"{m50:.6g}", f"{m5095:.6g}"])
    return out.getvalue()
