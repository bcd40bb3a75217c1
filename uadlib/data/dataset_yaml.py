"""The dataset YAML: where the images of each split are and what the classes are called.

The schema is the widely used one::

    path: ../datasets/UAD      # dataset root; relative to this YAML's folder (default: that folder)
    train: images/train        # a folder of images, a .txt list of image paths, or a list of either
    val: images/val            # (relative to ``path``)
    test: images/test          # optional
    names: [pole, tree, car, person]   # or {0: pole, 1: tree, ...}

Labels are found from image paths by replacing the last ``images`` path component with
``labels`` and the suffix with ``.txt`` (``a/images/train/x.jpg`` -> ``a/labels/train/x.txt``).

An optional ``synth:`` mapping (``kind: uad | landing`` plus the generator's arguments) marks a
synthetic dataset: when its images are missing they are generated at ``path`` first.

``path`` may name environment variables (``$HOME/data``); ``$UADLIB_DATA`` is where the synthetic sets
live, ``~/.cache/uadlib`` when the variable is unset (the shipped synthetic YAMLs use it).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from .labels import IMAGE_SUFFIXES

SPLITS = ("train", "val", "test")


class DatasetYAMLError(ValueError):
    """A dataset YAML that cannot be used; the message names the file and the key."""


def data_home() -> Path:
    """Where the synthetic sets are kept: ``$UADLIB_DATA``, else ``~/.cache/uadlib``."""
    return Path(os.environ.get("UADLIB_DATA") or os.path.join(os.path.expanduser("~"), ".cache", "uadlib"))


def expand_path(raw: str) -> Path:
    """A YAML's ``path``: ``~`` and environment variables expanded, ``$UADLIB_DATA`` defaulting to
    :func:`data_home`."""
    for token in ("${UADLIB_DATA}", "$UADLIB_DATA"):
        rest = raw[len(token) :]
        if raw.startswith(token) and (not rest or rest[0] in "/\\"):
            raw = str(data_home()) + rest
    return Path(os.path.expandvars(os.path.expanduser(raw)))


def img2label_path(im_file: str | Path) -> Path:
    """Label file of an image: the last ``images`` component -> ``labels``, suffix -> ``.txt``.

    Without an ``images`` component the label file sits next to the image.
    """
    p = Path(im_file)
    parts = list(p.parts)
    for i in range(len(parts) - 2, -1, -1):  # the file name itself is never replaced
        if parts[i] == "images":
            parts[i] = "labels"
            return Path(*parts).with_suffix(".txt")
    return p.with_suffix(".txt")


def img2label_paths(im_files) -> list[Path]:
    return [img2label_path(f) for f in im_files]


def _images_in(source: Path, yaml_file: Path, key: str) -> list[Path]:
    """Images of one ``train``/``val``/``test`` entry: a folder (recursive) or a list file."""
    if not source.exists():
        raise DatasetYAMLError(f"{yaml_file}: key '{key}': {source} does not exist")
    if source.is_dir():
        files = sorted(p for p in source.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
    else:
        if source.suffix.lower() in IMAGE_SUFFIXES:
            return [source]
        try:
            lines = source.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as err:
            raise DatasetYAMLError(f"{yaml_file}: key '{key}': cannot read list file {source}: {err}") from err
        # relative lines are relative to the list file's folder ("./images/a.jpg" as usual)
        files = [Path(os.path.expanduser(s.strip())) for s in lines if s.strip()]
        files = [f if f.is_absolute() else (source.parent / f) for f in files]
        files = [Path(os.path.normpath(f)) for f in files if f.suffix.lower() in IMAGE_SUFFIXES]
    if not files:
        raise DatasetYAMLError(f"{yaml_file}: key '{key}': no images found in {source}")
    return files


def resolve_images(entry: Any, root: Path, yaml_file: Path | str = "<dataset>", key: str = "train") -> list[Path]:
    """Expand a split entry (path or list of paths, relative to ``root``) into image paths."""
    entries = entry if isinstance(entry, (list, tuple)) else [entry]
    files: list[Path] = []
    for e in entries:
        if not isinstance(e, (str, os.PathLike)):
            raise DatasetYAMLError(f"{yaml_file}: key '{key}': expected a path or a list of paths, got {e!r}")
        p = Path(os.path.expanduser(str(e)))
        files += _images_in(p if p.is_absolute() else root / p, Path(yaml_file), key)
    return files


def _names(raw: Any, yaml_file: Path) -> list[str]:
    if isinstance(raw, (list, tuple)):
        names = [str(n) for n in raw]
    elif isinstance(raw, dict):
        try:
            ids = {int(k): str(v) for k, v in raw.items()}
        except (TypeError, ValueError) as err:
            raise DatasetYAMLError(f"{yaml_file}: key 'names': ids must be integers ({err})") from err
        if sorted(ids) != list(range(len(ids))):
            raise DatasetYAMLError(f"{yaml_file}: key 'names': ids must be 0..{len(ids) - 1}, got {sorted(ids)}")
        names = [ids[i] for i in range(len(ids))]
    else:
        raise DatasetYAMLError(f"{yaml_file}: key 'names': expected a list or an {{id: name}} mapping")
    if not names:
        raise DatasetYAMLError(f"{yaml_file}: key 'names': no classes")
    return names


def load_dataset_yaml(path: str | Path) -> dict[str, Any]:
    """Read a dataset YAML and resolve its splits.

    Returns:
        A dict with ``yaml_file`` and ``path`` (resolved root), ``train`` / ``val`` / ``test``
        (lists of image paths, or None for an absent split), ``names`` (list), ``nc`` (int),
        plus any other keys of the file unchanged.

    Raises:
        DatasetYAMLError: naming the file and the key, for a missing file, a malformed ``names``,
            a split that does not exist or holds no images, or no ``train``/``val`` at all.
    """
    yaml_file = Path(path).expanduser().resolve()
    if not yaml_file.is_file():
        raise DatasetYAMLError(f"dataset YAML {yaml_file} does not exist")
    try:
        cfg = yaml.safe_load(yaml_file.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        raise DatasetYAMLError(f"{yaml_file}: not valid YAML: {err}") from err
    except UnicodeDecodeError:
        raise DatasetYAMLError(f"{yaml_file}: not a YAML text file (not UTF-8)") from None
    if not isinstance(cfg, dict):
        raise DatasetYAMLError(f"{yaml_file}: expected a mapping at the top level")
    if "names" not in cfg:
        raise DatasetYAMLError(f"{yaml_file}: key 'names' is missing")
    names = _names(cfg["names"], yaml_file)
    if "nc" in cfg and int(cfg["nc"]) != len(names):
        raise DatasetYAMLError(f"{yaml_file}: key 'nc': {cfg['nc']} but 'names' lists {len(names)} classes")
    root = expand_path(str(cfg.get("path") or "."))
    root = (root if root.is_absolute() else yaml_file.parent / root).resolve()
    if not any(cfg.get(s) for s in ("train", "val")):
        raise DatasetYAMLError(f"{yaml_file}: needs a 'train' or 'val' key")
    if cfg.get("synth"):
        from .synth.writer import ensure_synth_dataset  # the scene generators load only when a YAML asks for them

        ensure_synth_dataset(root, cfg["synth"], yaml_file)
    out: dict[str, Any] = dict(cfg)
    out.update(yaml_file=yaml_file, path=root, names=names, nc=len(names))
    for split in SPLITS:
        entry = cfg.get(split)
        out[split] = resolve_images(entry, root, yaml_file, split) if entry else None
    return out
