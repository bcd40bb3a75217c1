"""``uadlib.worlds`` is lazy and each exported name is the object of the module it names."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import uadlib.worlds


def test_importing_the_package_loads_no_renderer():
    code = "import sys, uadlib.worlds; print(sorted(m for m in sys.modules if m.startswith('uadlib.')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "['uadlib.worlds']"


@pytest.mark.parametrize("name", uadlib.worlds.__all__)
def test_every_exported_name_is_the_object_of_its_module(name):
    module = importlib.import_module(uadlib.worlds._WHERE[name])
    assert getattr(uadlib.worlds, name) is getattr(module, name)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'simulate_flight'"):
        uadlib.worlds.simulate_flight  # noqa: B018  # the loops live in uadlib.sim
