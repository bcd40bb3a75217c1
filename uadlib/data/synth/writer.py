"""Writing synthetic scenes as YOLO / YOLO-OBB dataset folders with a dataset YAML.

Layout (the one :func:`uadlib.data.load_dataset_yaml` reads)::

    root/data.yaml
    root/images/{train,val}/000000.jpg ...
    root/labels/{train,val}/000000.txt ...

Image ``j`` of split ``s`` is drawn from ``numpy.random.default_rng([seed, s, j])``: it does not
depend on how many images are written, so a larger set extends a smaller one, and the same seed
always gives the same bytes.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from .flight import FLIGHT_NAMES, flight_scene
from .landing import LANDING_NAMES, landing_scene
from .uad import UAD_NAMES, uad_scene

JPEG_QUALITY = 92
MARKER = ".synth.json"  # records what was generated, so an existing set can be reused safely
_SPLITS = ("train", "val", "test")


def _write_split(folder: Path, split: str, split_id: int, n: int, seed: int, scene: Callable) -> None:
    (folder / "images" / split).mkdir(parents=True, exist_ok=True)
    (folder / "labels" / split).mkdir(parents=True, exist_ok=True)
    for j in range(n):
        img, labels = scene(np.random.default_rng([seed, split_id, j]))
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            raise RuntimeError(f"JPEG encoding failed for synthetic image {split}/{j}")
        (folder / "images" / split / f"{j:06d}.jpg").write_bytes(buf.tobytes())
        lines = [" ".join([str(int(r[0]))] + [f"{v:.6f}" for v in r[1:]]) for r in labels]
        (folder / "labels" / split / f"{j:06d}.txt").write_text("\n".join(lines) + ("\n" if lines else ""))


def _write_dataset(
    root: Path, names: list[str], counts: dict[str, int], seed: int, scene: Callable, spec: dict[str, Any]
) -> Path:
    """Generate into a temporary sibling folder, then move it into place (no half-written sets)."""
    root = Path(root).expanduser().resolve()
    root.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{root.name}.", dir=root.parent))
    try:
        for split_id, split in enumerate(_SPLITS):
            if counts.get(split, 0) > 0:
                _write_split(tmp, split, split_id, counts[split], seed, scene)
        cfg = {
            "path": ".",
            **{s: f"images/{s}" for s in _SPLITS if counts.get(s, 0) > 0},
            "names": dict(enumerate(names)),
        }
        (tmp / "data.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
        (tmp / MARKER).write_text(json.dumps(spec, sort_keys=True))
        if root.exists():
            empty_dir = root.is_dir() and not any(root.iterdir())
            if not ((root / MARKER).is_file() or empty_dir):
                raise FileExistsError(f"{root} exists and is not a generated synthetic dataset; not overwriting it")
            shutil.rmtree(root)
        os.replace(tmp, root)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return root / "data.yaml"


def make_uad_dataset(
    root: str | Path,
    n_train: int = 200,
    n_val: int = 50,
    imgsz: int = 320,
    seed: int = 0,
    merge_classes: bool = False,
    n_test: int = 0,
    **scene_kwargs: Any,
) -> Path:
    """Write a UAD-like obstacle dataset (classes pole, tree, car, person, or one ``obstacle``).

    ``scene_kwargs`` go to :func:`uadlib.data.synth.uad_scene`. Returns the dataset YAML's path.
    """
    names = ["obstacle"] if merge_classes else list(UAD_NAMES)
    spec = {
        "kind": "uad",
        "n_train": n_train,
        "n_val": n_val,
        "n_test": n_test,
        "imgsz": imgsz,
        "seed": seed,
        "merge_classes": merge_classes,
        **scene_kwargs,
    }

    def scene(rng):
        return uad_scene(rng, imgsz, merge_classes=merge_classes, **scene_kwargs)

    return _write_dataset(Path(root), names, {"train": n_train, "val": n_val, "test": n_test}, seed, scene, spec)


def make_landing_dataset(
    root: str | Path,
    n_train: int = 200,
    n_val: int = 50,
    imgsz: int = 320,
    seed: int = 0,
    n_test: int = 0,
    **scene_kwargs: Any,
) -> Path:
    """Write a top-down landing dataset in YOLO-OBB format (classes vehicle, mark).

    ``scene_kwargs`` go to :func:`uadlib.data.synth.landing_scene`. Returns the dataset YAML's path.
    """
    spec = {
        "kind": "landing",
        "n_train": n_train,
        "n_val": n_val,
        "n_test": n_test,
        "imgsz": imgsz,
        "seed": seed,
        **scene_kwargs,
    }

    def scene(rng):
        return landing_scene(rng, imgsz, **scene_kwargs)

    return _write_dataset(
        Path(root), list(LANDING_NAMES), {"train": n_train, "val": n_val, "test": n_test}, seed, scene, spec
    )


def make_flight_dataset(
    root: str | Path,
    n_train: int = 400,
    n_val: int = 100,
    imgsz: int | tuple[int, int] | list[int] = 320,
    seed: int = 0,
    merge_classes: bool = False,
    n_test: int = 0,
    **scene_kwargs: Any,
) -> Path:
    """Write the flight world's obstacle dataset (classes pole, tree, car, person, or one ``obstacle``).

    The images are left views of :mod:`uadlib.worlds.obstacles`, the renderer of the closed-loop
    flight; ``imgsz`` is the width of a 4:3 image or ``(h, w)``. ``scene_kwargs`` go to
    :func:`uadlib.data.synth.flight_scene`. Returns the dataset YAML's path.
    """
    names = ["obstacle"] if merge_classes else list(FLIGHT_NAMES)
    size = imgsz if isinstance(imgsz, int) else [int(v) for v in imgsz]
    spec = {
        "kind": "flight",
        "n_train": n_train,
        "n_val": n_val,
        "n_test": n_test,
        "imgsz": size,
        "seed": seed,
        "merge_classes": merge_classes,
        **scene_kwargs,
    }
    shape = size if isinstance(size, int) else (size[0], size[1])

    def scene(rng):
        return flight_scene(rng, shape, merge_classes=merge_classes, **scene_kwargs)

    return _write_dataset(Path(root), names, {"train": n_train, "val": n_val, "test": n_test}, seed, scene, spec)


_MAKERS: dict[str, Callable[..., Path]] = {
    "uad": make_uad_dataset,
    "landing": make_landing_dataset,
    "flight": make_flight_dataset,
}


def ensure_synth_dataset(root: str | Path, spec: dict[str, Any], yaml_file: str | Path = "<spec>") -> Path:
    """Generate the synthetic set described by ``spec`` at ``root`` unless it is already there.

    ``spec`` is the ``synth:`` mapping of a dataset YAML: ``kind`` (``uad``, ``landing`` or ``flight``) plus
    the writer's keyword arguments. A set generated from a different spec is regenerated; a
    folder that was not generated here is never touched.
    """
    if not isinstance(spec, dict) or spec.get("kind") not in _MAKERS:
        raise ValueError(f"{yaml_file}: key 'synth': needs 'kind' in {sorted(_MAKERS)}, got {spec!r}")
    kwargs = {k: v for k, v in spec.items() if k != "kind"}
    maker = _MAKERS[spec["kind"]]
    root = Path(root).expanduser().resolve()
    marker = root / MARKER
    if marker.is_file():
        try:
            previous = json.loads(marker.read_text())
        except (OSError, ValueError):
            previous = None
        wanted = json.loads(json.dumps(_full_spec(maker, spec["kind"], kwargs), sort_keys=True))
        if previous == wanted:
            return root / "data.yaml"
    try:
        return maker(root, **kwargs)
    except TypeError as err:
        raise ValueError(f"{yaml_file}: key 'synth': {err}") from err


def _full_spec(maker: Callable, kind: str, kwargs: dict[str, Any]) -> dict[str, Any]:
    """The spec a writer would record for ``kwargs`` (defaults filled in)."""
    import inspect

    params = inspect.signature(maker).parameters
    spec = {"kind": kind}
    for name, p in params.items():
        if name in ("root",) or p.kind is inspect.Parameter.VAR_KEYWORD:
            continue
        spec[name] = kwargs.get(name, p.default)
    spec.update({k: v for k, v in kwargs.items() if k not in params})
    return spec
