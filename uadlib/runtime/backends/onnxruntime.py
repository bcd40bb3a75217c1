"""The onnxruntime engine: an ONNX file in an ``InferenceSession`` (CPU, or the providers given)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uadlib.runtime.backends import InputSpec, first_line
from uadlib.runtime.base import positive_int
from uadlib.runtime.errors import RuntimeInputError

_INPUT_TYPES = {"tensor(float)": np.float32, "tensor(float16)": np.float16}


def _static(shape) -> tuple[int | None, ...]:
    return tuple(d if isinstance(d, int) else None for d in shape)


def session(path: Path, threads: int | None, providers, spinning: bool = True):
    """An onnxruntime session of ``path``; one-line :class:`RuntimeInputError` for what cannot load.

    ``spinning=False`` stops the intra-op workers from busy-waiting between runs, where they would hold
    the cores that the next stage of a frame (SGBM, the planner) needs.
    """
    import onnxruntime as ort  # here, not at the top: `import uadlib.runtime` (NMS, results) stays light

    options = ort.SessionOptions()
    options.log_severity_level = 3  # errors only; onnxruntime's warnings are not the user's problem
    if threads is not None:
        options.intra_op_num_threads = positive_int(threads, "threads")
        options.inter_op_num_threads = 1
    if not spinning:
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    providers = list(providers) if providers else ["CPUExecutionProvider"]
    available = ort.get_available_providers()
    missing = [p for p in providers if (p[0] if isinstance(p, (tuple, list)) else p) not in available]
    if missing:
        raise RuntimeInputError(
            f"providers {missing} are not available in this onnxruntime (available: {', '.join(available)})"
        )
    try:
        return ort.InferenceSession(str(path), sess_options=options, providers=providers)
    except Exception as e:  # onnxruntime raises its own types for foreign or broken files
        raise RuntimeInputError(f"{path}: not an ONNX model onnxruntime can load ({first_line(e)})") from None


class OrtBackend:
    """``run(x)``: the first output of ``session.run``; the file computes at the precision it stores."""

    name = "onnxruntime"
    precision = "fp32"

    def __init__(self, path: Path, threads: int | None = None, providers=None, spinning: bool = True):
        self.session = session(path, threads, providers, spinning)
        self.metadata = dict(self.session.get_modelmeta().custom_metadata_map)
        self.inputs = [
            InputSpec(i.name, _static(i.shape), i.type, _INPUT_TYPES.get(i.type)) for i in self.session.get_inputs()
        ]
        self.output_shape = _static(self.session.get_outputs()[0].shape)

    def run(self, x: np.ndarray) -> np.ndarray:
        return self.session.run(None, {self.inputs[0].name: x})[0]

    @property
    def providers(self) -> list[str]:
        return self.session.get_providers()
