"""A run of action-decision training (``uad-track-train``): both stages, checkpoints, rewards, export, evaluation.

A run folder gets ``weights/last.pt`` (every epoch and every ``SAVE_EVERY`` updates), ``weights/best.pt``
(the best supervised action accuracy, then the best mean reward of the REINFORCE stage),
``results.csv`` (one row per epoch / update), ``rewards.csv`` and ``reward.png`` (the reward of every
episode, Fig. 10) and, with ``export``, ``weights/best.onnx`` and, given evaluation sequences,
``eval.json`` and ``eval.csv``. Checkpoints (:mod:`uadlib.engine.action.checkpoint`) are written
atomically and resume exactly.

:func:`train` is the whole run from a config file (or a run folder to resume), as the command runs it;
:func:`train_actions` trains on sequences given in memory.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from uadlib.core.files import RunFolder, RunLock, atomic_write, check_output_folder
from uadlib.core.log import get_logger
from uadlib.core.plotting import new_figure
from uadlib.engine.action.checkpoint import checkpoint_dict, net_from_checkpoint, read_action_checkpoint, restore_state
from uadlib.engine.action.config import ActionTrainConfig, load_config, make_config
from uadlib.engine.action.data import FramePool
from uadlib.engine.action.loop import (
    REWARD_WINDOW,
    SAVE_EVERY,
    TrainState,
    build_net,
    make_optimizer,
    reinforce_update,
    supervised_epoch,
)
from uadlib.engine.results import ResultsCSV
from uadlib.models.checkpoint import atomic_save

Log = Callable[[str], None]
LOG = get_logger(__name__)  # the default Log: progress lines at INFO


@dataclass
class ActionTrainResult:
    """A finished run: its folder, checkpoints, ONNX file (None without export), evaluation tables, wall time."""

    run_dir: Path
    last: Path
    best: Path
    onnx: Path | None = None
    evaluation: dict = field(default_factory=dict)
    seconds: float = 0.0


def write_rewards(run_dir: Path, state: TrainState) -> Path:
    """rewards.csv: episode, reward, decisions (rewritten whole, atomically, at every checkpoint)."""
    path = run_dir / "rewards.csv"
    with atomic_write(path, "w", fsync=False, encoding="utf-8") as f:
        f.write("episode,reward,decisions\n")
        f.writelines(f"{i + 1},{r:g},{s}\n" for i, (r, s) in enumerate(zip(state.rewards, state.steps)))
    return path


def plot_rewards(rewards: Sequence[float], out: Path, window: int | None = None) -> Path | None:
    """Fig. 10: the reward of every episode and its running mean over ``window`` episodes (default: a
    20th of the run, at least 50); None without matplotlib."""
    r = np.asarray(rewards, dtype=float)
    if not len(r):
        return None
    fig = new_figure((6.0, 3.6))  # None without matplotlib (optional, extra [plots]): one warning
    if fig is None:
        return None
    ax = fig.add_subplot()
    ep = np.arange(1, len(r) + 1)
    ax.plot(ep, r, ".", markersize=1.5, alpha=0.25, label="episode reward (Eq. 1)")
    w = max(1, min(window or max(50, len(r) // 20), len(r)))
    mean = np.convolve(r, np.ones(w) / w, mode="valid")
    ax.plot(ep[w - 1 :], mean, linewidth=1.8, label=f"mean of the last {w}")
    ax.set_xlabel("episode")
    ax.set_ylabel("reward")
    ax.set_ylim(-1.1, 1.1)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return out


def train_actions(
    cfg: ActionTrainConfig,
    sequences: Sequence,
    run_dir: str | Path,
    eval_sequences: Sequence = (),
    resume: bool = False,
    log: Log = LOG.info,
) -> ActionTrainResult:
    """Train (or, with ``resume``, continue ``run_dir/weights/last.pt``), then export and evaluate."""
    run_dir = Path(run_dir)
    weights = run_dir / "weights"
    last, best = weights / "last.pt", weights / "best.pt"
    t0, c0 = time.perf_counter(), time.process_time()
    weights.mkdir(parents=True, exist_ok=True)
    pool = FramePool(sequences)
    torch.manual_seed(cfg.seed)
    net = build_net(cfg)
    if resume:
        state, opt, rng = restore_state(read_action_checkpoint(last), net, cfg)
        log(f"resuming {last}: stage {state.stage}, epoch {state.epoch}, episode {state.episodes}")
    else:
        state, opt, rng = TrainState(), make_optimizer(cfg, net, "sl"), np.random.default_rng(cfg.seed)
    results = ResultsCSV(run_dir / "results.csv", keep_until=state.row if resume else None)
    if not resume and results.path.exists():
        results.path.unlink()

    def save(fitness: float) -> None:
        ckpt = checkpoint_dict(net, cfg, state, opt, rng, fitness)
        if fitness > state.best_fitness or not best.exists():
            state.best_fitness = max(fitness, state.best_fitness)
            ckpt["train_state"]["best_fitness"] = state.best_fitness
            atomic_save(ckpt, best)
        atomic_save(ckpt, last)
        write_rewards(run_dir, state)

    while state.stage == "sl" and state.epoch < cfg.epochs:
        m = supervised_epoch(net, opt, pool, rng, cfg, state.epoch)
        state.epoch += 1
        state.row += 1
        results.append(
            {
                "epoch": state.row,
                "stage": 1,
                **m,
                "reward": math.nan,
                "decisions": math.nan,
                "episodes": 0,
                "seconds": time.perf_counter() - t0,
                "cpu_seconds": time.process_time() - c0,
            }
        )
        log(
            f"supervised epoch {state.epoch}/{cfg.epochs}: loss {m['loss']:.4f} "
            f"action acc {m['action_acc']:.3f} conf acc {m['conf_acc']:.3f}"
        )
        save(m["action_acc"])
    if state.stage == "sl" and state.episodes < cfg.episodes:
        state.stage, state.best_fitness, state.opt_stage = "rl", -math.inf, "rl"  # best.pt now follows the reward
        opt = make_optimizer(cfg, net, "rl")
    per_update = cfg.rl_frames * cfg.rl_per_frame
    recent: list[float] = []
    updates = 0
    while state.stage == "rl" and state.episodes < cfg.episodes:
        m = reinforce_update(net, opt, pool, rng, cfg)
        state.rewards += m["rewards"]
        state.steps += m["steps"]
        state.episodes += per_update
        state.row += 1
        updates += 1
        recent = (recent + [float(np.mean(m["rewards"]))])[-REWARD_WINDOW:]
        results.append(
            {
                "epoch": state.row,
                "stage": 2,
                "loss": m["loss"],
                "action_acc": math.nan,
                "conf_acc": math.nan,
                "reward": float(np.mean(m["rewards"])),
                "decisions": float(np.mean(m["steps"])),
                "episodes": state.episodes,
                "seconds": time.perf_counter() - t0,
                "cpu_seconds": time.process_time() - c0,
            }
        )
        if updates % SAVE_EVERY == 0 or state.episodes >= cfg.episodes:
            log(
                f"episodes {state.episodes}/{cfg.episodes}: "
                f"mean reward (last {len(recent)} updates) {np.mean(recent):+.3f}"
            )
            save(float(np.mean(recent)))
    state.stage = "done"
    save(-math.inf)  # last.pt records the finished run (best.pt only when none was written)
    plot_rewards(state.rewards, run_dir / "reward.png")
    out = ActionTrainResult(run_dir, last, best, seconds=time.perf_counter() - t0)
    if cfg.export:
        out.onnx = export_best(best)
        log(f"exported {out.onnx}")
        if eval_sequences:
            out.evaluation = evaluate_onnx(out.onnx, eval_sequences, run_dir)
    return out


def export_best(best: Path) -> Path:
    """``weights/best.pt`` -> ``weights/best.onnx`` (verified against PyTorch)."""
    from uadlib.export.action import export_action_net

    ckpt = read_action_checkpoint(best)
    path, _ = export_action_net(net_from_checkpoint(ckpt), best.with_suffix(".onnx"), ckpt["alpha"], ckpt["context"])
    return path


def evaluate_onnx(onnx_path: Path, sequences: Sequence, run_dir: Path, config=None) -> dict:
    """Track ``sequences`` with the exported file (onnxruntime, as deployed); eval.json and eval.csv in ``run_dir``."""
    from uadlib.track.adnet import ActionTracker
    from uadlib.track.adnet_eval import evaluate

    table = evaluate(ActionTracker(onnx_path, config), sequences)
    with atomic_write(run_dir / "eval.json", "w", fsync=False, encoding="utf-8") as f:
        json.dump(table, f, indent=2)
    keys = list(table["all"])
    with atomic_write(run_dir / "eval.csv", "w", fsync=False, encoding="utf-8") as f:
        f.write("group," + ",".join(keys) + "\n")
        f.writelines(f"{g}," + ",".join(f"{row[k]:.6g}" for k in keys) + "\n" for g, row in table.items())
    return table


def load_training_sequences(cfg: ActionTrainConfig, log: Log = LOG.info) -> tuple[list, list]:
    """The training and evaluation sequences of ``cfg``: read from ``data`` / ``eval_data`` folders
    (the layout of :func:`uadlib.worlds.pursuit.write_sequences`), else rendered from their seeds."""
    from uadlib.worlds.pursuit import sequences as ps  # the data generator: training may read the worlds

    def load(folder: str | None, n: int, seed: int, what: str) -> list:
        if folder is not None:
            try:
                seqs = ps.load_sequences(folder)
            except (OSError, ValueError) as e:
                raise ValueError(f"{what}: {e}") from None
            if not seqs:
                raise ValueError(f"{what}: {folder} holds no sequence (no */groundtruth_rect.txt)")
            return seqs[:n] if what == "data" else seqs
        out = []
        for i in range(n):
            log(f"rendering {what} sequence {i + 1}/{n} ...")
            out.append(ps.make_pursuit_sequence(ps.sequence_seed(seed, i), cfg.sequence_frames, cfg.image_size))
        return out

    train = load(cfg.data, cfg.sequences, cfg.sequence_seed, "data")
    # without export nothing is evaluated: rendering evaluation sequences would only cost time
    use_evals = cfg.eval_sequences and cfg.export
    evals = load(cfg.eval_data, cfg.eval_sequences, cfg.eval_seed, "eval_data") if use_evals else []
    return train, evals


def resume_paths(path: str | os.PathLike) -> tuple[Path, Path]:
    """(run folder, checkpoint) of a run folder or of its ``weights/last.pt``."""
    p = Path(path)
    return (p, p / "weights" / "last.pt") if p.suffix != ".pt" else (p.parent.parent, p)


def _set_threads(threads: int | None) -> None:
    if threads:
        torch.set_num_threads(threads)


def train(
    config: str | os.PathLike | None = None,
    overrides: dict | None = None,
    *,
    resume: str | os.PathLike | None = None,
    project: str | os.PathLike = "runs/track-train",
    name: str = "exp",
    exist_ok: bool = False,
    threads: int | None = None,
    log: Log = LOG.info,
) -> ActionTrainResult:
    """The whole training run of ``uad-track-train``.

    ``config`` is a YAML file or a shipped recipe's name (None: the defaults), updated by
    ``overrides``; the run goes to ``project/name`` (``exp2``, ``exp3`` ... when taken, unless
    ``exist_ok``). With ``resume`` (a run folder or its ``weights/last.pt``) the run continues
    there with its own configuration, updated by ``overrides`` (a longer run, for instance).
    Sequences come from the configuration (:func:`load_training_sequences`). Bad settings or
    files raise ValueError in one line; a run folder in use raises ``RunDirLocked``.
    """
    _set_threads(threads)
    if resume:
        run_dir, last = resume_paths(resume)
        ckpt = read_action_checkpoint(last)  # first, so that a broken file is named as such
        if last.parent.name != "weights":
            raise ValueError(
                f"{last}: not in a run's weights/ folder; --resume takes a run folder or its weights/last.pt"
            )
        cfg = make_config({**ckpt["cfg"], **(overrides or {})}, str(last))
        check_output_folder(run_dir, "--resume")  # a run folder that cannot take a checkpoint fails now
        with RunLock(run_dir):
            sequences, evals = load_training_sequences(cfg, log)
            return train_actions(cfg, sequences, run_dir, evals if cfg.export else (), resume=True, log=log)
    cfg = load_config(config, overrides)
    # checked and locked before any work; removed again when the run fails before it trained (no sequence ...)
    with RunFolder(project, name, exist_ok) as folder:
        sequences, evals = load_training_sequences(cfg, log)
        folder.keep()  # training starts: what it writes is kept, whatever happens from here
        return train_actions(cfg, sequences, folder.path, evals if cfg.export else (), log=log)


def export_run(run: str | os.PathLike, threads: int | None = None) -> Path:
    """A run folder (its ``weights/best.pt``) or a checkpoint -> the ONNX file written beside it."""
    _set_threads(threads)
    run = Path(run)
    return export_best(run if run.suffix == ".pt" else run / "weights" / "best.pt")
