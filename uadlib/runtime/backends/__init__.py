"""The inference engines behind :class:`~uadlib.runtime.Detector`, one small module each, one interface.

``load_backend(name, path, threads, precision)`` returns a :class:`Backend`: what the model takes
(:class:`InputSpec`), the static shape of its first output when it has one, the file's metadata as
raw strings, and ``run(x) -> first output``. ``onnxruntime`` (always installed) runs ONNX files;
``openvino`` (the optional extra ``uadlib[openvino]``) runs ONNX files and OpenVINO IR (``.xml`` +
``.bin``). Nothing here imports torch.
"""

from __future__ import annotations

import importlib.util
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from uadlib.runtime.errors import RuntimeInputError

BACKENDS = ("onnxruntime", "openvino")
# Compute precisions a Detector can be asked for; "int8" is the calibrated int8 export (a file of its own).
PRECISIONS = ("fp32", "bf16", "int8")
IR_SUFFIX = ".xml"
OPENVINO_EXTRA = "openvino is not installed: pip install 'uadlib[openvino]' (or pip install openvino)"


@dataclass(frozen=True)
class InputSpec:
    """One model input: its name, its shape (an int per static axis, None per dynamic one), its element type
    as the engine names it, and the numpy dtype to feed (None for a type a detector cannot take)."""

    name: str
    shape: tuple[int | None, ...]
    type_name: str
    dtype: type | None


class Backend(Protocol):
    """What :class:`~uadlib.runtime.Detector` needs of an engine."""

    name: str
    precision: str  # the compute precision the engine reports after loading ("fp32", "bf16", ...)
    inputs: list[InputSpec]
    output_shape: tuple[int | None, ...]
    metadata: dict[str, str]

    def run(self, x: np.ndarray) -> np.ndarray:
        """The first output of the model on ``x`` (already of the input's dtype)."""
        ...


def openvino_installed() -> bool:
    return importlib.util.find_spec("openvino") is not None


def is_ir(path: str | os.PathLike) -> bool:
    """An OpenVINO IR file (``model.xml``, its weights in ``model.bin`` beside it)."""
    return Path(path).suffix.lower() == IR_SUFFIX


def check_file(path: Path) -> None:
    if not path.is_file():
        raise RuntimeInputError(f"{path}: no such model file" if not path.exists() else f"{path}: not a file")


def first_line(e: BaseException, limit: int = 160) -> str:
    text = (str(e).strip().splitlines() or [""])[0]
    return f"{type(e).__name__}: {text[:limit]}{'...' if len(text) > limit else ''}"


def load_backend(
    name: str,
    path: Path,
    threads: int | None = None,
    precision: str = "fp32",
    providers=None,
    model=None,
    spinning: bool = True,
) -> Backend:
    """Load ``path`` in the engine ``name`` at ``precision`` ("fp32", or "bf16" in OpenVINO).

    ``precision`` is the compute precision asked of the engine; a quantized (int8) or fp16 file runs
    as stored with "fp32" asked. ``providers`` are onnxruntime execution providers; ``model`` an
    OpenVINO model already read from ``path``; ``spinning=False`` keeps onnxruntime's idle workers from
    busy-waiting (OpenVINO's CPU plugin decides that itself).
    """
    check_file(path)
    if name == "onnxruntime":
        if is_ir(path):
            raise RuntimeInputError(f"{path}: an OpenVINO IR file runs in OpenVINO only (backend='openvino')")
        if precision == "bf16":
            raise RuntimeInputError("precision 'bf16' runs in OpenVINO only (backend='openvino')")
        from uadlib.runtime.backends.onnxruntime import OrtBackend

        return OrtBackend(path, threads, providers, spinning)
    if name == "openvino":
        if not openvino_installed():
            raise RuntimeInputError(OPENVINO_EXTRA)
        if providers:
            raise RuntimeInputError("providers are onnxruntime execution providers; OpenVINO runs on its CPU plugin")
        from uadlib.runtime.backends.openvino import OpenVinoBackend

        return OpenVinoBackend(path, threads, precision, model)
    raise RuntimeInputError(f"backend must be one of auto, {', '.join(BACKENDS)}, got {name!r}")


__all__ = [
    "BACKENDS",
    "OPENVINO_EXTRA",
    "PRECISIONS",
    "Backend",
    "InputSpec",
    "is_ir",
    "load_backend",
    "openvino_installed",
]
