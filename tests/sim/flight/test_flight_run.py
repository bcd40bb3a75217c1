"""fly_course: the flight of ``uad-avoid --sim`` as a library call, with its run folder and report."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uadlib.core.files import dumps_json
from uadlib.runtime.results import Detection
from uadlib.sim import FlightReport, fly_course


class _NoBoxes:
    """A detector that sees nothing (the planner then decides on the centre region's depth alone)."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, image: np.ndarray) -> list[Detection]:
        assert image.ndim == 3 and image.dtype == np.uint8
        self.calls += 1
        return []


def test_the_true_boxes_fly_without_a_model(tmp_path):
    records = []
    flight = fly_course(None, tmp_path / "run", seed=3, max_steps=2, draw=False, on_frame=records.append)
    assert isinstance(flight, FlightReport) and flight.save_dir == tmp_path / "run"
    assert flight.result.steps == 2 and flight.result.outcome == "stuck"
    assert [r["frame"] for r in records] == ["000000", "000001"]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    # strict JSON: a metric with no value (the goal offset of a flight that stopped short) is null
    assert summary == json.loads(dumps_json(flight.summary)) and summary["model"] == "ground-truth boxes"
    assert json.loads((tmp_path / "run" / "flight.json").read_text()) == summary["flight"]
    assert summary["flight"]["seed"] == 3 and summary["flight"]["family"] == "standard"
    assert len(flight.report) == 1 and flight.report[0].startswith("flight: course 3, ground-truth boxes: stuck")
    assert not (tmp_path / "run" / "left").exists() and not (tmp_path / "run" / "overlays").exists()


@pytest.mark.slow  # a second flight; the default run flies one above and tests/cli/test_cli_avoid.py two more
def test_a_detector_callable_flies_and_is_named_in_the_report(tmp_path):
    detector = _NoBoxes()
    flight = fly_course(None, tmp_path, seed=1, detector=detector, max_steps=2, draw=False, save_frames=True)
    assert detector.calls == 2
    assert flight.summary["model"] == "_NoBoxes" and flight.summary["frames"] == 2
    assert flight.report[1].startswith("detector: _NoBoxes, ") and "MB" not in flight.report[1]
    assert len(list((tmp_path / "right").glob("*.png"))) == 2 and (tmp_path / "calib.yaml").is_file()


def test_a_bad_suite_is_one_line_before_anything_flies(tmp_path):
    with pytest.raises(ValueError, match="suite"):
        fly_course(None, tmp_path / "run", seed=0, suite="easy")
    assert not (tmp_path / "run").exists()


@pytest.mark.slow  # a hard course renders some twenty obstacles per frame
def test_a_hard_course_flies_and_records_its_family(tmp_path):
    from uadlib.sim.flight.course import make_course

    flight = fly_course(None, tmp_path, seed=0, suite="hard", max_steps=1, draw=False)
    family = make_course(0, suite="hard").family
    assert family != "standard" and flight.summary["flight"]["family"] == family
    assert json.loads((tmp_path / "flight.json").read_text())["family"] == family
