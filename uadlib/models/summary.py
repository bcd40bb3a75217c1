"""A per-layer table of a DetectionModel: index, from, repeats, params, module, arguments, output shape."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from uadlib.profile import count_params

if TYPE_CHECKING:
    from uadlib.models.graph import LayerGraph


def _shape(out) -> str:
    if isinstance(out, torch.Tensor):
        return "x".join(str(d) for d in out.shape[1:])
    if isinstance(out, list | tuple):
        return ", ".join(_shape(o) for o in out)
    return "-"


def _fmt_source(src, index: int) -> str:
    """Show the previous layer as -1, as the YAML schema writes it."""
    if isinstance(src, list):
        return "[" + ", ".join(_fmt_source(j, index) for j in src) + "]"
    return "-1" if src in (index - 1, -1) else str(src)


def _fmt_arg(a) -> str:
    if isinstance(a, float):
        return f"{a:g}"
    return repr(a) if isinstance(a, str) else str(a)


@torch.no_grad()
def layer_output_shapes(model: LayerGraph, imgsz: int = 640) -> list[str]:
    """Output shape (without batch) of each top-level layer in eval mode."""
    shapes: list[str] = [""] * len(model.model)
    hooks = [
        layer.register_forward_hook(lambda _m, _i, o, k=k: shapes.__setitem__(k, _shape(o)))
        for k, layer in enumerate(model.model)
    ]
    was_training = model.training
    model.eval()
    try:
        p = next(model.parameters())
        model(torch.zeros(1, model.yaml.get("ch", 3), imgsz, imgsz, dtype=p.dtype, device=p.device))
    finally:
        model.train(was_training)
        for h in hooks:
            h.remove()
    return shapes


def model_summary(model: LayerGraph, imgsz: int = 640) -> str:
    shapes = layer_output_shapes(model, imgsz)
    rows = [("idx", "from", "n", "params", "module", "arguments", f"output @ {imgsz}")]
    for rec, layer, shape in zip(model.layers, model.model, shapes):
        args = ", ".join(_fmt_arg(a) for a in rec.args)
        if rec.kwargs:
            args += (", " if args else "") + ", ".join(f"{k}={_fmt_arg(v)}" for k, v in rec.kwargs.items())
        name = rec.module + (f" '{rec.name}'" if rec.name else "")
        rows.append(
            (
                str(rec.index),
                _fmt_source(rec.source, rec.index),
                str(rec.repeats),
                f"{count_params(layer):,}",
                name,
                f"[{args}]",
                shape,
            )
        )
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    lines = [
        "  ".join(
            cell.rjust(w) if c in (0, 2, 3) else cell.ljust(w) for c, (cell, w) in enumerate(zip(r, widths))
        ).rstrip()
        for r in rows
    ]
    total = count_params(model)
    grads = count_params(model, trainable_only=True)
    lines.append(f"{len(model.model)} layers, {total:,} parameters, {grads:,} trainable")
    return "\n".join(lines)
