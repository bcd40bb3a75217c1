"""The YAML files that ship inside the package: model configs, dataset configs and recipes.

They live at the top of the source tree (``configs/models``, ``configs/data``, ``recipes``), where
users look for them, and are installed as the data packages ``uadlib.configs`` and
``uadlib.recipes`` (``pyproject.toml`` maps the folders). They are found through
:mod:`importlib.resources`, so the same names resolve from a checkout, an editable install, a
wheel or a zipped site-packages alike.
"""

from __future__ import annotations

from importlib import resources
from importlib.resources.abc import Traversable

# kind -> (data package, sub-folder)
_KINDS = {"models": ("uadlib.configs", "models"), "data": ("uadlib.configs", "data"), "recipes": ("uadlib.recipes", "")}


def shipped_dir(kind: str) -> Traversable:
    """The folder of shipped YAML files of ``kind`` (``models``, ``data`` or ``recipes``)."""
    try:
        package, sub = _KINDS[kind]
    except KeyError:
        raise ValueError(f"shipped_dir: kind must be one of {', '.join(_KINDS)}, got {kind!r}") from None
    root = resources.files(package)
    return root / sub if sub else root


def shipped_names(kind: str) -> list[str]:
    """Sorted file names of the shipped ``*.yaml`` files of ``kind``."""
    return sorted(p.name for p in shipped_dir(kind).iterdir() if p.name.endswith(".yaml") and p.is_file())


def shipped_file(kind: str, name: str) -> Traversable | None:
    """The shipped file ``name`` of ``kind`` (``.yaml`` may be left off), or None."""
    folder = shipped_dir(kind)
    for candidate in (name, f"{name}.yaml"):
        path = folder / candidate
        if path.is_file():
            return path
    return None
