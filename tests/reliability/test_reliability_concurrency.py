"""One owner per run folder for uad-predict, uad-avoid and uad-track: two real processes on one
``--exist-ok`` folder.

The first run is held after its first frame (a wrapper stops its recorder until the test lets it go),
so that the second one certainly starts while the first owns the folder. The second must end in one
line naming the owner's pid, exit status 2, having written nothing; the first then finishes with its
``predictions.json`` / ``commands.jsonl`` / ``tracks.csv`` whole and parseable.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .test_reliability_outputs import _argv, inputs  # noqa: F401  (inputs: the module's fixture)

ROOT = Path(__file__).resolve().parents[2]

# Runs a command's main with one recorder method wrapped: after its first call it says so (the "held"
# file) and waits for the "go" file (at most a minute), then the run goes on at full speed.
HOLD = """
import importlib, sys, time
from pathlib import Path

go, module, owner, method, command = Path(sys.argv[1]), *sys.argv[2:6]
cls = getattr(importlib.import_module(module), owner)
original = getattr(cls, method)

def held(*args, **kwargs):
    out = original(*args, **kwargs)
    go.with_suffix(".held").touch()
    deadline = time.monotonic() + 60
    while not go.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    return out

setattr(cls, method, held)
sys.exit(importlib.import_module(command).main(sys.argv[6:]))
"""

COMMANDS = {
    "uad-predict": ("uadlib.cli.predict", "uadlib.runtime.predict", "_Outputs", "add"),
    "uad-avoid": ("uadlib.cli.avoid", "uadlib.avoid.record", "AvoidRecorder", "write"),
    "uad-track": ("uadlib.cli.track", "uadlib.track.record", "TrackRecorder", "write"),
}


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}


def _main_of(prog: str):
    import importlib

    return importlib.import_module(COMMANDS[prog][0]).main


def _check_whole(prog: str, run: Path) -> None:
    """The first run's records: every line or row parses, one per frame, and its summary agrees."""
    summary = json.loads((run / "summary.json").read_text()) if prog != "uad-predict" else None
    if prog == "uad-predict":
        records = json.loads((run / "predictions.json").read_text())
        assert len(records) == 3 and sorted(p.name for p in (run / "labels").iterdir()) == [
            "000000.txt", "000001.txt", "000002.txt"]  # fmt: skip
    elif prog == "uad-avoid":
        lines = (run / "commands.jsonl").read_text().splitlines()
        assert [json.loads(line)["frame"] for line in lines] == ["000000", "000001"]
        assert summary is not None and summary["frames"] == 2
    else:
        with (run / "tracks.csv").open(newline="") as f:
            rows = list(csv.reader(f))
        assert len(rows) == 4 and len({len(r) for r in rows}) == 1 and "\0" not in "".join(map(str, rows))
        assert summary is not None and summary["frames"] == 3


def _wait_for(path: Path, process: subprocess.Popen, seconds: float = 120) -> None:
    deadline = time.monotonic() + seconds
    while not path.exists():
        if process.poll() is not None:
            out, err = process.communicate()
            pytest.fail(f"the first run ended before its first frame (exit {process.returncode}): {err[-2000:]}")
        if time.monotonic() > deadline:
            process.kill()
            pytest.fail("the first run did not reach its first frame in time")
        time.sleep(0.05)


@pytest.mark.slow  # two real processes each
@pytest.mark.parametrize("prog", list(COMMANDS))
def test_a_second_run_on_a_folder_in_use_is_refused_naming_the_owner(inputs, tmp_path, prog):  # noqa: F811
    command, module, owner, method = COMMANDS[prog]
    argv = [*_argv(_main_of(prog), inputs, tmp_path), "--exist-ok"]
    if prog == "uad-predict":
        argv.append("--save-json")
    go = tmp_path / "go"
    first = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(go), module, owner, method, command, *argv],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for(go.with_suffix(".held"), first)
        run = tmp_path / "run"
        before = sorted(p.name for p in run.rglob("*"))
        second = subprocess.run(
            [sys.executable, "-m", command, *argv], env=_env(), capture_output=True, text=True, timeout=300
        )
        lines = [ln for ln in second.stderr.splitlines() if ln.strip()]
        assert second.returncode == 2, second.stderr
        assert len(lines) == 1 and "Traceback" not in second.stderr, second.stderr
        assert lines[0].startswith(f"{prog}: error:") and f"pid {first.pid}" in lines[0] and str(run) in lines[0]
        assert sorted(p.name for p in run.rglob("*")) == before  # the second run wrote nothing
    finally:
        go.touch()
        out, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    _check_whole(prog, tmp_path / "run")
    # the lock went with its owner: a third run may take the folder again
    assert subprocess.run([sys.executable, "-m", command, *argv], env=_env(), capture_output=True).returncode == 0
