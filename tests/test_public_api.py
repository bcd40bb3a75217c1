"""The public surface in tiers, pinned: the ``uadlib`` facade and every package's ``__all__``.

``tests/public_api.txt`` lists one ``package: name`` line per public name. A change to the surface
(a name added, renamed or dropped) fails this test with the difference, so it is a visible diff in
the same commit as the change: regenerate the file with ``python tests/test_public_api.py`` and
review what it adds and removes.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
from pathlib import Path

import uadlib

SNAPSHOT = Path(__file__).with_name("public_api.txt")


def packages() -> list[str]:
    """Every package under uadlib (modules with an ``__init__``), sorted; data packages excluded."""
    names = ["uadlib"]
    for info in pkgutil.walk_packages(uadlib.__path__, "uadlib."):
        if info.ispkg and info.name.split(".")[1] not in ("configs", "recipes", "weights"):
            names.append(info.name)
    return sorted(names)


def surface() -> list[str]:
    lines = []
    for name in packages():
        module = importlib.import_module(name)
        for public in sorted(getattr(module, "__all__", ())):
            lines.append(f"{name}: {public}")
    return lines


def test_every_public_name_is_importable_where_it_is_listed():
    missing = []
    for line in surface():
        package, name = line.split(": ")
        if not hasattr(importlib.import_module(package), name):
            missing.append(line)
    assert missing == []


def test_the_public_surface_matches_the_snapshot():
    want = SNAPSHOT.read_text(encoding="utf-8").splitlines()
    have = surface()
    added = sorted(set(have) - set(want))
    removed = sorted(set(want) - set(have))
    assert (added, removed) == ([], []), (
        f"the public surface changed: added {added}, removed {removed}; if intended, regenerate "
        f"{SNAPSHOT.name} with `python tests/test_public_api.py` and commit it with the change"
    )


def test_the_facade_is_a_small_tier():
    assert len(uadlib.__all__) <= 10


if __name__ == "__main__":
    SNAPSHOT.write_text("\n".join(surface()) + "\n", encoding="utf-8")
    print(f"wrote {SNAPSHOT} ({len(surface())} names)", file=sys.stderr)
