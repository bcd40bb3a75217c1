"""Reading images and YOLO / YOLO-OBB label files robustly.

Label formats (one object per line, whitespace-separated, coordinates normalised by the image
width for x and the image height for y):

- detection: ``cls cx cy w h``; a line ``cls x1 y1 x2 y2 ... xk yk`` (k >= 3, a segmentation
  polygon) is accepted and replaced by the polygon's axis-aligned hull;
- oriented (OBB): ``cls x1 y1 x2 y2 x3 y3 x4 y4``, the four corners in order.

Every malformed line is dropped or fixed by the rule of its problem kind (see
:data:`uadlib.data.report.PROBLEM_KINDS`); nothing here raises on bad data.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from uadlib.core.boxes import xywh2xyxy, xyxy2xywh

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
# coordinates within this margin outside [0, 1] are clipped (detection) or kept (OBB, whose
# rotated corners may legitimately poke out of the image); further out the line is dropped
COORD_TOLERANCE = 0.05
MIN_IMAGE_SIDE = 10
ROUNDING = 1e-6

Problem = tuple[str, str]  # (kind, detail)


def verify_image(path: str | Path) -> tuple[tuple[int, int] | None, str]:
    """Check that an image decodes completely; return ((h, w), "") or (None, why not)."""
    try:
        data = np.fromfile(str(path), dtype=np.uint8)
    except OSError as err:
        return None, f"cannot read ({err.strerror})"
    if data.size == 0:
        return None, "empty file"
    img = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if img is None:
        return None, "cannot be decoded"
    if data[:2].tobytes() == b"\xff\xd8":
        # a JPEG ends with the end-of-image marker FF D9, which entropy-coded data never contains
        # (0xFF is byte-stuffed there): without it the file was cut short, and the decoder
        # silently filled the missing rows with grey
        if b"\xff\xd9" not in data[-4096:].tobytes():
            return None, "truncated JPEG (no end-of-image marker)"
    h, w = img.shape[:2]
    if min(h, w) < MIN_IMAGE_SIDE:
        return None, f"too small ({w}x{h} px)"
    return (h, w), ""


def _parse_lines(text: str, task: str, nc: int | None, problems: list[Problem]) -> list[list[float]]:
    """Tokenise lines; drop (and record) wrong column counts, non-numeric values and bad classes."""
    rows: list[list[float]] = []
    expected = "5 (cls cx cy w h)" if task == "detect" else "9 (cls x1 y1 ... x4 y4)"
    for lineno, line in enumerate(text.splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        n = len(tokens)
        polygon = task == "detect" and n >= 7 and n % 2 == 1
        if not (n == 5 if task == "detect" else n == 9) and not polygon:
            problems.append(("wrong_columns", f"line {lineno}: {n} columns, expected {expected}"))
            continue
        try:
            values = [float(t) for t in tokens]
        except ValueError:
            problems.append(("non_numeric", f"line {lineno}: {line.strip()[:60]!r}"))
            continue
        if not np.isfinite(values).all():
            problems.append(("non_numeric", f"line {lineno}: non-finite value"))
            continue
        c = values[0]
        if c < 0 or not c.is_integer() or (nc is not None and c >= nc):
            bound = f" (nc={nc})" if nc is not None else ""
            problems.append(("bad_class", f"line {lineno}: class {tokens[0]}{bound}"))
            continue
        if polygon:
            xs, ys = values[1::2], values[2::2]
            x1, x2, y1, y2 = min(xs), max(xs), min(ys), max(ys)
            values = [c, (x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1]
        rows.append(values)
    return rows


def _check_detect(arr: np.ndarray, problems: list[Problem]) -> np.ndarray:
    """Range checks for (n, 5) cls xywh rows: drop far-out and degenerate boxes, clip the rest."""
    xyxy = xywh2xyxy(arr[:, 1:5])
    far = ((xyxy < -COORD_TOLERANCE) | (xyxy > 1 + COORD_TOLERANCE)).any(1)
    for i in np.flatnonzero(far):
        problems.append(("out_of_bounds", f"box {arr[i, 1:5].round(4).tolist()}"))
    arr, xyxy = arr[~far], xyxy[~far]
    # overshoot within the rounding of 6-decimal label files is clipped silently
    slightly = ((xyxy < -ROUNDING) | (xyxy > 1 + ROUNDING)).any(1)
    for i in np.flatnonzero(slightly):
        problems.append(("clipped", f"box {arr[i, 1:5].round(4).tolist()}"))
    xyxy = xyxy.clip(0, 1)
    arr = np.concatenate((arr[:, :1], xyxy2xywh(xyxy)), axis=1)
    degenerate = (arr[:, 3] <= 0) | (arr[:, 4] <= 0)
    for i in np.flatnonzero(degenerate):
        problems.append(("degenerate", f"box {arr[i, 1:5].round(4).tolist()}"))
    return arr[~degenerate]


def _check_obb(arr: np.ndarray, problems: list[Problem]) -> np.ndarray:
    """Range checks for (n, 9) cls + corners rows: drop far-out and zero-area quadrilaterals."""
    pts = arr[:, 1:9]
    far = ((pts < -COORD_TOLERANCE) | (pts > 1 + COORD_TOLERANCE)).any(1)
    for i in np.flatnonzero(far):
        problems.append(("out_of_bounds", f"corners {pts[i].round(4).tolist()}"))
    arr = arr[~far]
    x, y = arr[:, 1:9:2], arr[:, 2:9:2]
    area = 0.5 * np.abs((x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y).sum(1))
    degenerate = area <= 1e-12
    for i in np.flatnonzero(degenerate):
        problems.append(("degenerate", f"corners {arr[i, 1:9].round(4).tolist()}"))
    return arr[~degenerate]


def parse_label_text(text: str, task: str = "detect", nc: int | None = None) -> tuple[np.ndarray, list[Problem]]:
    """Parse the text of one label file.

    Returns:
        ``(labels, problems)``: detection ``(n, 5)`` cls cx cy w h or OBB ``(n, 9)`` cls + corners,
        float32, normalised; ``problems`` lists ``(kind, detail)`` for everything fixed or dropped.
    """
    if task not in ("detect", "obb"):
        raise ValueError(f"task must be 'detect' or 'obb', got {task!r}")
    width = 5 if task == "detect" else 9
    problems: list[Problem] = []
    rows = _parse_lines(text, task, nc, problems)
    arr = np.array(rows, dtype=np.float64).reshape(-1, width)
    arr = _check_detect(arr, problems) if task == "detect" else _check_obb(arr, problems)
    if len(arr):
        _, first = np.unique(arr, axis=0, return_index=True)
        n_dup = len(arr) - len(first)
        if n_dup:
            problems.append(("duplicate", f"{n_dup} duplicate line(s) removed"))
            arr = arr[np.sort(first)]
    return arr.astype(np.float32), problems


def read_label_file(path: str | Path, task: str = "detect", nc: int | None = None):
    """Read and parse one label file; a missing or empty file is a background image.

    Returns ``(labels, problems)`` as :func:`parse_label_text`, with ``missing_label`` /
    ``empty_label`` recorded when that applies.
    """
    width = 5 if task == "detect" else 9
    try:
        # utf-8-sig: a byte-order mark (some Windows editors write one) is not part of the first class id
        text = Path(path).read_text(encoding="utf-8-sig", errors="replace")
    except FileNotFoundError:
        return np.zeros((0, width), np.float32), [("missing_label", "background image")]
    except OSError as err:
        return np.zeros((0, width), np.float32), [("missing_label", f"unreadable ({err.strerror})")]
    if not text.strip():
        return np.zeros((0, width), np.float32), [("empty_label", "background image")]
    return parse_label_text(text, task, nc)


LABEL_SAMPLE_FILES = 200  # label files read to tell the labels' format (enough for a verdict, cheap on big sets)


def label_columns(label_files, limit: int = LABEL_SAMPLE_FILES) -> dict[int, tuple[int, str]]:
    """The column counts of the label lines in the first ``limit`` non-empty label files:
    ``{columns: (lines, first file with them)}``; what :func:`uadlib.core.compat.label_task_problem` reads."""
    out: dict[int, tuple[int, str]] = {}
    read = 0
    for path in label_files:
        if read >= limit:
            break
        try:
            text = Path(path).read_text(encoding="utf-8-sig", errors="replace")
        except OSError:
            continue  # missing or unreadable: a background image, already in the scan report
        counts = [len(line.split()) for line in text.splitlines() if line.strip()]
        read += bool(counts)
        for n in counts:
            lines, first = out.get(n, (0, str(path)))
            out[n] = (lines + 1, first)
    return out
