"""Export a module to ONNX with the TorchScript-based exporter and check it in onnxruntime."""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

from uadlib.core.compat import DETECTOR_FORMAT
from uadlib.runtime.writers import named_errors

if TYPE_CHECKING:
    from uadlib.models.detection import DetectionModel

DEFAULT_OPSET = 17
TEMP_SUFFIX = ".tmp"  # what uadlib.core.files.remove_orphan_temps recognises


@contextmanager
def staged(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary file name beside ``path`` (``.NAME.XXXX.tmp``) to write, check and verify; renamed over
    ``path`` on a clean exit, removed when the body raises, so a failed export (a full disk, a file that
    does not verify) keeps the previous ``path`` byte for byte.

    A write that fails on a full disk, a read-only folder or a missing permission is re-raised naming
    ``path`` (Python's own errors of a write into an open file name no file).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TEMP_SUFFIX, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # the permissions of a plain new file (mkstemp's are 0o600)
    try:
        with named_errors(path, temp_prefix=f".{path.name}."):  # an error about a temporary file is about path
            yield tmp
            os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def save_model_file(proto, path: str | os.PathLike) -> Path:
    """``onnx.save`` made atomic: the serialized ``proto`` goes to a temporary file beside ``path``, then
    replaces it, so a full disk never leaves half a model under the final name."""
    data = proto.SerializeToString()
    with staged(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
    return Path(path)


def _flatten(out) -> list[torch.Tensor]:
    if isinstance(out, torch.Tensor):
        return [out]
    return [t for o in out for t in _flatten(o)]


def export_onnx(
    model: nn.Module,
    example: torch.Tensor,
    path: str | os.PathLike,
    opset: int = DEFAULT_OPSET,
    dynamic_batch: bool = False,
    metadata: dict | None = None,
) -> Path:
    """Write ``model`` (traced on ``example``) to ``path`` using standard ONNX operators only.

    ``metadata`` (plain data) is stored as JSON strings in the file's ``metadata_props``; detectors
    record their class names, task, input size and strides there (:func:`detector_metadata`). The
    file is written under a temporary name and renamed into place (:func:`staged`): a failed export
    leaves the previous ``path`` as it was.
    """
    path = Path(path)
    with staged(path) as tmp:
        _trace_to(model, example, tmp, opset, dynamic_batch, metadata)
    return path


def _trace_to(
    model: nn.Module, example: torch.Tensor, path: Path, opset: int, dynamic_batch: bool, metadata: dict | None
) -> None:
    with torch.no_grad():
        n_out = len(_flatten(model(example)))
    output_names = ["output"] if n_out == 1 else [f"output{i}" for i in range(n_out)]
    dynamic_axes = {"images": {0: "batch"}, **{n: {0: "batch"} for n in output_names}} if dynamic_batch else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the exporter's deprecation and tracer notices
        torch.onnx.export(
            model,
            (example,),
            str(path),
            dynamo=False,
            opset_version=opset,
            input_names=["images"],
            output_names=output_names,
            dynamic_axes=dynamic_axes,
        )
    if metadata:
        import onnx

        proto = onnx.load(str(path))
        for key, value in metadata.items():
            entry = proto.metadata_props.add()
            entry.key, entry.value = key, json.dumps(value)
        onnx.save(proto, str(path))


def detector_metadata(model: DetectionModel, imgsz: int | tuple[int, int], **extra) -> dict:
    """What a deployment needs to decode a detector's output: names, task, input size, strides.

    ``extra`` (plain data) is added as is; :func:`uadlib.export.export_detector` adds ``precision``,
    ``batch``, ``dynamic``, ``opset``, the input/output description and its verification record.
    ``end2end`` (true for NMS-free heads such as YOLOv10's) tells the runtime that the output holds
    the final detections, (B, max_det, 6), and needs no NMS.
    """
    from uadlib.ops.end2end import is_end2end

    h, w = (imgsz, imgsz) if isinstance(imgsz, int) else imgsz
    return {
        "names": list(model.names),
        "nc": int(model.nc),
        "task": model.task,
        "imgsz": [int(h), int(w)],
        "stride": [float(s) for s in model.stride],
        "format": DETECTOR_FORMAT,
        "end2end": is_end2end(model),
        **extra,
    }


def read_metadata(path: str | os.PathLike) -> dict:
    """The JSON metadata_props of an ONNX file written by :func:`export_onnx`."""
    import onnx

    try:
        proto = onnx.load(str(path), load_external_data=False)
    except Exception as e:  # protobuf raises several types on foreign files
        raise ValueError(f"{path}: not a readable ONNX file ({type(e).__name__}: {e})") from None
    out = {}
    for entry in proto.metadata_props:
        try:
            out[entry.key] = json.loads(entry.value)
        except json.JSONDecodeError:
            out[entry.key] = entry.value
    return out


def verify_onnx(path: str | os.PathLike, model: nn.Module, example: torch.Tensor, atol: float = 1e-4) -> float:
    """Run the ONNX file in onnxruntime; raise if any output differs from PyTorch by more than ``atol``.

    An end-to-end model's detections are paired row by row first (:func:`~uadlib.export.verify.match_end2end_rows`).
    """
    import onnxruntime

    from uadlib.export.verify import match_end2end_rows
    from uadlib.ops.end2end import is_end2end

    sess = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = sess.run(None, {sess.get_inputs()[0].name: example.cpu().numpy()})
    with torch.no_grad():
        want = [t.cpu().numpy() for t in _flatten(model(example))]
    if is_end2end(model) and len(got) == 1 and got[0].shape == want[0].shape:
        got = [match_end2end_rows(got[0], want[0])]
    if len(got) != len(want):
        raise ValueError(f"{path}: {len(got)} ONNX outputs, PyTorch gives {len(want)}")
    worst = 0.0
    for i, (g, w) in enumerate(zip(got, want)):
        if g.shape != w.shape:
            raise ValueError(f"{path}: output {i} has shape {g.shape}, PyTorch gives {w.shape}")
        worst = max(worst, float(np.abs(g - w).max()) if g.size else 0.0)
    if worst > atol:
        raise ValueError(f"{path}: ONNX output differs from PyTorch by {worst:.3g} (> {atol})")
    return worst
