"""The obstacle kinds of paper 000's Algorithm 2 and the sampling circles each one ranges with.

Algorithm 2 centres its circles on the detection box and picks their radii "based on the attributes of
the obstacle", then scales them by the box size: ``p_k = floor(min(W, L) * radii_k / 100)``, so a
kind's radii are percentages of the box's shorter side. Its pseudo-code shows only the tree row, whose
radii [4, 8, 16, 20] are also used as fixed pixel radii once the box is larger than 100 px on its
shorter side (where the two rules meet: at 100 px both give 4, 8, 16, 20 px). The other rows are
chosen here so that every circle stays on the object (docs/avoid.md gives the reasons).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import ClassVar

import numpy as np

# Percent of min(W, L). The largest circle of each kind stays well inside the silhouette: a pole's
# shorter side is its width, and 16 % of it keeps the circle within the middle third of the pole, off
# its edges (where SGBM's block fattens the background in) and where a cylinder is nearly flat.
_RELATIVE_RADII: dict[str, tuple[float, ...]] = {
    "pole": (4.0, 8.0, 12.0, 16.0),
    "tree": (4.0, 8.0, 16.0, 20.0),
    "person": (4.0, 8.0, 12.0, 16.0),
    "car": (5.0, 10.0, 20.0, 30.0),
}
_FIXED_RADII_PX: dict[str, tuple[float, ...]] = {"tree": (4.0, 8.0, 16.0, 20.0)}


def _frozen_mapping(values: Mapping[str, tuple[float, ...]], what: str) -> Mapping[str, tuple[float, ...]]:
    out: dict[str, tuple[float, ...]] = {}
    for kind, radii in values.items():
        r = tuple(float(v) for v in radii)
        if not isinstance(kind, str) or not kind:
            raise ValueError(f"ObstacleKinds.{what}: kind names must be non-empty strings, got {kind!r}")
        if not r:
            raise ValueError(f"ObstacleKinds.{what}[{kind!r}]: needs at least one radius")
        if not all(np.isfinite(v) and v >= 0 for v in r):
            raise ValueError(f"ObstacleKinds.{what}[{kind!r}]: radii must be finite and >= 0, got {r}")
        out[kind] = r
    return MappingProxyType(out)


@dataclass(frozen=True)
class ObstacleKinds:
    """Sampling circles per obstacle kind (the radii table of Algorithm 2).

    Attributes:
        relative_radii: kind -> radii in percent of the box's shorter side, min(W, L) (Algorithm 2's
            ``p_k = floor(min(W, L) * radii_k / 100)``). At most 50 %: a larger circle leaves the box.
        fixed_radii_px: kind -> radii in pixels used instead once min(W, L) > ``fixed_above_px`` (the
            tree rule of Algorithm 2); kinds not listed always scale.
        fixed_above_px: the box size (shorter side, pixels) above which the fixed radii apply.
    """

    POLE: ClassVar[str] = "pole"
    TREE: ClassVar[str] = "tree"
    PERSON: ClassVar[str] = "person"
    CAR: ClassVar[str] = "car"

    relative_radii: Mapping[str, tuple[float, ...]] = field(default_factory=lambda: dict(_RELATIVE_RADII))
    fixed_radii_px: Mapping[str, tuple[float, ...]] = field(default_factory=lambda: dict(_FIXED_RADII_PX))
    fixed_above_px: float = 100.0

    def __post_init__(self) -> None:
        relative = _frozen_mapping(self.relative_radii, "relative_radii")
        fixed = _frozen_mapping(self.fixed_radii_px, "fixed_radii_px")
        if not relative:
            raise ValueError("ObstacleKinds.relative_radii: needs at least one kind")
        for kind, radii in relative.items():
            if max(radii) > 50:
                raise ValueError(
                    f"ObstacleKinds.relative_radii[{kind!r}]: radii above 50 % of the box side leave the box, "
                    f"got {radii}"
                )
        unknown = sorted(set(fixed) - set(relative))
        if unknown:
            raise ValueError(f"ObstacleKinds.fixed_radii_px: kinds {unknown} have no relative_radii row")
        if not (np.isfinite(self.fixed_above_px) and self.fixed_above_px >= 0):
            raise ValueError(f"ObstacleKinds.fixed_above_px must be finite and >= 0, got {self.fixed_above_px}")
        object.__setattr__(self, "relative_radii", relative)
        object.__setattr__(self, "fixed_radii_px", fixed)
        object.__setattr__(self, "_tables", self._build_tables())

    def __hash__(self) -> int:
        return hash((tuple(self.relative_radii.items()), tuple(self.fixed_radii_px.items()), self.fixed_above_px))

    @property
    def names(self) -> tuple[str, ...]:
        """The kinds, in table order."""
        return tuple(self.relative_radii)

    @property
    def max_circles(self) -> int:
        """The largest number of circles any kind samples."""
        rows = list(self.relative_radii.values()) + list(self.fixed_radii_px.values())
        return max(len(r) for r in rows)

    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(relative (K, C), fixed (K, C), has_fixed (K,)) in ``names`` order, NaN-padded to C circles.

        The padding lets boxes of kinds with fewer circles share one array; a NaN radius is no circle.
        Built once (the table is frozen); the arrays are read-only.
        """
        tables: tuple[np.ndarray, np.ndarray, np.ndarray] = self.__dict__["_tables"]
        return tables

    def _build_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        kinds, c = self.names, self.max_circles
        relative = np.full((len(kinds), c), np.nan)
        fixed = np.full((len(kinds), c), np.nan)
        for i, kind in enumerate(kinds):
            relative[i, : len(self.relative_radii[kind])] = self.relative_radii[kind]
            if kind in self.fixed_radii_px:
                fixed[i, : len(self.fixed_radii_px[kind])] = self.fixed_radii_px[kind]
        has_fixed = np.array([kind in self.fixed_radii_px for kind in kinds], bool)
        for table in (relative, fixed, has_fixed):
            table.setflags(write=False)
        return relative, fixed, has_fixed
