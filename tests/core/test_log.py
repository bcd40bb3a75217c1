"""Library messages go through the ``uadlib`` logger: silenced, redirected and detailed as users ask."""

from __future__ import annotations

import ast
import importlib
import logging
import os
import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import pytest

from uadlib.ablate.progress import Progress
from uadlib.cli.args import apply_verbosity
from uadlib.core import log
from uadlib.data.report import DatasetReport

PACKAGE = Path(log.__file__).resolve().parents[1]
# where print() is the point: the commands' own output, and the protocol lines an arm process writes to log.txt
PRINT_ALLOWED = ("cli/", "ablate/worker.py")


@pytest.fixture(autouse=True)
def restore_logger():
    level, handlers = log.LOGGER.level, list(log.LOGGER.handlers)
    yield
    log.LOGGER.setLevel(level)
    log.LOGGER.handlers[:] = handlers


def _message(text: str = "epoch 1/3: box 1.0") -> None:
    """A library message: an ablation progress line, through the default printer."""
    Progress([("A", 0, 3)]).printer(text)


def test_info_goes_to_the_current_stdout_and_warnings_to_stderr(capsys):
    _message("an info line")
    logging.getLogger("uadlib.engine.trainer").warning("a warning line")
    out, err = capsys.readouterr()
    assert out == "an info line\n" and err == "a warning line\n"


@pytest.mark.parametrize(
    "silence",
    [
        lambda: log.set_verbosity("quiet"),
        lambda: logging.getLogger("uadlib").setLevel(logging.WARNING),
        lambda: apply_verbosity(importlib.import_module("uadlib.cli.mission").build_parser().parse_args(["--quiet"])),
    ],
    ids=["set_verbosity", "logger-level", "--quiet"],
)
def test_a_library_message_can_be_silenced(capsys, silence):
    silence()
    _message()
    logging.getLogger("uadlib.data").warning("still shown")
    out, err = capsys.readouterr()
    assert out == "" and err == "still shown\n"


def test_verbose_shows_debug_lines(capsys):
    logger = logging.getLogger("uadlib.data.dataset")
    logger.debug("a detail")
    assert capsys.readouterr().out == ""
    apply_verbosity(importlib.import_module("uadlib.cli.train").build_parser().parse_args(["-v"]))
    logger.debug("a detail")
    assert capsys.readouterr().out == "a detail\n"


def test_set_verbosity_names_and_previous_level():
    assert log.set_verbosity("verbose") == logging.INFO
    assert log.set_verbosity(logging.ERROR) == logging.DEBUG and log.LOGGER.level == logging.ERROR
    with pytest.raises(ValueError, match="quiet, normal, verbose"):
        log.set_verbosity("loud")
    assert log.get_logger("engine").name == "uadlib.engine" == log.get_logger("uadlib.engine").name


def test_a_users_handler_receives_the_messages_instead_of_the_console(capsys):
    records: list[logging.LogRecord] = []
    handler = logging.Handler()
    handler.emit = records.append  # type: ignore[method-assign]
    logging.getLogger("uadlib").addHandler(handler)
    _message("to the user's handler")
    assert [r.getMessage() for r in records] == ["to the user's handler"]
    assert records[0].name == "uadlib.ablate.progress" and records[0].levelno == logging.INFO
    assert capsys.readouterr().out == ""  # the console handler stepped aside


def test_a_null_handler_leaves_the_messages_to_the_root_loggers_handlers(capsys, caplog):
    logging.getLogger("uadlib").addHandler(logging.NullHandler())
    caplog.set_level(logging.INFO)
    _message("to the root")
    assert "to the root" in caplog.messages
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize(
    ("value", "level", "stderr"),
    [("quiet", logging.WARNING, ""), ("verbose", logging.DEBUG, ""), ("loud", logging.INFO, "UADLIB_VERBOSITY")],
)
def test_the_environment_variable_sets_the_default(value, level, stderr):
    code = "import uadlib.core.log as l; print(l.LOGGER.level)"
    env = {**os.environ, "UADLIB_VERBOSITY": value}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert int(done.stdout) == level
    assert (stderr in done.stderr) if stderr else done.stderr == ""


def _commands() -> list[tuple[str, str]]:
    scripts = [ep for ep in entry_points(group="console_scripts") if ep.value.startswith("uadlib.cli.")]
    return sorted({(ep.name, ep.value.split(":")[0]) for ep in scripts})


def _minimal_argv(ap) -> list[str]:
    """Values for a parser's required arguments, so that only the flags under test decide."""
    argv = []
    for action in ap._actions:
        value = str(action.choices[0]) if action.choices else "x"
        if not action.option_strings and action.nargs not in ("?", "*"):
            argv.append(value)
        elif action.option_strings and action.required:
            argv += [action.option_strings[-1], value]
    return argv


def test_every_command_is_listed():
    assert len(_commands()) >= 11 and ("uad-train", "uadlib.cli.train") in _commands()


@pytest.mark.parametrize(("prog", "module"), _commands(), ids=[c[0] for c in _commands()])
def test_every_command_takes_quiet_and_verbose_but_not_both(prog, module, capsys):
    ap = importlib.import_module(module).build_parser()
    argv = _minimal_argv(ap)
    for flags, quiet, verbose in ((["-q"], True, False), (["--quiet"], True, False), (["-v"], False, True)):
        ns = ap.parse_args([*argv, *flags])
        assert (ns.quiet, ns.verbose) == (quiet, verbose)
    ns = ap.parse_args([*argv, "--verbose"])
    assert (ns.quiet, ns.verbose) == (False, True)
    with pytest.raises(SystemExit) as e:
        ap.parse_args([*argv, "--quiet", "--verbose"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1 and f"{prog}: error:" in err and "not allowed with" in err


def test_uad_train_maps_the_flags_onto_its_keys(monkeypatch):
    seen = []

    class Stop(Exception):
        pass

    def fake(recipe, overrides):
        seen.append(overrides)
        raise Stop

    import uadlib.engine.trainer

    monkeypatch.setattr(uadlib.engine.trainer, "Trainer", fake)
    from uadlib.cli.train import main

    for argv, keys in (
        (["--quiet"], {"verbose": False, "progress": False}),
        (["-v"], {"verbose": True}),
        (["-q", "progress=true"], {"verbose": False, "progress": True}),  # a key given wins for that key
    ):
        with pytest.raises(Stop):
            main(argv)
        assert {k: seen[-1][k] for k in keys} == keys
    assert log.LOGGER.level == logging.WARNING  # and the logger's level (the last call had -q)


def _report(n: int) -> DatasetReport:
    report = DatasetReport("flight", n_images=n + 2, n_valid=n + 2, n_boxes=5)
    for i in range(n):
        report.add(
            "missing_label",
            f"/data/flight/labels/train/bg_{i}.txt",
            f"background image /data/flight/images/train/bg_{i}.jpg",
        )
    report.add("degenerate", "/data/flight/labels/train/a.txt", "line 2")
    return report


def test_background_images_are_summarised_in_one_line():
    summary = _report(7).summary().splitlines()
    background = [ln for ln in summary if "missing_label" in ln]
    assert background == [
        "  7 x missing_label (no label file: kept as a background image): bg_0.jpg, bg_1.jpg, bg_2.jpg (+4 more)"
    ]
    assert not any("bg_5" in ln or "/data/flight/images" in ln for ln in summary)
    assert "/data/flight/labels/train/a.txt: line 2" in "\n".join(summary)  # other kinds keep their file list
    assert "(+" not in _report(2).summary() and "bg_0.jpg, bg_1.jpg\n" in _report(2).summary() + "\n"
    listing = _report(7).background_listing().splitlines()
    assert (
        listing[0].startswith("flight: 7 x missing_label")
        and len(listing) == 8
        and listing[-1].endswith("images/train/bg_6.jpg")
    )
    assert DatasetReport().background_listing() == ""


def test_the_dataset_lists_its_background_files_only_when_verbose(tmp_path, capsys):
    cv2 = pytest.importorskip("cv2")
    np = pytest.importorskip("numpy")
    from uadlib.data.dataset import YOLODataset

    images, labels = tmp_path / "images", tmp_path / "labels"
    images.mkdir()
    labels.mkdir()
    for i in range(5):
        cv2.imwrite(str(images / f"im{i}.png"), np.full((32, 32, 3), 40 * i, np.uint8))
    (labels / "im0.txt").write_text("0 0.5 0.5 0.2 0.2\n")
    YOLODataset(images, imgsz=32, cache_labels=False)
    out = capsys.readouterr().out
    assert "4 x missing_label" in out and "im1.png, im2.png, im3.png (+1 more)" in out
    assert str(images) not in out and str(labels) not in out  # no full path at the default level
    log.set_verbosity("verbose")
    YOLODataset(images, imgsz=32, cache_labels=False)
    out = capsys.readouterr().out
    assert all(str(images / f"im{i}.png") in out and str(labels / f"im{i}.txt") in out for i in range(1, 5))
    log.set_verbosity("quiet")
    YOLODataset(images, imgsz=32, cache_labels=False)
    assert capsys.readouterr().out == ""


def _print_uses(path: Path) -> list[int]:
    tree = ast.parse(path.read_text(), str(path))
    return [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Name) and n.id == "print"]


def test_no_library_module_prints():
    """print() (called, or passed as a default like ``log=print``) only in the commands and the arm protocol."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith(PRINT_ALLOWED):
            continue
        lines = _print_uses(path)
        if lines:
            found[rel] = lines
    assert len(list(PACKAGE.rglob("*.py"))) > 100  # the walk saw the package
    assert found == {}, f"use the uadlib logger (uadlib.core.log), not print(): {found}"


def test_the_print_check_can_fail(tmp_path):
    (tmp_path / "m.py").write_text("def f(log=print):\n    print('x')\n")
    assert _print_uses(tmp_path / "m.py") == [1, 2]
