"""Reduced-precision exports: the fp16 graph and static int8 (QDQ) quantization with onnxruntime.

fp16: the network runs in half precision between a float32 input and a float32 output; the
deformable convs sample in float32 (their ``onnx_op`` export path casts) and the head's decode
(DFL, anchors, strides, sigmoid) runs in float32, so boxes keep sub-pixel resolution at 640 px.

int8: ``onnxruntime.quantization.quantize_static`` on the verified fp32 file, QDQ format,
per-channel symmetric int8 weights, asymmetric uint8 activations whose ranges are calibrated
(a percentile of each histogram) on letterboxed images of a dataset YAML.  Kept in float: every
node of a deformable conv and of the block that predicts its offsets and mask (a quantized
sampling position is a wrong pixel), the first layer (its int8 weights on the raw image cost most of
the accuracy), and the head's decode (box distances, anchors and scores share one tensor there).
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

from uadlib.nn.dcn import deform_convs
from uadlib.nn.head import Detect

if TYPE_CHECKING:
    from uadlib.models.detection import DetectionModel

# Activation ranges: the 99.999th percentile of |x| over the calibration images (docs/export.md:
# on the synthetic set it lost less mAP50 than min/max).
CALIB_PERCENTILE = 99.999


class HalfDetector(nn.Module):
    """A fused eval detector run in float16 between float32 input and output (export only).

    (B, 3, H, W) float32 -> (B, 4 + nc [+ 1], A) float32.  A :class:`~uadlib.nn.head.Detect` head
    (the anchor-free family, with ``raw_maps`` and ``decode``) runs its branch convs in float16 and
    its decode in float32 (``dfl`` and the head's own buffers stay float32); any other head (the
    anchor-based v5 head: three 1x1 convs) runs wholly in float32.
    """

    def __init__(self, model: DetectionModel):
        super().__init__()
        self.model = model.half()
        head = self.model.head
        if not isinstance(head, Detect):
            head.float()
            return
        head.dfl.float()
        for name, buf in head.named_buffers(recurse=False):
            setattr(head, name, buf.float())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        head = self.model.head
        feats = self.model.forward_features(x.half())  # per-level maps, float16
        if not isinstance(head, Detect):
            return head([f.float() for f in feats])
        maps = head.raw_maps(feats)
        return head.decode([m.float() for m in maps])  # (B, 4 + nc [+ 1], A) float32


def calibration_images(data: str | os.PathLike, imgsz: tuple[int, int], n: int) -> np.ndarray:
    """``n`` images of the dataset YAML ``data`` (train split, else val), letterboxed to ``imgsz``.

    Returns (n, 3, H, W) float32 RGB in [0, 1], the layout the exported detector takes.  Images are
    taken evenly spaced over the split (deterministic).
    """
    import cv2

    from uadlib.data.augment.letterbox import letterbox
    from uadlib.data.dataset_yaml import DatasetYAMLError, load_dataset_yaml

    spec = load_dataset_yaml(_locate(data))
    files = spec.get("train") or spec.get("val") or spec.get("test")
    if not files:
        raise DatasetYAMLError(f"{spec['yaml_file']}: no train, val or test images to calibrate on")
    if n < 1:
        raise ValueError(f"calibration needs at least one image, got {n}")
    picks = np.linspace(0, len(files) - 1, min(n, len(files))).round().astype(int)
    out = []
    for i in picks:
        img = cv2.imread(str(files[i]), cv2.IMREAD_COLOR)
        if img is None:
            raise DatasetYAMLError(f"{spec['yaml_file']}: calibration image {files[i]} is unreadable")
        img = letterbox(img, imgsz)[0]
        out.append(img[..., ::-1].transpose(2, 0, 1).astype(np.float32) / 255.0)  # BGR HWC -> RGB CHW
    return np.ascontiguousarray(np.stack(out))


def _locate(data: str | os.PathLike) -> Path:
    """A dataset YAML path, or the name of a shipped one (``synth-uad.yaml`` in configs/data)."""
    from uadlib.core.resources import shipped_file

    path = Path(os.path.expanduser(str(data)))
    if not path.is_file() and path.parent == Path("."):
        shipped = shipped_file("data", path.name)
        if shipped is not None:
            return Path(str(shipped))
    return path


class ImageReader:
    """A ``CalibrationDataReader`` over preprocessed images, ``batch`` at a time."""

    def __init__(self, input_name: str, images: np.ndarray, batch: int = 1):
        self.input_name, self.images, self.batch = input_name, images, max(1, batch)
        self._it = self._batches()

    def _batches(self) -> Iterator[dict[str, np.ndarray]]:
        usable = len(self.images) - len(self.images) % self.batch
        for i in range(0, usable, self.batch):
            yield {self.input_name: self.images[i : i + self.batch]}

    def get_next(self) -> dict[str, np.ndarray] | None:
        return next(self._it, None)

    def rewind(self) -> None:
        self._it = self._batches()


def scope_names(model: nn.Module, example: torch.Tensor) -> dict[str, str]:
    """Module qualified name -> the ONNX node-name scope the TorchScript exporter gives it.

    The exporter names a node ``/<scope>/<Op>_<n>``, with the scope the chain of *called* modules,
    each by its qualified name from the last non-numeric atom on (``model.21``, ``cv2.0.0``,
    ``conv``).  The chain is recorded here by a dry run with forward pre-hooks.
    """
    names = {m: n for n, m in model.named_modules()}
    stack: list[str] = []
    scopes: dict[str, str] = {}

    def unqualified(q: str) -> str:  # "model.21.cv2.0.0" -> "cv2.0.0", "model.21" -> "model.21"
        atoms = q.split(".")
        for i in range(len(atoms) - 1, -1, -1):
            if not atoms[i].isdigit():
                return ".".join(atoms[i:])
        return q

    def pre(module, _args):
        name = names[module]
        if name:  # the root has no scope segment
            stack.append(unqualified(name))
            scopes.setdefault(name, "/" + "/".join(stack))

    def post(module, _args, _out):
        if names[module]:
            stack.pop()

    handles = [h for m in names for h in (m.register_forward_pre_hook(pre), m.register_forward_hook(post))]
    try:
        with torch.no_grad():
            model(example)
    finally:
        for h in handles:
            h.remove()
    return scopes


def float_scopes(model: nn.Module) -> tuple[list[str], list[str]]:
    """(subtrees, own nodes) to keep in float: qualified module names.

    ``subtrees``: every deformable conv and the module that calls it with offsets and mask (its
    offset/mask slicing and sigmoid; DCNv2, DyHead's block), the first layer (the stem conv) and the
    head's ``dfl``.  ``own
    nodes``: the head itself, whose direct nodes are the decode (its branch convs are quantized).
    """
    names = {m: n for n, m in model.named_modules()}
    subtrees = set()
    for dcn in deform_convs(model):
        path = names[dcn]
        subtrees.add(path)
        parts = path.split(".")
        # the nearest ancestor that is not a plain container (DeformGN's user is the DyHead block)
        for cut in range(len(parts) - 1, 0, -1):
            parent = model.get_submodule(".".join(parts[:cut]))
            if not isinstance(parent, (nn.ModuleList, nn.Sequential)) and type(parent).__name__ != "DeformGN":
                subtrees.add(".".join(parts[:cut]))
                break
    # the stem: its int8 weights on the raw image cost most of int8's accuracy (yolov8n on the flight
    # scenes: mAP50 0.764 with it quantized, 0.782 in float, fp32 0.786; docs/export.md)
    layers = model.get_submodule("model")
    subtrees.add(names[next(iter(layers.children()))])
    head_name = names[model.head]
    if isinstance(getattr(model.head, "dfl", None), nn.Module):
        subtrees.add(f"{head_name}.dfl")
    return sorted(subtrees), [head_name]


def _scope_pattern(scope: str, own_only: bool) -> re.Pattern:
    """Node names under ``scope``; a repeated call of a module gets ``_1``, ``_2`` ... on its segment."""
    segments = "/".join(re.escape(seg) + r"(?:_\d+)?" for seg in scope.strip("/").split("/"))
    return re.compile(f"^/{segments}/" + (r"[^/]+$" if own_only else ""))


def nodes_to_keep_float(onnx_path: str | os.PathLike, model: nn.Module, example: torch.Tensor) -> list[str]:
    """Names of the nodes of the exported ``model`` that int8 quantization must leave in float."""
    import onnx

    scopes = scope_names(model, example)
    subtrees, own = float_scopes(model)
    patterns = [_scope_pattern(scopes[s], False) for s in subtrees if s in scopes]
    patterns += [_scope_pattern(scopes[s], True) for s in own if s in scopes]
    graph = onnx.load(str(onnx_path), load_external_data=False).graph
    keep = [node.name for node in graph.node if any(p.match(node.name) for p in patterns)]
    must = {n.name for n in graph.node if n.op_type in ("GridSample", "DeformConv")}
    outputs = {o.name for o in graph.output}
    must |= {n.name for n in graph.node if outputs & set(n.output)}  # the decode's last node
    missing = must - set(keep)
    if missing:
        raise RuntimeError(
            f"int8: could not locate the nodes to keep in float (exporter naming changed?): {sorted(missing)[:3]}"
        )
    return keep


def unshare_initializers(src: str | os.PathLike, dst: str | os.PathLike) -> None:
    """Copy ``src`` to ``dst`` with every ``Identity(initializer)`` replaced by its own initializer.

    The exporter de-duplicates equal parameters (say two fused biases that are both zero) and feeds
    the copies through Identity nodes; the quantizer needs each conv's bias as an initializer.
    """
    import onnx
    from onnx import numpy_helper

    proto = onnx.load(str(src))
    graph = proto.graph
    inits = {t.name: t for t in graph.initializer}
    kept = []
    for node in graph.node:
        if node.op_type == "Identity" and node.input[0] in inits:
            copy = numpy_helper.from_array(numpy_helper.to_array(inits[node.input[0]]), node.output[0])
            graph.initializer.append(copy)
            inits[copy.name] = copy  # chains of Identity nodes (nodes are in topological order)
        else:
            kept.append(node)
    del graph.node[:]
    graph.node.extend(kept)
    onnx.save(proto, str(dst))


def quantize_int8(
    fp32_path: str | os.PathLike,
    out_path: str | os.PathLike,
    images: np.ndarray,
    batch: int,
    model: nn.Module,
    example: torch.Tensor,
) -> str:
    """Static QDQ quantization of ``fp32_path`` (the export of ``model`` traced on ``example``),
    calibrated on ``images`` (see the module docstring); returns the calibration method used.

    Percentile calibration needs a histogram of every tensor; where a tensor is (nearly) constant
    over the calibration images, as in an untrained model, numpy cannot bin it and min/max
    calibration is used instead.
    """
    from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    out_path = Path(out_path)
    with tempfile.TemporaryDirectory(prefix="uadlib-int8-") as tmp:
        pre, plain = Path(tmp) / "pre.onnx", Path(tmp) / "plain.onnx"
        unshare_initializers(fp32_path, plain)
        # shape inference only: graph optimisation would rename the nodes that must stay float
        quant_pre_process(str(plain), str(pre), skip_optimization=True, skip_symbolic_shape=True)
        keep_float = nodes_to_keep_float(pre, model, example)
        import onnx

        input_name = onnx.load(str(pre), load_external_data=False).graph.input[0].name
        options = dict(
            quant_format=QuantFormat.QDQ,
            per_channel=True,
            weight_type=QuantType.QInt8,
            activation_type=QuantType.QUInt8,
            nodes_to_exclude=keep_float,
        )
        extra = {"WeightSymmetric": True, "ActivationSymmetric": False}
        try:
            quantize_static(
                str(pre),
                str(out_path),
                ImageReader(input_name, images, batch),
                calibrate_method=CalibrationMethod.Percentile,
                extra_options={**extra, "CalibPercentile": CALIB_PERCENTILE},
                **options,
            )
            return f"Percentile {CALIB_PERCENTILE}"
        except ValueError as e:
            if "bins" not in str(e):
                raise
        quantize_static(
            str(pre),
            str(out_path),
            ImageReader(input_name, images, batch),
            calibrate_method=CalibrationMethod.MinMax,
            extra_options=extra,
            **options,
        )
        return "MinMax (a tensor too constant to histogram)"
