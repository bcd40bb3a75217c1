"""The ``uadlib`` logger: where the library's messages go and how much of them.

Every library message (a training run's epoch lines, a dataset scan's summary, ...) is a record on
``logging.getLogger("uadlib")`` or a child of it (``uadlib.engine.trainer`` ...). A console handler on
that logger writes the bare message (``%(message)s``) to the ``sys.stdout`` of the moment of each
record, and warnings and errors to ``sys.stderr``, so that redirections and captured streams see them.
It steps aside as soon as another handler is attached to the ``uadlib`` logger: a handler of yours
replaces the console output (a ``logging.NullHandler`` leaves the records to the root logger's
handlers alone). The records propagate to the root logger as usual.

Verbosity: ``quiet`` (warnings only), ``normal`` (INFO, the default) or ``verbose`` (DEBUG details);
the environment variable ``UADLIB_VERBOSITY`` sets the default when this module is first imported,
:func:`set_verbosity` and the commands' ``--quiet`` / ``--verbose`` change it.
"""

from __future__ import annotations

import logging
import os
import sys

LOGGER = logging.getLogger("uadlib")

VERBOSITY: dict[str, int] = {"quiet": logging.WARNING, "normal": logging.INFO, "verbose": logging.DEBUG}
ENV_VAR = "UADLIB_VERBOSITY"


class ConsoleHandler(logging.Handler):
    """Writes each record's message to the current ``sys.stdout`` (below WARNING) or ``sys.stderr``.

    The stream is looked up at every record, not stored: a handler holding the ``sys.stdout`` of import
    time would write past pytest's capture and past a caller's ``contextlib.redirect_stdout``.
    """

    def __init__(self) -> None:
        super().__init__(logging.NOTSET)
        self.setFormatter(logging.Formatter("%(message)s"))

    def emit(self, record: logging.LogRecord) -> None:
        if any(h is not self for h in LOGGER.handlers):  # the user routes the records: stay silent
            return
        stream = sys.stderr if record.levelno >= logging.WARNING else sys.stdout
        try:
            stream.write(self.format(record) + "\n")
            stream.flush()  # progress lines must show up while a long run goes on (pipes, log files)
        except Exception:
            self.handleError(record)


def get_logger(name: str) -> logging.Logger:
    """The logger ``uadlib.NAME`` (``name`` may already start with ``uadlib``)."""
    return logging.getLogger(name if name == "uadlib" or name.startswith("uadlib.") else f"uadlib.{name}")


def verbosity_level(name: str) -> int:
    """The logging level of a verbosity name (``quiet``, ``normal``, ``verbose``); ValueError for another."""
    try:
        return VERBOSITY[name.strip().lower()]
    except KeyError:
        raise ValueError(f"verbosity: expected one of {', '.join(VERBOSITY)}, got {name!r}") from None


def set_verbosity(level: str | int) -> int:
    """Set the ``uadlib`` logger's level from a verbosity name or a logging level; returns the previous level."""
    previous = LOGGER.level
    LOGGER.setLevel(verbosity_level(level) if isinstance(level, str) else int(level))
    return previous


def _install() -> None:
    """The console handler (unless the user gave the logger a handler first) and the default level (unless
    the user set one)."""
    if not LOGGER.handlers:
        LOGGER.addHandler(ConsoleHandler())
    if LOGGER.level != logging.NOTSET:
        return
    env = os.environ.get(ENV_VAR, "")
    try:
        LOGGER.setLevel(verbosity_level(env) if env else logging.INFO)
    except ValueError:
        LOGGER.setLevel(logging.INFO)
        LOGGER.warning(f"{ENV_VAR}={env!r} ignored: expected one of {', '.join(VERBOSITY)}")


_install()
