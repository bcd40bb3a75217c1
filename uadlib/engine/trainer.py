"""The detector trainer: one config in, a run directory with weights, logs and plots out.

The recipe is the YOLO ecosystem's (SGD with Nesterov momentum, three parameter groups, warm-up,
linear or cosine decay, gradient accumulation to a nominal batch, EMA, AMP on CUDA) with paper
000's hyperparameters as defaults (Section 4.2.1). See docs/training.md for every key.
"""

from __future__ import annotations

import gc
import shutil
import time
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, cast

import torch
import torch.distributed as dist
from torch import nn

from uadlib.core import files
from uadlib.core.files import RunDirLocked, RunFolder, RunLock, remove_orphan_temps, set_aside
from uadlib.core.letterbox import round_to_stride
from uadlib.core.log import LOGGER as LOG  # the run's messages (levels and handlers: uadlib.core.log)
from uadlib.engine import checkpoints as ck
from uadlib.engine.callbacks import Callback, CallbackError, Callbacks, epoch_info
from uadlib.engine.config import RESUME_OVERRIDABLE, TrainConfigError, dump_config, epoch_budget, resolve_config
from uadlib.engine.criterion import build_criterion
from uadlib.engine.data_setup import (
    build_train_loader,
    build_val_loader,
    dataset_record,
    resolve_dataset,
    thread_count,
    worker_count,
)
from uadlib.engine.distributed import DistContext, barrier, broadcast, cleanup, setup_distributed
from uadlib.engine.ema import ModelEMA, unwrap
from uadlib.engine.guard import NonFiniteGuard, NonFiniteLossError
from uadlib.engine.loggers import build_loggers
from uadlib.engine.loop import EpochLoop, LoopParts, LoopSettings
from uadlib.engine.optim import build_optimizer, lr_factor
from uadlib.engine.pretrained import load_pretrained
from uadlib.engine.results import ResultsCSV, plot_results
from uadlib.engine.state import all_finite, deterministic_mode, rng_state, seed_everything, set_rng_state
from uadlib.engine.validator import validate
from uadlib.models import DetectionModel, build_model, load_model
from uadlib.models.checkpoint import atomic_save, checkpoint_dict


class Trainer:
    """Trains a detector described by a config (see :mod:`uadlib.engine.config`).

    ``Trainer(cfg).fit()`` returns the run directory. ``Trainer.resume(run_dir).fit()`` continues an
    interrupted run from its ``weights/last.pt`` exactly where it stopped. ``setup()`` builds
    everything without training (called by ``fit``); the built parts are attributes
    (``model``, ``ema``, ``optimizer``, ``criterion``, ``train_loader``, ``val_loader``, ``run_dir`` ...).

    ``callbacks`` (``{event: fn or [fn, ...]}``) and :meth:`add_callback` hook functions into the run
    (:mod:`uadlib.engine.callbacks`); a callback sets ``trainer.stop = True`` to end the run after the
    current epoch.
    """

    def __init__(
        self,
        cfg: Mapping[str, Any] | str | Path | None = None,
        overrides=None,
        *,
        callbacks: Mapping[str, Callback | Iterable[Callback]] | None = None,
        _resume: tuple[dict, Path] | None = None,
    ):
        self.cfg = resolve_config(cfg, overrides)
        self._resume = _resume
        self.callbacks = Callbacks(callbacks)
        for logger in build_loggers(self.cfg["loggers"]):  # first: they log an epoch before a user callback fails
            self.callbacks.add_object(logger, first=True)
        self.stop = False  # set by a callback: the run ends after the current epoch
        self.ctx: DistContext | None = None  # set by setup()
        self.start_epoch, self.best_fitness, self.best_epoch = 0, float("-inf"), -1
        self.run_dir: Path | None = None  # set by setup()
        self._built = False
        self._lock: RunLock | None = None  # rank 0 owns the run directory while the run lasts
        self._created: Path | None = None  # the run directory, when this run made it (removed if it never starts)
        self._threads: tuple[int, str, int] | None = None  # (threads, why, torch's setting before)

    @property
    def _ctx(self) -> DistContext:
        """The distributed context; only after :meth:`setup`."""
        if self.ctx is None:
            raise RuntimeError("Trainer: call setup() (or fit()) first: the distributed context is not set up")
        return self.ctx

    @property
    def _run_dir(self) -> Path:
        """The run directory; only after :meth:`setup`."""
        if self.run_dir is None:
            raise RuntimeError("Trainer: call setup() (or fit()) first: the run directory is not made yet")
        return self.run_dir

    def add_callback(self, event: str, fn: Callback) -> None:
        """Call ``fn(trainer, *args)`` at ``event`` (see :data:`uadlib.engine.callbacks.EVENTS`); rank 0 only."""
        self.callbacks.add(event, fn)

    def _emit(self, event: str, *args: Any) -> None:
        """Run the callbacks of ``event`` (rank 0); a failure says what the run directory still holds."""
        if not self.main:
            return
        try:
            self.callbacks.run(event, self, *args)
        except CallbackError as e:
            raise CallbackError(f"{e}; {self._checkpoint_note()}") from e.__cause__

    @classmethod
    def resume(
        cls,
        run: str | Path,
        overrides: Mapping[str, Any] | None = None,
        callbacks: Mapping[str, Callback | Iterable[Callback]] | None = None,
    ) -> Trainer:
        """Continue the run in ``run`` (a run directory or its last.pt); only run-time keys may change."""
        try:
            ckpt, run_dir = ck.read_resume(run)
        except ValueError as e:  # an unreadable or foreign checkpoint: name it, and what else is there
            raise TrainConfigError(str(e)) from None
        cfg = dict(ckpt["train_state"]["cfg"])
        bad = sorted(set(overrides or {}) - set(RESUME_OVERRIDABLE))
        if bad:
            raise TrainConfigError(
                f"a resumed run keeps its config; only {RESUME_OVERRIDABLE} may be overridden, not {bad}"
            )
        cfg.update(overrides or {})
        return cls(cfg, callbacks=callbacks, _resume=(ckpt, run_dir))

    @property
    def finished(self) -> bool:
        """A resumed run whose checkpoint is already at its last epoch: there is nothing left to train."""
        if self._resume is None:
            return False
        return int(self._resume[0]["train_state"]["epoch"]) + 1 >= epoch_budget(self.cfg)

    # ------------------------------------------------------------------ building
    def setup(self) -> Trainer:
        """Build everything; a bad config value (device, data, loss keys ...) raises TrainConfigError."""
        if self._built:
            return self
        try:
            self._setup()
        except (TrainConfigError, RunDirLocked):
            self._abandon()
            raise
        except ValueError as e:  # a value the config check cannot see (no such device, unusable data ...)
            self._abandon()
            raise TrainConfigError(str(e)) from None
        except BaseException:
            self._abandon()
            raise
        self._built = True
        return self

    def _setup(self) -> None:
        cfg = self.cfg
        self.ctx = ctx = setup_distributed(cfg["device"])
        self.device, self.main = ctx.device, ctx.main
        if self.main:  # a project= or name= that cannot take the run fails now, before the data and model load
            files.check_output_folder(self._resume[1] if self._resume else cfg["project"], "project")
            if self._resume is None:
                files.check_run_name(str(cfg["name"]))
        if cfg["batch"] < ctx.world_size:
            raise TrainConfigError(f"batch {cfg['batch']} is smaller than the world size {ctx.world_size}")
        self.batch_per_rank = cfg["batch"] // ctx.world_size
        self._set_threads()
        seed_everything(cfg["seed"] + ctx.rank)
        self.data = resolve_dataset(cfg, ctx)
        self._build_model()
        self._check_sizes()
        workers = worker_count(cfg["workers"], ctx, self.batch_per_rank)
        self.train_set, self.sampler, self.train_loader = build_train_loader(
            self.data, cfg, ctx, self.task, self.batch_per_rank, workers
        )
        self.val_loader = (
            build_val_loader(self.data, cfg, self.task, self.batch_per_rank * 2, workers)
            if cfg["val"] and ctx.main
            else None
        )
        self._build_optimisation()
        mixed = cfg["mosaic"] or cfg["mixup"]
        if cfg["close_mosaic"] >= cfg["epochs"] and mixed and self._resume is None and self.main:
            warnings.warn(
                f"key 'close_mosaic': {cfg['close_mosaic']} >= epochs {cfg['epochs']}: mosaic and mixup "
                "are off for the whole run",
                UserWarning,
                stacklevel=3,
            )
        self._make_run_dir()
        if self._resume is not None:
            self._load_resume_state(self._resume[0])

    def _set_threads(self) -> None:
        n, why = thread_count(self.cfg["threads"], self._ctx.world_size)
        self._threads = (n, why, torch.get_num_threads())
        torch.set_num_threads(n)

    def _check_sizes(self) -> None:
        """imgsz rounded up to the model's stride (with a warning)."""
        cfg = self.cfg
        imgsz, note = round_to_stride(cfg["imgsz"], int(max(self.model.stride)))
        if note:
            if self.main:
                warnings.warn(f"key 'imgsz': {note}", UserWarning, stacklevel=3)
            cfg["imgsz"] = imgsz

    def _abandon(self) -> None:
        """After a failed setup: remove the run directory this run made (nothing of it is worth keeping), unlock."""
        made = self._created
        if made is not None and not (made / "results.csv").exists() and not any((made / "weights").glob("*.pt")):
            shutil.rmtree(made, ignore_errors=True)
        self._created = None
        self._release()

    def _release(self) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None
        if self._threads is not None:
            torch.set_num_threads(self._threads[2])
            self._threads = None

    def _build_model(self) -> None:
        cfg, d = self.cfg, self.data
        model = build_model(cfg["model"], nc=d["nc"])
        task = d.get("task")
        if task is not None and task != model.task:
            raise TrainConfigError(
                f"{d['yaml_file']}: task {task!r} but the model {cfg['model']!r} is a {model.task!r} model"
            )
        self.task = model.task
        model.names = list(d["names"])
        if cfg["weights"] and self._resume is None:
            load_pretrained(model, cfg["weights"], verbose=self.main and cfg["verbose"])
        self.model = model.to(self.device)
        self.criterion = build_criterion(self.model, cfg)
        self.loss_names = tuple(getattr(self.criterion, "loss_names", ("box_loss", "cls_loss", "dfl_loss")))

    def _build_optimisation(self) -> None:
        cfg = self.cfg
        accumulate = max(round(cfg["nbs"] / cfg["batch"]), 1)
        weight_decay = cfg["weight_decay"] * cfg["batch"] * accumulate / cfg["nbs"]  # the decay per nominal batch
        self.optimizer = build_optimizer(self.model, cfg["optimizer"], cfg["lr0"], cfg["momentum"], weight_decay)
        self.lf = lr_factor(cfg["epochs"], cfg["lrf"], cfg["cos_lr"])
        # the average is only validated and saved, which rank 0 does: the other ranks keep none
        self.ema = ModelEMA(self.model, cfg["ema_decay"], cfg["ema_tau"]) if cfg["ema"] and self.main else None
        use_amp = cfg["amp"] and self.device.type == "cuda"
        self.scaler = torch.amp.GradScaler("cuda") if use_amp else None
        self.guard = NonFiniteGuard(cfg["nan_abort"], enabled_warnings=self.main)
        self.train_model: nn.Module = self.model
        if self._ctx.distributed:
            ids = [self.device.index] if self.device.type == "cuda" else None
            self.train_model = nn.parallel.DistributedDataParallel(self.model, device_ids=ids)

    def _make_run_dir(self) -> None:
        """Make (or reuse) the run directory and own it: rank 0 holds its lock for the run's lifetime.

        A second run into a directory in use is refused (:class:`RunDirLocked`). A fresh run into an
        existing directory (``exist_ok``) keeps the old results.csv aside as ``results.prev-N.csv``;
        temporary files of a killed checkpoint write are removed.
        """
        error = None
        if self.main:
            try:
                self._own_run_dir()
            except RunDirLocked as e:
                error = str(e)
        run_dir_or_error = broadcast(self._ctx, (str(self.run_dir) if self.run_dir else None, error))
        if run_dir_or_error[1]:
            raise RunDirLocked(run_dir_or_error[1])
        self.run_dir = run_dir = Path(run_dir_or_error[0])
        self.wdir = run_dir / "weights"
        if self.main:
            self.wdir.mkdir(parents=True, exist_ok=True)
            for folder in (run_dir, self.wdir):
                remove_orphan_temps(folder)
            with files.atomic_write(run_dir / "args.yaml", "w", fsync=False, encoding="utf-8") as f:
                f.write(dump_config(self.cfg))
            keep = self._resume[0]["train_state"]["epoch"] + 1 if self._resume else None
            if keep is None:
                set_aside(run_dir / "results.csv")  # a fresh run never appends to another run's log
            self.csv = ResultsCSV(run_dir / "results.csv", keep_until=keep)

    def _own_run_dir(self) -> None:
        if self._resume is not None:
            self.run_dir = self._resume[1]
            self._lock = RunLock(self.run_dir)
            return
        # checks project and name, creates and locks the folder; raises before anything counts as this run's
        folder = RunFolder(self.cfg["project"], str(self.cfg["name"]), bool(self.cfg["exist_ok"]), what="project")
        self.run_dir, self._lock = folder.path, folder.lock
        if folder.created:
            self._created = self.run_dir

    def _load_resume_state(self, ckpt: dict) -> None:
        st = ckpt["train_state"]
        self.model.load_state_dict(st["model"])
        if self.ema is not None:
            self.ema.load(ckpt["model"], st["ema"]["updates"])
        self.optimizer.load_state_dict(st["optimizer"])
        if self.scaler is not None and st.get("scaler"):
            self.scaler.load_state_dict(st["scaler"])
        self.guard.load_state_dict(st.get("guard", {}))
        self.start_epoch = int(st["epoch"]) + 1
        self.best_fitness, self.best_epoch = float(st["best_fitness"]), int(st["best_epoch"])

    # ------------------------------------------------------------------ training
    def fit(self) -> Path:
        """Train (or continue) to ``epochs``; returns the run directory."""
        if self.finished:  # nothing to train; validating again would only repeat the last results
            if self.cfg["verbose"]:
                epochs = epoch_budget(self.cfg)
                LOG.info(f"{self._resume[1]} is complete ({epochs}/{epochs} epochs); nothing to resume")  # type: ignore[index]
            self.run_dir = self._resume[1]  # type: ignore[index]
            return self.run_dir
        loop = None
        with deterministic_mode(self.cfg["deterministic"]):
            try:
                self.setup()
                self._created = None  # the run started: its directory is kept whatever happens now
                self._restore_rng()
                self._log_start()
                self._emit("on_train_start")
                loop = self.epoch_loop()
                for epoch in range(self.start_epoch, epoch_budget(self.cfg)):
                    t0, self._cpu0 = time.perf_counter(), time.process_time()  # wall, and this process's CPU
                    self._emit("on_epoch_start", epoch)
                    try:
                        losses = loop.run(epoch)
                    except NonFiniteLossError as e:
                        raise NonFiniteLossError(f"{e} {self._checkpoint_note()}") from None
                    if self._end_epoch(epoch, losses, t0, time.perf_counter() - t0):
                        break
                self._finish()
                self._emit("on_fit_end", self._run_dir)
            except BaseException as e:
                if self._built and self.main:  # the run had started: loggers close, user handlers see why
                    self.callbacks.run_on_exception(self, e)
                raise
            finally:
                self._release()
                if self.ctx is not None:
                    # the DDP wrapper's reducer must be freed while the process group still exists: freed at
                    # interpreter exit instead, it can wait forever on a gloo thread that needs the GIL
                    loop = None
                    vars(self).pop("train_model", None)
                    gc.collect()
                    cleanup(self.ctx)
        return self._run_dir

    def _checkpoint_note(self) -> str:
        """What the run directory holds now, in words (for an abort message)."""
        last = self.wdir / "last.pt"
        if not last.is_file():
            return f"No checkpoint was written yet ({self.wdir} is empty)."
        note = f"{last} holds the weights of the last finished epoch"
        try:
            note += f" (epoch {int(ck.read_checkpoint(last)['epoch']) + 1})"
        except (ValueError, KeyError, FileNotFoundError):
            pass
        return note + "."

    def epoch_loop(self) -> EpochLoop:
        """The epoch loop over the parts built by :meth:`setup` (as they are now: tests swap some)."""
        parts = LoopParts(
            model=self.model,
            train_model=self.train_model,
            criterion=self.criterion,
            optimizer=self.optimizer,
            loader=self.train_loader,
            lr_factor=self.lf,
            loss_names=self.loss_names,
            guard=self.guard,
            ctx=self._ctx,
            ema=self.ema,
            scaler=self.scaler,
            sampler=self.sampler,
            dataset=self.train_set,
            batch_end=self._batch_end if self.main and self.callbacks.has("on_batch_end") else None,
        )
        return EpochLoop(parts, LoopSettings.from_config(self.cfg))

    def _batch_end(self, epoch: int, batch: int, loss_items: torch.Tensor) -> None:
        self._emit("on_batch_end", epoch, batch, loss_items)

    def _restore_rng(self) -> None:
        if self._resume is None:
            return
        states = self._resume[0]["train_state"]["rng"]
        ctx = self._ctx
        set_rng_state(states[ctx.rank] if len(states) == ctx.world_size else states[0])

    def _end_epoch(self, epoch: int, losses: list[float], t0: float, train_s: float) -> bool:
        """Validate, log, checkpoint, callbacks (rank 0); True when early stopping or a callback ends the run."""
        metrics: dict = {}
        improved, row, fitness = False, {}, 0.0
        if self.main:
            metrics = self._validate()
            seconds = time.perf_counter() - t0
            fitness = metrics["fitness"] if metrics else -sum(losses)
            improved = fitness > self.best_fitness
            if improved:
                self.best_fitness, self.best_epoch = fitness, epoch
            images = len(self.sampler) * self._ctx.world_size  # the samples of all ranks this epoch
            row = {
                "epoch": epoch + 1,
                "time": round(seconds, 3),
                "time/cpu": round(time.process_time() - self._cpu0, 3),
                "time/train": round(train_s, 3),
                "speed/train_images_per_s": round(images / max(train_s, 1e-9), 2),
                **{f"train/{n}": v for n, v in zip(self.loss_names, losses)},
                **{f"metrics/{ck.SCALAR_METRICS[k]}": v for k, v in ck.scalar_metrics(metrics).items()},
                **{f"lr/pg{j}": g["lr"] for j, g in enumerate(self.optimizer.param_groups)},
                "skipped_steps": self.guard.skipped,
            }
            self.csv.append(row)
            self._print_epoch(epoch, losses, metrics, seconds)
        state = self._train_state(epoch)  # collective on every rank (gathers the RNG states)
        failure: CallbackError | None = None
        if state is not None:  # rank 0
            last = self._save(epoch, metrics, improved, state)
            try:
                if last is not None:
                    self._emit("on_checkpoint", last, epoch + 1)
                info = epoch_info(
                    row,
                    epochs=epoch_budget(self.cfg),
                    loss_names=self.loss_names,
                    seconds=time.perf_counter() - t0,
                    fitness=fitness,
                    best_epoch=self.best_epoch,
                    improved=improved,
                )
                self._emit("on_epoch_end", info)
            except CallbackError as e:  # every rank stops: the others learn it with the stop decision
                failure = e
        patience = self.cfg["patience"]
        early = bool(self.main and patience and epoch - self.best_epoch >= patience)
        early, stop, failed = broadcast(self._ctx, (early, bool(self.main and self.stop), failure and str(failure)))
        if failure is not None:
            raise failure
        if failed:
            raise CallbackError(failed)
        if early and self.main and self.cfg["verbose"]:
            LOG.info(f"early stopping: no better fitness for {patience} epochs (best at epoch {self.best_epoch + 1})")
        elif stop and self.main and self.cfg["verbose"]:
            LOG.info(f"stopped by a callback after epoch {epoch + 1}")
        barrier(self._ctx)
        return early or stop

    def _validate(self) -> dict:
        if self.val_loader is None:
            return {}
        model = self.ema.module if self.ema is not None else unwrap(self.model)
        return validate(
            model,
            self.val_loader,
            names=self.data["names"],
            conf=self.cfg["conf"],
            iou=self.cfg["iou"],
            max_det=self.cfg["max_det"],
            device=self.device,
            verbose=False,
        )

    def _train_state(self, epoch: int) -> dict | None:
        """The resumable training state on rank 0 (None on the other ranks)."""
        ctx = self._ctx
        rng: list[dict | None] = [rng_state()]
        if ctx.distributed:
            rng = [None] * ctx.world_size
            dist.all_gather_object(rng, rng_state())
        if not self.main:
            return None
        return {
            "model": {k: v.detach().cpu() for k, v in self.model.state_dict().items()},
            "optimizer": self.optimizer.state_dict(),
            "ema": self.ema.state_dict() if self.ema is not None else {"updates": 0},
            "scheduler": {"epoch": epoch + 1, "lrf": self.cfg["lrf"], "cos_lr": self.cfg["cos_lr"]},
            "scaler": self.scaler.state_dict() if self.scaler is not None else None,
            "epoch": epoch,
            "best_fitness": self.best_fitness,
            "best_epoch": self.best_epoch,
            "guard": self.guard.state_dict(),
            "rng": rng,
            "cfg": dict(self.cfg),
            "world_size": ctx.world_size,
        }

    def _save(self, epoch: int, metrics: dict, improved: bool, state: dict) -> Path | None:
        """Write last.pt (best.pt, epochN.pt); returns last.pt, None when the weights were not finite."""
        # the average is a deep copy of self.model, so a DetectionModel too
        final = cast(DetectionModel, self.ema.module) if self.ema is not None else self.model
        if not (all_finite(final.state_dict()) and all_finite(state["model"])):
            kept = (
                "last.pt keeps the previous epoch"
                if (self.wdir / "last.pt").is_file()
                else "no checkpoint was written yet"
            )
            warnings.warn(
                f"epoch {epoch + 1}: the weights are not finite; not saving them ({kept})", RuntimeWarning, stacklevel=2
            )
            return None
        final.names = list(self.data["names"])
        ckpt = checkpoint_dict(
            final,
            epoch=epoch,
            best_fitness=self.best_fitness,
            metrics=ck.scalar_metrics(metrics),
            train_args=dict(self.cfg),
            dataset=dataset_record(self.data, self.cfg["data"]),
            provenance=ck.run_provenance(self._run_dir, self.data["yaml_file"]),
            train_state=state,
        )
        last = atomic_save(ckpt, self.wdir / "last.pt")
        if improved:
            ck.atomic_copy(last, self.wdir / "best.pt")
        period = self.cfg["save_period"]
        if period and (epoch + 1) % period == 0:
            ck.atomic_copy(last, self.wdir / f"epoch{epoch + 1}.pt")
        return last

    # ------------------------------------------------------------------ reporting
    def _log_start(self) -> None:
        if not (self.main and self.cfg["verbose"]):
            return
        n_params = sum(p.numel() for p in self.model.parameters())
        threads = f", {self._threads[0]} threads ({self._threads[1]})" if self._threads else ""
        LOG.info(
            f"uad-train: {self.cfg['model']} ({n_params:,} parameters, {self.task}, nc={self.data['nc']}) on "
            f"{self.data['yaml_file']} ({len(self.train_set)} training images), {self.device}, "
            f"world size {self._ctx.world_size}, batch {self.cfg['batch']} (nominal {self.cfg['nbs']}){threads}"
        )
        start = f"resuming at epoch {self.start_epoch + 1}" if self.start_epoch else "starting"
        extra = f" and up to {self.cfg['extra_epochs']} more at the final rate" if self.cfg["extra_epochs"] else ""
        LOG.info(f"{start}; {self.cfg['epochs']} epochs{extra}; results in {self.run_dir}")

    def _print_epoch(self, epoch: int, losses: list[float], metrics: dict, seconds: float) -> None:
        if not self.cfg["verbose"]:
            return
        text = " ".join(f"{n.removesuffix('_loss')} {v:.4f}" for n, v in zip(self.loss_names, losses))
        if metrics:
            text += (
                f" | P {metrics['mp']:.3f} R {metrics['mr']:.3f} mAP50 {metrics['map50']:.4f} "
                f"mAP50-95 {metrics['map50_95']:.4f}"
            )
        LOG.info(f"epoch {epoch + 1}/{epoch_budget(self.cfg)}: {text} | {seconds:.1f} s")

    def _finish(self) -> None:
        if not self.main:
            return
        if self.cfg["plots"]:
            plot_results(self._run_dir / "results.csv")
        best = self.wdir / "best.pt"
        if self.val_loader is not None and best.is_file() and (self.cfg["plots"] or self.cfg["verbose"]):
            model = load_model(best).to(self.device)
            if self.cfg["verbose"]:
                LOG.info(f"validating {best} (epoch {self.best_epoch + 1}):")
            validate(
                model,
                self.val_loader,
                names=self.data["names"],
                conf=self.cfg["conf"],
                iou=self.cfg["iou"],
                max_det=self.cfg["max_det"],
                device=self.device,
                save_dir=self.run_dir,
                plots=self.cfg["plots"],
                verbose=self.cfg["verbose"],
            )


def train(
    cfg: Mapping[str, Any] | str | Path | None = None,
    callbacks: Mapping[str, Callback | Iterable[Callback]] | None = None,
    **overrides: Any,
) -> Path:
    """Train a detector from a config mapping or recipe path (keyword overrides on top); returns the run directory.

    ``train()`` alone trains the default model on the synthetic UAD set. Unknown keys raise
    :class:`~uadlib.engine.config.TrainConfigError` with the closest known key. ``callbacks`` maps
    event names to a function or a list of them (:mod:`uadlib.engine.callbacks`).
    """
    return Trainer(cfg, overrides or None, callbacks=callbacks).fit()


def resume(
    run: str | Path, callbacks: Mapping[str, Callback | Iterable[Callback]] | None = None, **overrides: Any
) -> Path:
    """Continue the run in ``run`` (its directory or last.pt) to its configured epochs."""
    return Trainer.resume(run, overrides or None, callbacks=callbacks).fit()
