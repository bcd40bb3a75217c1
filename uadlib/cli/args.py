"""What the command lines share: a parser that reports a bad command line in one line, argument types and
the run-folder options."""

from __future__ import annotations

import argparse
import errno
import functools
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, ParamSpec

P = ParamSpec("P")

# What the training side imports and the deployment-only install (pip install uadlib) leaves out.
TRAINING_PACKAGES = ("torch", "onnx")


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports a bad command line in one line (exit status 2), without the usage block."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def unit_interval(text: str) -> float:
    """An argument type: a number in [0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}") from None
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text}")
    return value


def positive_int(text: str) -> int:
    """An argument type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text}")
    return value


def non_negative_int(text: str) -> int:
    """An argument type: an integer >= 0 (counts that may be zero, seeds)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text}")
    return value


def add_run_folder_arguments(ap: argparse.ArgumentParser, project: str) -> None:
    """--project, --name and --exist-ok: where a command's run folder goes (``project/name``, incremented)."""
    ap.add_argument("--project", default=project, help=f"folder of run directories (default {project})")
    ap.add_argument("--name", default="exp", help="run name; exp, exp2, ... (default exp)")
    ap.add_argument("--exist-ok", action="store_true", help="reuse project/name instead of incrementing")


def add_verbosity_arguments(ap: argparse.ArgumentParser, quiet: str = "") -> None:
    """-q/--quiet and -v/--verbose, which exclude each other: the ``uadlib`` logger's level (warnings only;
    DEBUG details). ``quiet`` describes what else the command's --quiet leaves out (a progress bar ...)."""
    group = ap.add_mutually_exclusive_group()
    group.add_argument(
        "-q", "--quiet", action="store_true", help="only warnings and errors" + (f"; {quiet}" if quiet else "")
    )
    group.add_argument("-v", "--verbose", action="store_true", help="also the library's detail (DEBUG) messages")


def apply_verbosity(args: argparse.Namespace) -> None:
    """Set the ``uadlib`` logger's level from --quiet / --verbose; neither leaves it as it is (the default,
    or ``UADLIB_VERBOSITY``)."""
    from uadlib.core.log import set_verbosity

    if getattr(args, "quiet", False):
        set_verbosity("quiet")
    elif getattr(args, "verbose", False):
        set_verbosity("verbose")


def one_line(error: BaseException, limit: int = 600) -> str:
    """An error message on one line: its first line, then the gist of the rest (a data report ...)."""
    lines = [ln.strip() for ln in str(error).splitlines() if ln.strip()] or [type(error).__name__]
    text = lines[0] + (
        " (" + "; ".join(lines[1:4]) + ("; ..." if len(lines) > 4 else "") + ")" if len(lines) > 1 else ""
    )
    return text if len(text) <= limit else text[: limit - 3] + "..."


def make_run_folder(args: argparse.Namespace) -> tuple[Path, bool]:
    """``args.project/args.name`` (``exp2``, ``exp3`` ... when taken, unless ``--exist-ok``), created now;
    and whether this call created it, so that a run that ends with nothing may take it away again."""
    from uadlib.core.files import increment_path

    path = Path(args.project) / args.name
    reused = bool(args.exist_ok) and path.is_dir()
    return increment_path(path, exist_ok=args.exist_ok), not reused


def finish_frames_run(
    prog: str, summary: dict[str, Any], report: str, save_dir: Path, created: bool, source: str
) -> int:
    """The end of a command that turns a stream of frames into one run folder (``uad-track``, ``uad-avoid``).

    Prints the report; exit status 0 when a frame was used. When none was (every frame unreadable;
    each was named in a warning), says so in one line and removes the run folder if this run made it.
    """
    print(report)
    if summary["frames"]:
        print(f"Results saved to {save_dir}")
        return 0
    if created:
        shutil.rmtree(save_dir, ignore_errors=True)
    skipped = len(summary["skipped"])
    print(f"{prog}: no frame of {source} could be used ({skipped} skipped, each named above)", file=sys.stderr)
    return 2


def missing_training_package(error: BaseException) -> str | None:
    """The training-side package (torch, onnx) whose absence ``error`` reports, or None."""
    if not isinstance(error, ModuleNotFoundError):
        return None
    root = (error.name or "").split(".")[0]
    return root if root in TRAINING_PACKAGES else None


def needs_training_packages(prog: str) -> Callable[[Callable[P, int]], Callable[P, int]]:
    """Decorate a command's ``main``: on an install without torch or onnx (the companion-computer install,
    docs/deployment.md) the command says in one line what to install and exits with status 2."""

    def wrap(main: Callable[P, int]) -> Callable[P, int]:
        @functools.wraps(main)
        def run(*args: P.args, **kwargs: P.kwargs) -> int:
            try:
                return main(*args, **kwargs)
            except ModuleNotFoundError as e:
                package = missing_training_package(e)
                if package is None:
                    raise
                print(
                    f"{prog}: needs {package}, which this install leaves out (the deployment side only): "
                    'pip install "uadlib[train]" (see docs/deployment.md)',
                    file=sys.stderr,
                )
                return 2

        return run

    return wrap


# errno values that say where a file could not be written (or read), not what is wrong with the program
_PATH_ERRNOS = frozenset(
    getattr(errno, n)
    for n in ("ENOSPC", "EDQUOT", "EROFS", "EACCES", "EPERM", "ENOTDIR", "EISDIR")
    if hasattr(errno, n)
)


def guarded(prog: str, interrupted: str = "") -> Callable[[Callable[P, int]], Callable[P, int]]:
    """Decorate a command's ``main`` with the guarantees every command gives, in one place.

    - Ctrl-C: one line ``PROG: interrupted[; HINT]`` and exit status 130 (HINT: the interrupt's own text
      when a command raised one naming its run, else ``interrupted``); the command's own
      ``finally`` blocks have closed its records and marked its state files by then.
    - An output location that cannot be written (:class:`uadlib.core.files.OutputPathError`, from the
      checks made before any work) or a write that fails on the way (disk full, read-only, no
      permission): one line naming the file and the reason, exit status 2. The atomic writers have left
      the previous file in place.
    - A run folder another run holds (:class:`uadlib.core.files.RunDirLocked`, from ``RunFolder``): one
      line naming the folder and the owner's pid, exit status 2.
    """

    def wrap(main: Callable[P, int]) -> Callable[P, int]:
        @functools.wraps(main)
        def run(*args: P.args, **kwargs: P.kwargs) -> int:
            from uadlib.core.files import OutputPathError, RunDirLocked

            try:
                return main(*args, **kwargs)
            except KeyboardInterrupt as e:
                hint = str(e) or interrupted  # a command may raise its own, naming its run folder
                print(f"{prog}: interrupted" + (f"; {hint}" if hint else ""), file=sys.stderr)
                return 130
            except (OutputPathError, RunDirLocked) as e:
                print(f"{prog}: error: {e}", file=sys.stderr)
                return 2
            except OSError as e:
                if e.errno not in _PATH_ERRNOS or e.filename is None:
                    raise
                print(f"{prog}: error: {e.filename}: {e.strerror}", file=sys.stderr)
                return 2

        return run

    return wrap


def add_backend_arguments(ap: argparse.ArgumentParser) -> None:
    """``--backend`` and ``--precision`` of an exported model (.onnx / .xml), as :class:`uadlib.runtime.Detector`
    takes them."""
    ap.add_argument(
        "--backend",
        choices=("auto", "onnxruntime", "openvino"),
        default="auto",
        help=".onnx/.xml: the engine (default auto: see docs/backends.md; openvino needs uadlib[openvino])",
    )
    ap.add_argument(
        "--precision",
        choices=("auto", "fp32", "bf16", "int8"),
        default="auto",
        help=".onnx/.xml: fp32, bf16 (OpenVINO) or int8 (the int8 export); bf16/int8 need the file's accuracy "
        "record (default auto: the fastest one vouched for)",
    )
