import logging
import os
from pathlib import Path

import pytest


def pytest_collection_modifyitems(config, items):
    try:
        import torch

        has_cuda = torch.cuda.is_available()
    except ImportError:
        has_cuda = False
    skip_gpu = pytest.mark.skip(reason="needs CUDA")
    for item in items:
        if "gpu" in item.keywords and not has_cuda:
            item.add_marker(skip_gpu)


@pytest.fixture(autouse=True)
def uadlib_log_level():
    """A command's --quiet / --verbose sets the ``uadlib`` logger's level for the whole process: restored after
    every test, so that the next one sees the default."""
    logger = logging.getLogger("uadlib")
    level = logger.level
    yield
    logger.setLevel(level)


@pytest.fixture(autouse=True)
def one_thread():
    """torch on one intra-op thread for every test, restored after it. The tests' models and images are
    small: timed by hand on the 2-core development machine, one thread ran tests/models and tests/nn in
    64 s against 69 s with two when quiet, and on a busy machine two threads mostly wait for each other
    (a 64 px forward and backward of yolov8n: 7.6 s with two threads, 0.05 s with one). A test
    that needs more threads sets them itself."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


class _ClosedPipe:
    """A stdout whose reader has gone (``uad-predict ... | head`` after head exits)."""

    def write(self, text):
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self):
        pass


@pytest.fixture
def close_stdout(monkeypatch):
    """A call that replaces sys.stdout by one whose every write raises BrokenPipeError, made inside the
    test: pytest's output capture sets sys.stdout again between a fixture's setup and the test."""
    return lambda: monkeypatch.setattr("sys.stdout", _ClosedPipe())


def _reference_dir() -> Path | None:
    """Where the reference fixtures live: ``$UADLIB_REFERENCE_DIR``, else ``shared/reference`` beside the checkout."""
    explicit = os.environ.get("UADLIB_REFERENCE_DIR")
    root = Path(explicit) if explicit else Path(__file__).resolve().parents[2] / "shared" / "reference"
    return root if root.is_dir() else None


@pytest.fixture(scope="session")
def reference():
    """Load a reference fixture by file name.

    A missing fixture skips the test on a developer's machine, and fails it where
    ``UADLIB_REQUIRE_REFERENCE=1`` (``.ci/run`` sets it), so CI can never pass by skipping the parity tests.
    """
    import torch

    root = _reference_dir()
    required = os.environ.get("UADLIB_REQUIRE_REFERENCE") == "1"

    def load(name: str):
        if root is None or not (root / name).exists():
            where = root or "shared/reference beside the checkout"
            msg = f"reference fixture {name} not found in {where} (set UADLIB_REFERENCE_DIR)"
            if required:
                pytest.fail(msg + "; UADLIB_REQUIRE_REFERENCE=1 makes that a failure", pytrace=False)
            pytest.skip(msg)
        return torch.load(root / name, weights_only=True)

    return load
