"""What an ONNX detector file says about itself: class names, task, input size, strides.

uadlib writes them as JSON strings in the file's ``metadata_props`` (``uadlib.export``); they are
read back through onnxruntime (``get_modelmeta().custom_metadata_map``), so no ``onnx`` import is
needed at run time. Files from other tools often store Python literals there (for example
``names`` as ``{0: 'person', ...}``); those are read with :func:`ast.literal_eval`, which
evaluates literals only.
"""

from __future__ import annotations

import ast
import json
from collections.abc import Mapping

from uadlib.runtime.errors import RuntimeInputError


def parse_metadata(raw: Mapping[str, str]) -> dict:
    """Decode each value as JSON, else as a Python literal, else keep the string."""
    out = {}
    for key, value in raw.items():
        try:
            out[key] = json.loads(value)
        except (json.JSONDecodeError, TypeError):
            try:
                out[key] = ast.literal_eval(value)
            except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
                out[key] = value
    return out


def normalize_names(names, what: str) -> list[str]:
    """A list of class names from a list/tuple of names or a {class id: name} mapping with ids 0..n-1."""
    if isinstance(names, Mapping):
        try:
            ids = sorted(int(k) for k in names)
        except (TypeError, ValueError):
            raise RuntimeInputError(f"{what}: class ids of names must be integers, got {list(names)[:5]}") from None
        if ids != list(range(len(ids))):
            raise RuntimeInputError(f"{what}: class ids of names must be 0..{len(ids) - 1}, got {ids[:8]}")
        by_id = {int(k): v for k, v in names.items()}
        names = [by_id[i] for i in ids]
    if isinstance(names, str) or not isinstance(names, (list, tuple)) or not names:
        raise RuntimeInputError(
            f"{what}: names must be a non-empty list of class names or a {{id: name}} mapping, got {names!r:.60}"
        )
    return [str(n) for n in names]


def parse_imgsz(value, what: str) -> tuple[int, int]:
    """``640``, ``[640]`` or ``[h, w]`` -> (h, w) of positive ints."""
    vals = list(value) if isinstance(value, (list, tuple)) else [value]
    ok = 1 <= len(vals) <= 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals)
    if ok and all(float(v).is_integer() and v >= 1 for v in vals):
        hw = [int(v) for v in vals]
        return (hw[0], hw[-1])
    raise RuntimeInputError(f"{what}: imgsz must be a positive int or [height, width], got {value!r}")
