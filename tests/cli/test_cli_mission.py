"""uad-mission: the four mission variants, a summary line each, and the figure where --out says."""

import pytest

from uadlib.cli.mission import build_parser, main


def test_default_output_stays_under_runs():
    assert build_parser().parse_args([]).out == "runs/mission/mission.png"  # runs/ is git-ignored


@pytest.mark.slow
def test_uad_mission_writes_the_figure_into_a_new_folder(tmp_path, capsys):
    out = tmp_path / "new" / "folder" / "mission.png"
    assert main(["--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert out.is_file() and out.stat().st_size > 10_000
    assert "radar + vision" in printed and f"wrote {out}" in printed
