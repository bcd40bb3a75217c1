"""One-call evaluation of a checkpoint, an ONNX file or a model: :func:`val` (``uadlib.val``), and its stages.

``val`` runs three stages that ``uad-val`` calls one by one (so that it can name the set before the
evaluation starts, and report a bad input the way it always has): :func:`resolve_inputs` (load the
model, pick the data, check the classes and the split, settle the input size), :func:`build_loader`
(read the split's images) and :func:`evaluate` (validate, save, return a :class:`ValResults`).
:func:`train` (``uadlib.train``) is the trainer's ``train`` returning a :class:`TrainResults`, its final
metrics from the run folder or, where the trainer wrote none, from :func:`evaluate` on best.pt.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from torch import nn
from torch.utils.data import DataLoader

from uadlib.engine.run_results import TrainResults, ValResults

MIN_IMGSZ = 32
MODEL_TYPES = "a checkpoint path, an ONNX file path or a DetectionModel"


@dataclass
class ValInputs:
    """What an evaluation runs on: the model (torch, or an ONNX file behind the validator's interface),
    the dataset dict (``load_data``'s, single-class applied), the split and the input size.

    ``label`` names the model in messages; ``notes`` are warnings about the inputs (an input size
    rounded up to the stride) for the caller to show.
    """

    model: Any
    label: str
    data: dict[str, Any]
    split: str
    imgsz: int | tuple[int, int]
    notes: list[str] = field(default_factory=list)

    @property
    def task(self) -> str:
        return str(getattr(self.model, "task", "detect"))

    @property
    def images(self) -> list:
        return list(self.data.get(self.split) or [])

    @property
    def single_cls(self) -> bool:
        return bool(self.data["single_cls"])

    def describe(self, n_images: int) -> str:
        """``MODEL on DATA.yaml (split, N images[ as one class]), imgsz N`` (uad-val's first line)."""
        single = " as one class" if self.single_cls else ""
        size = self.imgsz if isinstance(self.imgsz, int) else f"{self.imgsz[0]}x{self.imgsz[1]}"
        return f"{self.label} on {self.data['yaml_file']} ({self.split}, {n_images} images{single}), imgsz {size}"


def _load(
    model: Any, device: str, backend: str = "auto", precision: str = "auto"
) -> tuple[Any, str, dict, dict | None]:
    """(model ready to run, its label, what it records of its training data, its training arguments)."""
    if isinstance(model, nn.Module):
        if not hasattr(model, "nc"):
            raise TypeError(f"val: model must be {MODEL_TYPES}, got a {type(model).__name__} without 'nc'")
        return model.to(device), type(model).__name__, {}, None
    if not isinstance(model, str | os.PathLike):
        raise TypeError(f"val: model must be {MODEL_TYPES}, got {type(model).__name__}")
    path = os.fspath(model)
    if path.endswith((".onnx", ".xml")):  # an exported file: ONNX, or its OpenVINO IR
        from uadlib.engine.onnx_backend import OnnxDetector  # lazy: the runtime loads only for exported files

        detector = OnnxDetector(path, backend=backend, precision=precision)  # it records the checkpoint's dataset
        return detector, path, dict(detector.runtime.metadata.get("dataset") or {}), {}
    return _load_checkpoint(path, device)


def _load_checkpoint(path: str, device: str) -> tuple[Any, str, dict, dict | None]:
    from uadlib.engine.data_setup import trained_on
    from uadlib.models.checkpoint import model_from_checkpoint, read_checkpoint

    ckpt = read_checkpoint(path)  # a bare name may be a shipped checkpoint
    return model_from_checkpoint(ckpt, source=path).to(device), path, trained_on(ckpt), ckpt.get("train_args")


Size = int | tuple[int, int]


def as_hw(size: Size) -> tuple[int, int]:
    """An input size, one integer (square) or ``(h, w)``, as ``(h, w)``."""
    return (int(size), int(size)) if isinstance(size, int) else (int(size[0]), int(size[1]))


def _compact(hw: tuple[int, int]) -> Size:
    """``(h, w)`` back to one integer when square (what messages and records have always shown)."""
    return hw[0] if hw[0] == hw[1] else hw


def _exported_size(model: Any, given: Size | None, label: str, flag: str, backend: str, precision: str) -> Any:
    """An exported model at the size asked for: a fixed input size must be the one given (a one-line
    ValueError naming both and the exact ``flag`` value to pass); a dynamic one is reloaded at ``given``."""
    from uadlib.core.compat import input_size_problem

    if given is None:
        return model
    shape = model.runtime.engine.inputs[0].shape[2:]
    fixed = tuple(shape) if all(isinstance(d, int) for d in shape) else None
    if fixed is not None:
        problem = input_size_problem(label, fixed, as_hw(given), flag)
        if problem:
            raise ValueError(problem)
        return model
    if tuple(model.imgsz) == as_hw(given):
        return model
    from uadlib.engine.onnx_backend import OnnxDetector

    return OnnxDetector(label, backend=backend, precision=precision, imgsz=as_hw(given))


def _imgsz(model: Any, imgsz: Size | None, train_args: dict | None, notes: list[str]) -> Size:
    """The given size, else the ONNX file's, else the checkpoint's training size, else 640; a torch model's
    sides are rounded up to its largest stride (with a note). An exported model's size is its own (checked
    against the given one in :func:`_exported_size`). One integer for a square size, else ``(h, w)``."""
    from uadlib.core.letterbox import round_to_stride

    fixed = getattr(model, "imgsz", None)
    if fixed:
        return _compact(as_hw(fixed))
    hw = as_hw(imgsz or (train_args or {}).get("imgsz") or 640)
    stride = getattr(model, "stride", None)
    if stride is not None:
        step = int(max(float(s) for s in stride))
        rounded = [round_to_stride(v, step, "--imgsz") for v in hw]
        notes.extend(note for _, note in rounded if note)
        hw = (rounded[0][0], rounded[1][0])
    return _compact(hw)


def resolve_inputs(
    model: Any,
    data: str | os.PathLike | None = None,
    imgsz: Size | None = None,
    split: str = "val",
    single_cls: bool | None = None,
    device: str = "cpu",
    backend: str = "auto",
    precision: str = "auto",
    *,
    size_flag: str = "imgsz",
) -> ValInputs:
    """Load ``model`` and pick what to evaluate it on (see :func:`val` for the defaults).

    Raises FileNotFoundError / ValueError / KeyError for an unreadable model or data (one line naming
    the file), :class:`~uadlib.engine.validator.ClassCountMismatch` (naming the data's classes) when
    the class counts differ outside a single-class evaluation, ValueError for an empty split or an
    ``imgsz`` other than an exported file's fixed size (the message names the value to pass as
    ``size_flag``: ``--imgsz`` for uad-val).
    """
    from uadlib.core.provenance import run_folder_of
    from uadlib.engine.data_setup import eval_dataset
    from uadlib.engine.validator import ClassCountMismatch, check_class_count

    loaded, label, trained, train_args = _load(model, device, backend, precision)
    if hasattr(loaded, "runtime"):  # an exported file: its input size is its own
        loaded = _exported_size(loaded, imgsz, label, size_flag, backend, precision)
    # a recorded relative dataset path is relative to the run folder of the file that recorded it
    base = run_folder_of(model) if isinstance(model, str | os.PathLike) else None
    d = eval_dataset(os.fspath(data) if data is not None else None, single_cls, trained, base)
    try:
        check_class_count(loaded.nc, d["nc"], d["single_cls"], model_label=label, data_label=str(d["yaml_file"]))
    except ClassCountMismatch as e:
        e.args = (f"{e} ({', '.join(d['names'])})",)  # what the classes are, for the message
        raise
    inputs = ValInputs(loaded, label, d, split, 0)
    if not inputs.images:
        raise ValueError(f"{d['yaml_file']}: split {split!r} is empty or missing")
    inputs.imgsz = _imgsz(loaded, imgsz, train_args, inputs.notes)
    return inputs


def build_loader(inputs: ValInputs, batch: int = 16, workers: int = 2) -> DataLoader:
    """The split's letterboxed images, unaugmented, in a loader (ValueError: none usable); ``.dataset`` holds them."""
    from uadlib.data import YOLODataset, build_dataloader

    d = inputs.data
    h, w = as_hw(inputs.imgsz)
    dataset = YOLODataset(
        inputs.images,
        imgsz=max(h, w),
        shape=(h, w),
        task=inputs.task,
        augment=False,
        nc=None if d["single_cls"] else d["nc"],
        single_cls=d["single_cls"],
        name=inputs.split,
    )
    return build_dataloader(dataset, batch, workers=workers, shuffle=False)


def empty_set_note(inputs: ValInputs, loader: DataLoader) -> str | None:
    """A warning when the loaded split holds no labelled object (its metrics would say nothing), else None."""
    from uadlib.core.compat import no_instances_note

    dataset: Any = loader.dataset
    if sum(len(lab["cls"]) for lab in dataset.labels):
        return None
    return no_instances_note(str(inputs.data["yaml_file"]), inputs.split, len(dataset))


def evaluate(
    inputs: ValInputs,
    loader: DataLoader,
    *,
    conf: float = 0.001,
    iou: float = 0.7,
    max_det: int = 300,
    device: str = "cpu",
    project: str | os.PathLike | None = "runs/val",
    name: str = "exp",
    save_json: bool = False,
    plots: bool = True,
    protocol: str = "yolo",
    verbose: bool = False,
    progress: bool = False,
) -> ValResults:
    """Validate ``inputs.model`` on ``loader``; the files go to a new ``project/name`` folder (``exp2``, ``exp3``
    ... when taken; none with ``project=None``), which a failed evaluation leaves behind only if it wrote into it."""
    from uadlib.core.files import increment_path
    from uadlib.engine.validator import to_jsonable, validate

    save_dir = increment_path(Path(project) / name) if project is not None else None
    try:
        results = validate(
            inputs.model,
            loader,
            names=inputs.data["names"],
            conf=conf,
            iou=iou,
            max_det=max_det,
            device=device,
            save_dir=save_dir,
            plots=plots,
            save_json=save_json,
            verbose=verbose,
            obb=inputs.task == "obb",
            progress=progress,
            single_cls=inputs.single_cls,
            protocol=protocol,
        )
    except BaseException:
        if save_dir is not None and save_dir.is_dir() and not any(save_dir.iterdir()):
            save_dir.rmdir()  # a failed evaluation leaves no empty run folder behind
        raise
    return ValResults.from_dict(to_jsonable(results), table=results["table"], save_dir=save_dir)


def _size_ok(imgsz: Any) -> bool:
    sides = list(imgsz) if isinstance(imgsz, tuple | list) else [imgsz]
    usable = all(isinstance(v, int) and not isinstance(v, bool) and v >= MIN_IMGSZ for v in sides)
    return len(sides) in (1, 2) and usable


def _check_options(imgsz: Size | None, split: str, protocol: str, device: str) -> None:
    """The options a wrong value of would fail late or obscurely, checked first (one-line ValueError)."""
    from uadlib.engine.distributed import select_device
    from uadlib.engine.validator import VAL_PROTOCOLS

    if imgsz is not None and not _size_ok(imgsz):
        raise ValueError(f"val: imgsz must be an integer >= {MIN_IMGSZ} or (h, w) of those, got {imgsz!r}")
    if split not in ("train", "val", "test"):
        raise ValueError(f"val: split must be one of train, val, test, got {split!r}")
    if protocol not in VAL_PROTOCOLS:
        raise ValueError(f"val: protocol must be one of {', '.join(VAL_PROTOCOLS)}, got {protocol!r}")
    select_device(device)  # ValueError naming the device


def val(
    model: Any,
    data: str | os.PathLike | None = None,
    imgsz: Size | None = None,
    split: str = "val",
    *,
    single_cls: bool | None = None,
    batch: int = 16,
    conf: float = 0.001,
    iou: float = 0.7,
    max_det: int = 300,
    workers: int = 2,
    device: str = "cpu",
    project: str | os.PathLike | None = "runs/val",
    name: str = "exp",
    save_json: bool = False,
    plots: bool = True,
    protocol: str = "yolo",
    verbose: bool = False,
    progress: bool = False,
    backend: str = "auto",
    precision: str = "auto",
) -> ValResults:
    """Evaluate a detector on a dataset split, as ``uad-val`` does; returns a :class:`ValResults`.

    Args:
        model: a uadlib checkpoint (``best.pt``, or the bare name of a shipped one such as
            ``uad-yolov8-flight.pt``), an ONNX file exported by uadlib (``.onnx``: run through
            ``uadlib.runtime``, its NMS included), or a ``DetectionModel`` (moved to ``device``).
        data: a dataset YAML or a name in ``configs/data/``; default: the data a checkpoint (or the
            checkpoint an ONNX file was exported from) was trained on, else the synthetic UAD set.
        imgsz: input size, one integer or ``(h, w)``; default: the ONNX file's, else the checkpoint's
            training size, else 640; rounded up to the model's largest stride with a warning. An exported
            file with a fixed input size takes that size only.
        split: ``"train"``, ``"val"`` or ``"test"``.
        single_cls: evaluate every class as one; default: as the checkpoint was trained.
        project, name: the files (``metrics.json``, the plots with ``plots``, ``predictions.json``
            with ``save_json``) go to a new folder ``project/name`` (``exp2`` ... when taken);
            ``project=None`` writes nothing.
        protocol: ``"yolo"``, ``"coco"`` or ``"both"`` (see docs/metrics.md).
        verbose: print the metrics table and the speeds; progress: a progress bar.
        backend, precision: for an exported file, the engine and precision (``uadlib.runtime.Detector``'s;
            bf16 and int8 only where the file's measured records vouch for them).

    Raises:
        ValueError: an option out of range, unusable data or model file, an empty split, or class
            counts that differ (:class:`~uadlib.engine.validator.ClassCountMismatch`).
        FileNotFoundError / KeyError: a missing model or data file, a checkpoint without weights.
        TypeError: ``model`` of none of the types above.
    """
    _check_options(imgsz, split, protocol, device)
    inputs = resolve_inputs(model, data, imgsz, split, single_cls, device, backend, precision)
    for note in inputs.notes:
        warnings.warn(note, UserWarning, stacklevel=2)
    loader = build_loader(inputs, batch, workers)
    empty = empty_set_note(inputs, loader)
    if empty:
        warnings.warn(empty, UserWarning, stacklevel=2)
    return evaluate(
        inputs,
        loader,
        conf=conf,
        iou=iou,
        max_det=max_det,
        device=device,
        project=project,
        name=name,
        save_json=save_json,
        plots=plots,
        protocol=protocol,
        verbose=verbose,
        progress=progress,
    )


def train(cfg: Any = None, **overrides: Any) -> TrainResults:
    """Train as :func:`uadlib.engine.train` does (a config mapping or recipe path, keyword overrides on top)
    and return a :class:`TrainResults`: the run folder, ``best`` / ``last``, the epochs and the final
    validation of best.pt.

    The trainer writes that validation to the run's ``metrics.json`` when ``plots`` or ``verbose`` is
    on; otherwise (and only when the run validates: ``val`` on, a validation split) best.pt is
    evaluated here, with the run's ``conf``, ``iou``, ``max_det``, ``batch`` and ``workers``, writing
    no file.
    """
    from uadlib.engine.trainer import train as run_training

    run = Path(run_training(cfg, **overrides))
    results = TrainResults.from_run(run)
    if results.metrics is None and results.best is not None:
        results = TrainResults.from_run(run, metrics=_final_validation(results.best))
    return results


def _final_validation(best: Path) -> ValResults | None:
    """best.pt evaluated with the settings it was trained with, or None when the run did not validate."""
    from uadlib.engine.data_setup import eval_dataset, trained_on
    from uadlib.engine.distributed import select_device
    from uadlib.models.checkpoint import read_checkpoint

    ckpt = read_checkpoint(best)
    args = ckpt.get("train_args") or {}
    if not args.get("val", True) or not eval_dataset(None, None, trained_on(ckpt)).get("val"):
        return None  # the run did not validate (switched off, or no validation split)
    inputs = resolve_inputs(str(best), device=str(select_device(args.get("device"))))
    device = str(next(inputs.model.parameters()).device)
    loader = build_loader(inputs, int(args.get("batch") or 16), int(args.get("workers") or 0))
    return evaluate(
        inputs,
        loader,
        conf=float(args.get("conf", 0.001)),
        iou=float(args.get("iou", 0.7)),
        max_det=int(args.get("max_det", 300)),
        device=device,
        project=None,
        plots=False,
    )
