"""What a dataset scan found wrong, counted per kind and naming the files.

Bad input never stops training: every problem is fixed or skipped by the rule documented for its
kind (``PROBLEM_KINDS``), recorded here, and summarised once when the dataset is built.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field

# kind -> what was done about it (the rule; docs/data.md explains each)
PROBLEM_KINDS: dict[str, str] = {
    "corrupt_image": "image unreadable, truncated or smaller than 10 px: image skipped",
    "missing_label": "no label file: kept as a background image",
    "empty_label": "empty label file: kept as a background image",
    "wrong_columns": "label line with the wrong number of columns: line dropped",
    "non_numeric": "label line with a non-numeric or non-finite value: line dropped",
    "bad_class": "class id negative, not an integer or >= nc: line dropped",
    "clipped": "coordinates slightly outside [0, 1]: clipped into the image",
    "out_of_bounds": "coordinates far outside [0, 1]: line dropped",
    "degenerate": "box with zero width or height: line dropped",
    "duplicate": "duplicate label line: removed",
    "load_failed": "image failed to load during training: replaced by another image",
}

SUMMARY_FILES = 20  # files named per kind in the printed summary; the attribute holds them all
# kept as background images, not wrong: one line with a few names each (the detail lists them all)
BACKGROUND_KINDS = ("missing_label", "empty_label")
BACKGROUND_NAMES = 3


@dataclass
class DatasetReport:
    """Problems found in a dataset: ``problems[kind]`` lists ``"file: detail"`` entries."""

    name: str = "dataset"
    n_images: int = 0
    n_valid: int = 0
    n_boxes: int = 0
    problems: dict[str, list[str]] = field(default_factory=dict)

    def add(self, kind: str, file: str, detail: str = "") -> None:
        if kind not in PROBLEM_KINDS:
            raise KeyError(f"unknown dataset problem kind {kind!r}; known: {sorted(PROBLEM_KINDS)}")
        self.problems.setdefault(kind, []).append(f"{file}: {detail}" if detail else file)

    @property
    def counts(self) -> dict[str, int]:
        """Number of occurrences of each problem kind that occurred."""
        return {kind: len(entries) for kind, entries in self.problems.items() if entries}

    def files(self, kind: str) -> list[str]:
        """The distinct files with a problem of ``kind`` (in scan order)."""
        seen: dict[str, None] = {}
        for entry in self.problems.get(kind, []):
            seen.setdefault(entry.split(": ", 1)[0], None)
        return list(seen)

    def merge(self, other: DatasetReport) -> None:
        for kind, entries in other.problems.items():
            self.problems.setdefault(kind, []).extend(entries)

    def classes_beyond(self) -> tuple[int, int] | None:
        """``(count, highest id)`` of the label lines dropped for a class id >= nc, or None.

        Many of them mean the labels and the dataset YAML's ``names`` disagree (a YAML for
        another label set, or classes left out of ``names``).
        """
        ids = []
        for entry in self.problems.get("bad_class", []):
            m = re.search(r"class (\S+) \(nc=(\d+)\)", entry)
            if m:
                try:
                    c = float(m.group(1))
                except ValueError:
                    continue
                if c.is_integer() and c >= int(m.group(2)):
                    ids.append(int(c))
        return (len(ids), max(ids)) if ids else None

    def classes_beyond_message(self) -> str | None:
        beyond = self.classes_beyond()
        if beyond is None:
            return None
        n, top = beyond
        return (
            f"{self.name}: {n} label line(s) have a class id beyond the dataset YAML's names (highest id {top}); "
            "they are dropped: do the labels and the YAML's names agree?"
        )

    def summary(self, note: str = "") -> str:
        """A human-readable summary: totals, then each problem kind with its rule and files."""
        lines = [
            f"{self.name}: {self.n_images} images, {self.n_valid} usable, {self.n_boxes} boxes"
            + ("" if self.counts else ", no problems found")
            + (f" ({note})" if note else "")
        ]
        mismatch = self.classes_beyond_message()
        if mismatch:
            lines.append(f"  warning: {mismatch}")
        for kind in PROBLEM_KINDS:
            entries = self.problems.get(kind)
            if not entries:
                continue
            if kind in BACKGROUND_KINDS:
                lines.append(self.background_line(kind))
                continue
            lines.append(f"  {len(entries)} x {kind} ({PROBLEM_KINDS[kind]}):")
            for entry in entries[:SUMMARY_FILES]:
                lines.append(f"    {entry}")
            if len(entries) > SUMMARY_FILES:
                lines.append(f"    ... and {len(entries) - SUMMARY_FILES} more (all listed in dataset.report)")
        return "\n".join(lines)

    def background_line(self, kind: str) -> str:
        """One summary line for a background kind: the count and the first images' names (not their folders)."""
        entries = self.problems.get(kind, [])
        names = ", ".join(_background_name(e) for e in entries[:BACKGROUND_NAMES])
        more = f" (+{len(entries) - BACKGROUND_NAMES} more)" if len(entries) > BACKGROUND_NAMES else ""
        return f"  {len(entries)} x {kind} ({PROBLEM_KINDS[kind]}): {names}{more}"

    def background_listing(self) -> str:
        """Every background entry with its paths, one per line ('' when there is none): the detail of the
        summary's background lines."""
        lines = []
        for kind in BACKGROUND_KINDS:
            entries = self.problems.get(kind, [])
            if entries:
                lines.append(f"{self.name}: {len(entries)} x {kind} ({PROBLEM_KINDS[kind]}):")
                lines += [f"    {e}" for e in entries]
        return "\n".join(lines)

    def to_json(self) -> str:
        return json.dumps(
            {
                "name": self.name,
                "n_images": self.n_images,
                "n_valid": self.n_valid,
                "n_boxes": self.n_boxes,
                "problems": self.problems,
            }
        )

    @classmethod
    def from_json(cls, text: str) -> DatasetReport:
        d = json.loads(text)
        return cls(d["name"], d["n_images"], d["n_valid"], d["n_boxes"], d["problems"])


def _background_name(entry: str) -> str:
    """The file name a background entry is about: the image its detail names (the scan writes
    ``LABEL: background image IMAGE``), else the label file."""
    label, _, detail = entry.partition(": ")
    shown = detail.removeprefix("background image ") if detail.startswith("background image ") else label
    return shown.replace("\\", "/").rsplit("/", 1)[-1]
