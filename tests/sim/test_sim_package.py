"""``uadlib.sim`` is lazy: importing it loads no loop and no application; each exported name loads its module."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import uadlib.sim


def test_importing_the_package_loads_no_loop_and_no_application():
    code = "import sys, uadlib.sim; print(sorted(m for m in sys.modules if m.startswith('uadlib.')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "['uadlib.sim']"


@pytest.mark.parametrize("name", uadlib.sim.__all__)
def test_every_exported_name_is_the_object_of_its_module(name):
    module = importlib.import_module(uadlib.sim._WHERE[name])
    assert getattr(uadlib.sim, name) is getattr(module, name)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'pole'"):
        uadlib.sim.pole  # noqa: B018  # renderer names live in uadlib.worlds


def test_the_loops_entry_points_are_exported():
    assert {"make_course", "simulate_flight", "fly_course", "simulate_pursuit", "run_road_scenario"} <= set(
        uadlib.sim.__all__
    )
    assert {"simulate_landing", "run_mission"} <= set(dir(uadlib.sim))
