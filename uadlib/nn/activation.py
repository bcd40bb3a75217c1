"""Activation selection per instance.

Blocks take ``act`` as a name, a spec string as the YOLO YAML schema writes it
(``"nn.LeakyReLU(0.1)"``), a module class, a factory, ``True`` (the default SiLU) or
``False``/``None``-free identity. Nothing is stored on classes, so models with different
activations coexist in one process.
"""

from __future__ import annotations

import ast
import copy
import re
from collections.abc import Callable
from functools import partial
from typing import cast

from torch import nn

from uadlib.registry import ACTIVATIONS

ActLike = str | bool | nn.Module | Callable[[], nn.Module] | None

for _name, _factory in {
    "SiLU": partial(nn.SiLU, inplace=True),
    "GELU": nn.GELU,
    "ReLU": partial(nn.ReLU, inplace=True),
    "LeakyReLU": partial(nn.LeakyReLU, 0.1, inplace=True),
    "Hardswish": partial(nn.Hardswish, inplace=True),
    "Mish": partial(nn.Mish, inplace=True),
    "Sigmoid": nn.Sigmoid,
    "Tanh": nn.Tanh,
    "Identity": nn.Identity,
}.items():
    ACTIVATIONS.add(_name, _factory)

DEFAULT_ACT = "SiLU"
_SPEC = re.compile(r"^\s*(?:nn\.|torch\.nn\.)?([A-Za-z_]\w*)\s*(?:\((.*)\))?\s*$")
_BY_LOWER = {k.lower(): k for k in ACTIVATIONS}


def _parse_call_args(text: str, spec: str) -> tuple[list, dict]:
    """Literal positional and keyword arguments of ``Name(...)``; never evaluates code."""
    if not text.strip():
        return [], {}
    try:
        call = ast.parse(f"f({text})", mode="eval").body
        if not isinstance(call, ast.Call):  # e.g. "1) + g(2" parses as an expression around two calls
            raise ValueError("not a single argument list")
        args = [ast.literal_eval(a) for a in call.args]
        kwargs = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
    except (SyntaxError, ValueError) as e:
        raise ValueError(f"activation {spec!r}: arguments must be literals ({e})") from None
    return args, kwargs


def activation_factory(act: ActLike = True) -> Callable[[], nn.Module]:
    """Resolve ``act`` to a zero-argument callable returning a fresh activation module."""
    if act is True or act is None:
        return ACTIVATIONS.get(DEFAULT_ACT)
    if act is False:
        return nn.Identity
    if isinstance(act, nn.Module):
        return partial(copy.deepcopy, act)
    if isinstance(act, type) and issubclass(act, nn.Module):
        return act
    if callable(act):  # a factory, or some other class: trusted (duck-typed) to build the activation
        return cast(Callable[[], nn.Module], act)
    if isinstance(act, str):
        m = _SPEC.match(act)
        if not m:
            raise ValueError(f"cannot parse activation {act!r}; use a name like 'SiLU' or 'nn.LeakyReLU(0.1)'")
        name, arg_text = m.group(1), m.group(2)
        key = _BY_LOWER.get(name.lower(), name)
        base = ACTIVATIONS.get(key)
        if arg_text is None or not arg_text.strip():
            return base
        args, kwargs = _parse_call_args(arg_text, act)
        cls = base.func if isinstance(base, partial) else base
        return partial(cls, *args, **kwargs)
    raise TypeError(f"activation must be a name, module, class or factory, got {type(act).__name__}")


def make_activation(act: ActLike = True) -> nn.Module:
    return activation_factory(act)()
