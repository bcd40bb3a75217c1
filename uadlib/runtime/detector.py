"""An exported detector run by onnxruntime or OpenVINO: ``Detector(path)(image) -> detections``, no torch."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from uadlib.core.compat import DETECTOR, format_size, input_size_problem, kind_problem, onnx_kind
from uadlib.runtime.backends import Backend, is_ir, load_backend, openvino_installed
from uadlib.runtime.backends.choice import Choice, check_names, choose
from uadlib.runtime.backends.cpu import cpu_info
from uadlib.runtime.base import DetectorBase
from uadlib.runtime.decode import TASKS, OutputLayout, end2end_detections, infer_layout, to_canonical
from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.metadata import normalize_names, parse_imgsz, parse_metadata
from uadlib.runtime.nms import non_max_suppression, non_max_suppression_obb


class Detector(DetectorBase):
    """A detector exported to ONNX (or OpenVINO IR), run with onnxruntime or OpenVINO on numpy arrays.

    ``Detector(path)(bgr_image)`` returns an :class:`~uadlib.runtime.ImageResult` (a list of
    :class:`~uadlib.runtime.Detection` or :class:`~uadlib.runtime.OrientedDetection` in the
    image's pixels); a list of images gives a list of those.

    Args:
        path: the ONNX file, or an OpenVINO IR ``.xml`` (its ``.bin`` beside it); uadlib writes class
            names, task, input size and strides into both.
        conf, iou: confidence and NMS IoU thresholds.
        threads: onnxruntime intra-op threads (None: onnxruntime's default, all cores).
        providers: onnxruntime execution providers (default ``["CPUExecutionProvider"]``).
        names: class names (list or {id: name}) for a file without metadata; overrides the file's.
        imgsz: input size (int or (h, w)); must equal the file's fixed input size if it has one,
            needed for a file with dynamic spatial axes and no recorded size.
        task: ``"detect"`` or ``"obb"`` for a file without metadata (default ``"detect"``).
        classes, agnostic, multi_label, max_det, max_nms, rotated_iou, batch: see
            :class:`~uadlib.runtime.base.DetectorBase`.
        backend: ``"onnxruntime"``, ``"openvino"`` (``pip install 'uadlib[openvino]'``) or ``"auto"``.
        precision: ``"fp32"``, ``"bf16"`` (OpenVINO), ``"int8"`` (the calibrated int8 export) or
            ``"auto"``: the fastest the CPU runs natively among those the file's ``precision_checks``
            vouch for (:mod:`uadlib.runtime.backends.choice`); :meth:`describe` says what ran and why.
        require_record: False runs an explicitly asked bf16/int8 without a passing accuracy record
            (what :func:`uadlib.export.precision.measure_precisions` does to measure it).
        spinning: onnxruntime's intra-op workers busy-wait between runs (its default: the fastest
            back-to-back inference). False frees the cores the moment a run ends, for a frame's other
            stages: uad-avoid's pipeline runs SGBM and the planner on the same cores (docs/avoid.md).
    Raises:
        RuntimeInputError: a missing or unreadable file, no class names, a size mismatch, an output
            that does not fit the task and classes, a bad setting, a reduced precision without a
            passing accuracy record, or OpenVINO asked for and not installed.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        conf: float = 0.25,
        iou: float = 0.7,
        threads: int | None = None,
        providers: Sequence | None = None,
        names=None,
        imgsz=None,
        task: str | None = None,
        classes: Sequence[int] | None = None,
        agnostic: bool = False,
        multi_label: bool = False,
        max_det: int = 300,
        max_nms: int = 30000,
        rotated_iou: str = "probiou",
        batch: int = 8,
        backend: str = "auto",
        precision: str = "auto",
        require_record: bool = True,
        spinning: bool = True,
    ):
        super().__init__(conf, iou, classes, agnostic, multi_label, max_det, max_nms, rotated_iou, batch)
        self.path = Path(path)
        self.engine, self.choice = self._load(threads, providers, backend, precision, require_record, spinning)
        self.session = getattr(self.engine, "session", None)  # the onnxruntime session (None in OpenVINO)
        wrong_kind = kind_problem(str(self.path), onnx_kind(self.metadata), DETECTOR, "the detector runtime")
        if wrong_kind:  # before the names: an action network has none, and "export it" would mislead
            raise RuntimeInputError(wrong_kind)
        self.names = self._resolve_names(names)
        self.task = self._resolve_task(task)
        # NMS-free files (YOLOv10) output final (B, max_det, 6) detections; their metadata says so
        self.end2end = self.metadata.get("end2end") is True
        inputs = self.engine.inputs
        if len(inputs) != 1 or len(inputs[0].shape) != 4:
            shapes = [tuple(i.shape) for i in inputs]
            raise RuntimeInputError(f"{self.path}: expected one (N, 3, H, W) image input, found {shapes}")
        inp = inputs[0]
        if inp.dtype is None:
            raise RuntimeInputError(
                f"{self.path}: input {inp.name!r} has type {inp.type_name}; expected float or float16"
            )
        if isinstance(inp.shape[1], int) and inp.shape[1] != 3:
            raise RuntimeInputError(f"{self.path}: input takes {inp.shape[1]} channels; only 3-channel models run")
        self.input_name, self.input_dtype = inp.name, inp.dtype
        self.fixed_batch = inp.shape[0] if isinstance(inp.shape[0], int) else None
        self.imgsz = self._resolve_imgsz(inp.shape, imgsz)
        stride = self.metadata.get("stride")
        self.stride = [float(v) for v in stride] if isinstance(stride, list) else []
        self._check_classes()
        out_shape = self.engine.output_shape
        self._layout: OutputLayout | None = None
        if all(isinstance(d, int) for d in out_shape[1:]):
            self._layout = infer_layout(out_shape, self.task, self.nc, self.end2end)

    # ------------------------------------------------------------------ engine and precision
    def _load(
        self, threads: int | None, providers, backend: str, precision: str, require_record: bool, spinning: bool
    ) -> tuple[Backend, Choice]:
        """Read the file's metadata, settle the backend and precision (:func:`choose`), load the engine."""
        check_names(backend, precision)
        path, model, engine = self.path, None, None
        if backend == "openvino" or is_ir(path):
            from uadlib.runtime.backends.openvino import read_model, rt_metadata

            if not openvino_installed():
                from uadlib.runtime.backends import OPENVINO_EXTRA

                raise RuntimeInputError(OPENVINO_EXTRA)
            if not path.is_file():
                raise RuntimeInputError(f"{path}: no such model file" if not path.exists() else f"{path}: not a file")
            model = read_model(path)
            raw = rt_metadata(model)
        else:
            engine = load_backend("onnxruntime", path, threads, "fp32", providers, spinning=spinning)
            raw = engine.metadata
        self.metadata = parse_metadata(raw)
        stored = self.metadata.get("precision")
        choice = choose(
            backend,
            precision,
            stored=stored if stored in ("fp16", "int8") else "fp32",
            records=self.metadata.get("precision_checks"),
            ir=is_ir(path),
            cpu=cpu_info(),
            openvino=openvino_installed(),
            where=str(path),
            vouch=require_record,
        )
        if engine is None or choice.backend != engine.name:
            engine = load_backend(choice.backend, path, threads, choice.hint, providers, model=model, spinning=spinning)
        return engine, choice

    @property
    def backend(self) -> str:
        """The engine that runs the model: ``"onnxruntime"`` or ``"openvino"``."""
        return self.engine.name

    @property
    def precision(self) -> str:
        """The precision chosen: ``"fp32"``, ``"bf16"``, ``"int8"`` (or ``"fp16"`` for a half file)."""
        return self.choice.precision

    def describe(self) -> str:
        """One line: the backend and precision that run, and why (see :mod:`uadlib.runtime.backends.choice`)."""
        line = f"{self.backend} {self.precision}: {self.choice.reason}"
        if self.choice.hint != self.engine.precision:  # e.g. OpenVINO's bf16 hint on a CPU without bf16
            line += f" (the engine computes at {self.engine.precision} on this CPU: {cpu_info().model})"
        return line

    # ------------------------------------------------------------------ metadata
    def _resolve_names(self, names) -> list[str]:
        if names is not None:
            out = normalize_names(names, "names")
        elif "names" in self.metadata:
            out = normalize_names(self.metadata["names"], f"{self.path}: metadata names")
        else:
            raise RuntimeInputError(
                f"{self.path}: no uadlib metadata (class names) in the file; export it with "
                f"uad-export or pass names=[...]"
            )
        nc = self.metadata.get("nc")
        if names is None and isinstance(nc, int) and nc != len(out):
            raise RuntimeInputError(f"{self.path}: metadata says nc={nc} but lists {len(out)} names")
        return out

    def _resolve_task(self, task: str | None) -> str:
        recorded = self.metadata.get("task")
        if task is not None and task not in TASKS:
            raise RuntimeInputError(f"task must be one of {', '.join(TASKS)}, got {task!r}")
        if recorded is not None and recorded not in TASKS:
            raise RuntimeInputError(f"{self.path}: metadata task {recorded!r} is not one of {', '.join(TASKS)}")
        if task is not None and recorded is not None and task != recorded:
            raise RuntimeInputError(f"{self.path}: the file is a {recorded!r} model; task={task!r} given")
        return task or recorded or "detect"

    def _resolve_imgsz(self, shape, imgsz) -> tuple[int, int]:
        fixed = tuple(shape[2:]) if all(isinstance(d, int) for d in shape[2:]) else None
        asked = parse_imgsz(imgsz, "imgsz") if imgsz is not None else None
        recorded = (
            parse_imgsz(self.metadata["imgsz"], f"{self.path}: metadata imgsz") if "imgsz" in self.metadata else None
        )
        if fixed is not None:
            problem = input_size_problem(str(self.path), fixed, asked, "imgsz")
            if problem:  # images are letterboxed to the file's size: leaving imgsz out always works
                raise RuntimeInputError(problem)
            return fixed
        size = asked or recorded
        if size is None:
            raise RuntimeInputError(f"{self.path}: the input size is dynamic and the file records none; pass imgsz")
        stride = self.metadata.get("stride")
        step = int(max(stride)) if isinstance(stride, list) and stride else 1
        if size[0] % step or size[1] % step:
            raise RuntimeInputError(
                f"{self.path}: imgsz {size[0]}x{size[1]} is not a multiple of the model's largest stride {step}"
            )
        return size

    def forward(self, x: np.ndarray) -> np.ndarray:
        """The model alone: a (B, 3, H, W) float input in [0, 1] -> the canonical (B, 4 + nc [+ 1], A) output
        (for an end-to-end file, its (B, max_det, 6) detections).

        A file exported with a fixed batch of one runs the batch image by image. This is the step
        ``uad-val X.onnx`` times as inference; NMS then follows on the canonical output.
        """
        if tuple(x.shape[2:]) != self.imgsz:
            raise RuntimeInputError(
                f"{self.path}: exported for {format_size(self.imgsz)} input (height x width), got "
                f"{x.shape[2]}x{x.shape[3]}; letterbox the images to {format_size(self.imgsz)}"
            )
        if self.fixed_batch not in (None, 1, x.shape[0]):
            raise RuntimeInputError(f"{self.path}: exported for batch {self.fixed_batch}, got {x.shape[0]}")
        if self.fixed_batch == 1 and x.shape[0] > 1:
            raw = np.concatenate([self._infer(x[i : i + 1]) for i in range(x.shape[0])], 0)
        else:
            raw = self._infer(x)
        if self._layout is None:
            self._layout = infer_layout(raw.shape, self.task, self.nc, self.end2end)
        return to_canonical(raw, self._layout)

    # ------------------------------------------------------------------ backend steps
    def _infer(self, x: np.ndarray) -> np.ndarray:
        if x.dtype != self.input_dtype:
            x = x.astype(self.input_dtype)
        return self.engine.run(x)

    def _suppress(self, raw: np.ndarray, n: int) -> list[np.ndarray]:
        if self._layout is None:
            self._layout = infer_layout(raw.shape, self.task, self.nc, self.end2end)
        pred = to_canonical(raw[:n], self._layout)
        if self._layout.end2end:  # the file already selected its detections: threshold only
            return end2end_detections(pred, self.conf, self.classes, self.max_det)
        nms = non_max_suppression_obb if self.task == "obb" else non_max_suppression
        return nms(pred, **self._nms_kwargs())

    @property
    def providers(self) -> list[str]:
        """onnxruntime's execution providers of the session ([] in OpenVINO)."""
        return self.session.get_providers() if self.session is not None else []

    def __repr__(self) -> str:
        batch = self.fixed_batch or "dynamic"
        return (
            f"Detector({str(self.path)!r}, task={self.task!r}, nc={self.nc}, imgsz={self.imgsz}, "
            f"batch={batch}, conf={self.conf}, iou={self.iou}, backend={self.backend!r}, precision={self.precision!r})"
        )
