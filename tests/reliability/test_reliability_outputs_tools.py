"""The output side of uad-val, uad-synth and uad-mission: where they write is checked before any work
(a file in the way, an immutable folder, a full disk: one line, exit status 2, nothing written), and
Ctrl-C during the work is one line with exit status 130."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from uadlib.cli import mission, synth, val

from .conftest import exit_status
from .faults import file_in_way, full_disk, immutable_dir

PROGS = {val.main: "uad-val", synth.main: "uad-synth", mission.main: "uad-mission"}
COMMANDS = pytest.mark.parametrize("main", list(PROGS), ids=list(PROGS.values()))


def _argv(main: Callable, place: Path) -> list[str]:
    """The command's ordinary run writing under ``place``; uad-val's model and data need not exist, as the
    output place is checked before either is read."""
    if main is val.main:
        return ["missing.pt", "--data", "missing.yaml", "--project", str(place), "--name", "v"]
    if main is synth.main:
        return ["uad", str(place / "set"), "--n-train", "1", "--n-val", "1", "--imgsz", "64"]
    return ["--out", str(place / "mission.png")]


def _one_line(capsys, main: Callable, *words: str) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"{PROGS[main]}:") and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


@COMMANDS
def test_a_file_in_the_way_is_one_line_exit_2(tmp_path, capsys, main):
    place = file_in_way(tmp_path)
    assert exit_status(main, _argv(main, place)) == 2
    _one_line(capsys, main, "error:", str(place), "is a file")
    assert place.read_text() == "x"


@COMMANDS
def test_an_immutable_folder_is_one_line_exit_2(tmp_path, capsys, main):
    with immutable_dir(tmp_path / "ro") as place:
        assert exit_status(main, _argv(main, place)) == 2
        _one_line(capsys, main, "error:", "cannot create files")
        assert list(place.iterdir()) == []


@COMMANDS
def test_a_full_disk_is_one_line_exit_2(tmp_path, capsys, main):
    with full_disk(tmp_path / "full") as place:
        assert exit_status(main, _argv(main, place)) == 2
        _one_line(capsys, main, "error:", "its disk is full")


def test_a_run_name_that_is_not_one_folder_is_refused(tmp_path, capsys):
    argv = ["missing.pt", "--data", "missing.yaml", "--project", str(tmp_path), "--name", "../../x"]
    assert exit_status(val.main, argv) == 2
    _one_line(capsys, val.main, "plain folder name")
    assert list(tmp_path.iterdir()) == []


@COMMANDS
def test_ctrl_c_during_the_work_is_one_line_exit_130(tmp_path, capsys, monkeypatch, main):
    def interrupted(*a, **k):
        raise KeyboardInterrupt

    if main is val.main:
        monkeypatch.setattr(val, "_run", interrupted)
    elif main is synth.main:
        import uadlib.data.synth as synth_data

        monkeypatch.setattr(synth_data, "make_uad_dataset", interrupted)
    else:
        import uadlib.sim.mission.loop as loop

        monkeypatch.setattr(loop, "run_mission", interrupted)
    assert exit_status(main, _argv(main, tmp_path)) == 130
    _one_line(capsys, main, "interrupted")
    assert not (tmp_path / "set").exists() and not (tmp_path / "mission.png").exists()
