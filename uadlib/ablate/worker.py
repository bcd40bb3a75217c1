"""A child of ``uad-ablate --jobs N``: run one arm of the results folder it is given, then exit.

``python -m uadlib.ablate.worker RESULTS ARM [--threads N] [--device D]``; the recipe and its way of
running come from ``RESULTS/ablate.json``. Exit status 0 when the arm is done, 1 when it failed or
another process holds it, 130 when it was interrupted. Profiling is left to the parent, which times
every arm with no training running beside it.

Ctrl-C (SIGINT, which a terminal sends the parent and its children alike) and SIGTERM mark the arm
``interrupted`` in its ``status.json`` and end the child quietly with exit status 130: the parent
says the one line the user sees.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence
from pathlib import Path


def _interrupt(signum: int, frame: object) -> None:
    """The first SIGINT or SIGTERM stops the arm as Ctrl-C does; later ones (the parent passes the
    user's on) are ignored, so that the arm's status is written whole."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        return 130
    except OSError as e:  # a full or read-only disk (run_arm raises it after recording the arm failed)
        print(f"{e.filename or ''}: {e.strerror or e}", flush=True)
        return 1


def _main(argv: Sequence[str] | None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uadlib.ablate.worker")
    ap.add_argument("results")
    ap.add_argument("arm")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--device", default=None)
    ns = ap.parse_args(argv)
    from uadlib.ablate.arm import run_arm
    from uadlib.ablate.runner import load_state

    recipe, settings = load_state(Path(ns.results))

    def say(arm: str, seed: int, done: int, total: int, seconds: float) -> None:
        print(f"{arm} seed {seed}: epoch {done}/{total} ({seconds:.1f} s)", flush=True)

    status = run_arm(
        recipe, ns.arm, Path(ns.results), settings, threads=ns.threads, device=ns.device, profile=False, on_epoch=say
    )
    print(f"{ns.arm}: {status['state']} {status.get('error', '')}".rstrip(), flush=True)
    return 0 if status["state"] == "done" else 1


if __name__ == "__main__":
    sys.exit(main())
