"""Does a model fit what it is given? Its task against the labels' format, its input size against the size
asked for, its kind (detector or action network) against the role it is given.

Each check returns the problem as one line (None when the two fit), so that every caller raises it as
its own error type: the runtime its ``RuntimeInputError``, the data side :class:`ModelMismatch`. The
module is torch-free (the deployment side imports it) and reads no more of a file than its tags.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Mapping

# the format tags uadlib writes: an exported detector's and action network's ONNX metadata
# (uadlib.export.onnx, uadlib.export.action) and an action-network training checkpoint's "format" key
DETECTOR_FORMAT = "uadlib-detector-1"
ACTION_NET_FORMAT = "uadlib-action-net-1"
ACTION_CHECKPOINT_FORMAT = "uadlib-action-net-ckpt-1"

DETECTOR, ACTION_NET = "detector", "action network"
# what each kind is (and what writes it), and what takes it, for the messages
_KIND_TEXT = {DETECTOR: "a detector (uad-train / uad-export)", ACTION_NET: "an action network (uad-track-train)"}
_TAKEN_BY = {
    DETECTOR: "uad-predict, uad-val and uad-track --method sap/full take it",
    ACTION_NET: "uad-track --method adnet --model takes it",
}

# the label columns of each task (uadlib.data.labels): detect ``cls cx cy w h``, obb ``cls x1 y1 ... x4 y4``
LABEL_COLUMNS = {"detect": 5, "obb": 9}
_LABEL_TEXT = {5: "axis-aligned boxes (5 columns: cls cx cy w h)", 9: "oriented boxes (9 columns: cls x1 y1 ... x4 y4)"}


class ModelMismatch(ValueError):
    """A model given data or a role it does not fit (the message, one line, names both)."""


# ---------------------------------------------------------------------------------------------- task vs labels
def label_task_problem(task: str, columns: Mapping[int, tuple[int, str]], what: str = "labels") -> str | None:
    """The labels of another task than the model's, as one line; None when they fit.

    ``columns`` maps a label line's column count to ``(lines, first label file)`` over the label files
    read (:func:`uadlib.data.labels.label_columns`). The labels are taken to be of the other task when
    more of their lines have its width than the model's: an ``obb`` model on 5-column lines would drop
    every one of them, a ``detect`` model would read 4-corner lines as polygons and train on their hulls.
    """
    if task not in LABEL_COLUMNS:
        return None
    own = LABEL_COLUMNS[task]
    other = LABEL_COLUMNS["obb" if task == "detect" else "detect"]
    n_own = columns.get(own, (0, ""))[0]
    n_other, example = columns.get(other, (0, ""))
    if n_other == 0 or n_other <= n_own:
        return None
    total = sum(n for n, _ in columns.values())
    other_task = "obb" if task == "detect" else "detect"
    return (
        f"{what}: the labels are {_LABEL_TEXT[other]} ({n_other} of {total} lines read, e.g. {example}) but the "
        f"model is {_a(task)} model, which reads {_LABEL_TEXT[own]}; give it {task} labels, or use "
        f"{_a(other_task)} model"
    )


def _a(task: str) -> str:
    """``'obb'`` -> ``an 'obb'``, ``'detect'`` -> ``a 'detect'``."""
    return f"{'an' if task[0] in 'aeiou' else 'a'} {task!r}"


def no_instances_note(data: str, split: str, n_images: int) -> str:
    """The warning for an evaluation over no labelled object: every metric is 0 and says nothing."""
    return (
        f"{data}: split {split!r} has 0 labelled objects in its {n_images} images (all background, or every "
        "label line dropped: see the scan report); its metrics measure nothing"
    )


# ---------------------------------------------------------------------------------------------- input size
def format_size(size: tuple[int, int]) -> str:
    """``(h, w)`` as ``HxW``."""
    return f"{size[0]}x{size[1]}"


def input_size_problem(
    what: str, exported: tuple[int, int], given: tuple[int, int] | None, flag: str = "--imgsz"
) -> str | None:
    """A size asked for that differs from a file's fixed input size, as one line naming both and the exact
    value to pass (``--imgsz H,W`` on a command line, ``imgsz=(H, W)`` in Python; one integer for a square
    size); None when they agree or nothing was asked."""
    if given is None or tuple(given) == tuple(exported):
        return None
    cli = flag.startswith("-")  # a command line's ``--imgsz 64,96``, else Python's ``imgsz=(64, 96)``
    return (
        f"{what}: exported for {format_size(exported)} input (height x width, fixed), "
        f"{_size_value(flag, given, cli)} given; pass {_size_value(flag, exported, cli)} or leave {flag} out"
    )


def _size_value(flag: str, size: tuple[int, int], cli: bool) -> str:
    h, w = size
    if cli:
        return f"{flag} {h}" if h == w else f"{flag} {h},{w}"
    return f"{flag}={h}" if h == w else f"{flag}=({h}, {w})"


# ---------------------------------------------------------------------------------------------- kind vs role
def onnx_kind(metadata: Mapping[str, object]) -> str | None:
    """The kind an exported file's metadata names (:data:`DETECTOR`, :data:`ACTION_NET`), None when unknown."""
    tag = metadata.get("format")
    if tag == ACTION_NET_FORMAT:
        return ACTION_NET
    if tag == DETECTOR_FORMAT or "names" in metadata:  # a detector of another tool that names its classes
        return DETECTOR
    return None


def checkpoint_kind(ckpt: object) -> str | None:
    """The kind of a loaded checkpoint dict: a detector's holds ``model_yaml``, an action network's its tag."""
    if not isinstance(ckpt, Mapping):
        return None
    if ckpt.get("format") == ACTION_CHECKPOINT_FORMAT:
        return ACTION_NET
    if "model_yaml" in ckpt:
        return DETECTOR
    return None


def sniff_checkpoint_kind(path: str | os.PathLike) -> str | None:
    """The kind of a ``torch.save`` file without torch and without unpickling: the tags in its pickle bytes.

    A checkpoint is a zip archive whose ``data.pkl`` holds the dict's keys and strings as text; None when
    the file is no such archive or carries neither tag.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            pickles = [n for n in archive.namelist() if n.endswith("data.pkl")]
            raw = archive.read(pickles[0]) if pickles else b""
    except (OSError, zipfile.BadZipFile, KeyError, ValueError):
        return None
    if ACTION_CHECKPOINT_FORMAT.encode() in raw:
        return ACTION_NET
    if b"model_yaml" in raw:
        return DETECTOR
    return None


def kind_problem(what: str, found: str | None, expected: str, role: str = "") -> str | None:
    """A model of the wrong kind for its role, as one line naming the file, what it is and what ``role``
    (``"the action tracker"``) needs; None when ``found`` is ``expected`` or unknown (the caller's own
    checks then apply)."""
    if found is None or found == expected:
        return None
    return f"{what}: this is {_KIND_TEXT[found]}; {_TAKEN_BY[found]}; {role or 'this use'} needs {_KIND_TEXT[expected]}"
