"""The OpenVINO engine (the optional extra ``uadlib[openvino]``): an ONNX file or an IR compiled for the CPU plugin.

The file's metadata is read from the model's ``rt_info``: OpenVINO's ONNX reader puts the file's
``metadata_props`` under ``framework``; ``uad-export --format openvino`` writes them under
``uadlib`` (:mod:`uadlib.export.openvino`), which wins where both have a key.

``precision`` sets the plugin's ``INFERENCE_PRECISION_HINT`` (``f32`` or ``bf16``). A CPU without
native bf16 compiles the model at f32 whatever the hint says (OpenVINO 2026.5); :attr:`precision`
is what the compiled model reports, so a Detector can say which one ran.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from uadlib.runtime.backends import InputSpec, first_line
from uadlib.runtime.base import positive_int
from uadlib.runtime.errors import RuntimeInputError

METADATA_SECTIONS = ("framework", "uadlib")  # later sections override earlier ones
_HINTS = {"fp32": "f32", "bf16": "bf16"}


def _shape(port) -> tuple[int | None, ...]:
    return tuple(d.get_length() if d.is_static else None for d in port.get_partial_shape())


def _dtype(element_type) -> type | None:
    import openvino as ov  # type: ignore[import-untyped,import-not-found,unused-ignore]

    return {ov.Type.f32: np.float32, ov.Type.f16: np.float16}.get(element_type)


def rt_metadata(model) -> dict[str, str]:
    """The string entries of the model's rt_info sections ``framework`` and ``uadlib`` (uadlib's win)."""
    out: dict[str, str] = {}
    for section in METADATA_SECTIONS:
        if model.has_rt_info([section]):
            for key, value in model.get_rt_info()[section].items():
                out[str(key)] = value.astype(str)
    return out


@functools.cache
def core():
    """The process's one ``openvino.Core``, which every uadlib caller shares.

    OpenVINO's CPU plugin (2026.5) gives the thread that loads it an alternate signal stack of its own,
    and when the plugin is destroyed it puts back the stack it found. Two plugins (one per ``Core``)
    destroyed in the order they were made leave the thread on the first plugin's stack, already freed.
    Python runs its signal handlers on the alternate stack, so the next signal Python handles on that
    thread (Ctrl-C; the SIGCHLD of a PyTorch DataLoader when any child process exits) then kills the process
    with SIGSEGV. With one Core the plugin is made once and kept until the process exits.
    """
    import openvino as ov  # type: ignore[import-untyped,import-not-found,unused-ignore]

    return ov.Core()


def read_model(path: Path):
    """``openvino.Core().read_model``; a one-line :class:`RuntimeInputError` for what cannot be read."""
    if path.suffix.lower() == ".xml" and not path.with_suffix(".bin").is_file():
        raise RuntimeInputError(f"{path}: the IR's weights {path.with_suffix('.bin').name} are missing beside it")
    try:
        return core().read_model(str(path))
    except Exception as e:  # OpenVINO raises RuntimeError (and its own types) for foreign or broken files
        raise RuntimeInputError(f"{path}: not a model OpenVINO can read ({first_line(e)})") from None


def compile_config(threads: int | None, precision: str) -> dict:
    if precision not in _HINTS:
        raise RuntimeInputError(f"OpenVINO runs precision fp32 or bf16, got {precision!r}")
    # No pinning of threads to cores: on cores shared with other work (the avoidance frame's depth, other
    # processes) a pinned thread waits for its busy core; measured 52 ms pinned against 40 unpinned (yolov8n,
    # 160 px, one thread, a loaded 2-core machine), where onnxruntime took 38.
    config: dict = {
        "INFERENCE_PRECISION_HINT": _HINTS[precision],
        "PERFORMANCE_HINT": "LATENCY",
        "ENABLE_CPU_PINNING": False,
    }
    if threads is not None:
        config["INFERENCE_NUM_THREADS"] = positive_int(threads, "threads")
    return config


class OpenVinoBackend:
    """``run(x)``: one synchronous infer request on OpenVINO's CPU plugin; the first output, copied."""

    name = "openvino"

    def __init__(self, path: Path, threads: int | None = None, precision: str = "fp32", model=None):
        import openvino as ov  # type: ignore[import-untyped,import-not-found,unused-ignore]

        model = read_model(path) if model is None else model  # a model already read (for its metadata)
        self.metadata = rt_metadata(model)
        self.inputs = [
            InputSpec(p.get_any_name(), _shape(p), str(p.get_element_type()), _dtype(p.get_element_type()))
            for p in model.inputs
        ]
        self.output_shape = _shape(model.outputs[0])
        try:
            compiled = core().compile_model(model, "CPU", compile_config(threads, precision))
        except RuntimeInputError:
            raise
        except Exception as e:
            raise RuntimeInputError(f"{path}: OpenVINO cannot compile it for the CPU ({first_line(e)})") from None
        hint = compiled.get_property("INFERENCE_PRECISION_HINT")
        self.precision = "bf16" if hint == ov.Type.bf16 else "fp16" if hint == ov.Type.f16 else "fp32"
        self.request = compiled.create_infer_request()

    def run(self, x: np.ndarray) -> np.ndarray:
        self.request.infer({0: x})
        return np.array(self.request.get_output_tensor(0).data, copy=True)
