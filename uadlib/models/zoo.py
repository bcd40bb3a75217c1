"""Model zoo: config names -> YAML dicts.

``"yolov8n.yaml"`` means ``yolov8.yaml`` at scale ``n``; ``"yolov8n-obb.yaml"`` means
``yolov8-obb.yaml`` at scale ``n``. A file of exactly the given name wins over that rule.
The zoo's files ship inside the package (``configs/models`` in the source tree), found through
:mod:`uadlib.core.resources`.
"""

from __future__ import annotations

import copy
import difflib
import re
from importlib.resources.abc import Traversable
from pathlib import Path

import yaml

from uadlib.core.resources import shipped_dir, shipped_names
from uadlib.models.builder import ConfigError

_SCALED = re.compile(r"^(?P<base>.*?\d+)(?P<scale>[nslmx])(?P<rest>(-.*)?)\.ya?ml$")


def zoo_files() -> list[str]:
    """File names of the zoo's base configs (``yolov8.yaml``, ``uad-yolov8-v4.yaml`` ...)."""
    return shipped_names("models")


def zoo_names() -> list[str]:
    """Config names that resolve to a zoo file (base files and their scale variants)."""
    names = []
    for name in zoo_files():
        cfg = _read(shipped_dir("models") / name)
        names.append(name)
        m = re.match(r"^(.*?\d+)(-.*)?\.yaml$", name)
        if m and cfg.get("scales") and not cfg.get("scale"):
            names.extend(f"{m.group(1)}{s}{m.group(2) or ''}.yaml" for s in cfg["scales"])
    return names


def _read(path: Path | Traversable) -> dict:
    try:
        cfg = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: invalid YAML: {e}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a YAML text file (not UTF-8)") from None
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e}") from None
    if not isinstance(cfg, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(cfg).__name__}")
    return cfg


def locate(name: str | Path) -> tuple[Path | Traversable, str | None]:
    """The YAML file a path or zoo name refers to, and the scale its name selects (if any)."""
    path = Path(name)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        return path, _scale_from_name(path.name, _read(path))
    if path.parent == Path("."):
        exact = shipped_dir("models") / path.name
        if exact.is_file():
            return exact, _scale_from_name(path.name, _read(exact))
        m = _SCALED.match(path.name)
        if m is not None:
            base = shipped_dir("models") / f"{m['base']}{m['rest']}.yaml"
            if base.is_file():
                if m["scale"] not in (_read(base).get("scales") or {}):
                    raise ConfigError(f"{base.name}: has no scale {m['scale']!r} (requested as {str(name)!r})")
                return base, m["scale"]
    close = difflib.get_close_matches(path.name, zoo_names(), n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(close)}?" if close else f"; zoo: {', '.join(zoo_names())}"
    raise ConfigError(f"model config {str(name)!r} is neither a YAML file nor a zoo name{hint}")


def resolve_config(cfg: str | Path | dict) -> tuple[dict, str]:
    """Return (config dict, source label) for a zoo name, a YAML path or a dict (copied)."""
    if isinstance(cfg, dict):
        return copy.deepcopy(cfg), "<dict>"
    path, scale = locate(cfg)
    data = _read(path)
    if scale is not None:
        data["scale"] = scale
    return data, (str(path) if Path(cfg).is_file() else str(cfg))


def _scale_from_name(name: str, cfg: dict) -> str | None:
    """A file named like ``yolov8n.yaml`` whose scales include ``n`` selects that scale."""
    m = _SCALED.match(name)
    if cfg.get("scales") and not cfg.get("scale") and m and m["scale"] in cfg["scales"]:
        return m["scale"]
    return None
