"""Live stereo: one side-by-side stream (left | right in one frame) or two sources paired by capture time.

Both yield :class:`LiveStereoPair` objects: the fields of :class:`uadlib.avoid.sources.StereoPair`
(``name``, ``left``, ``right``, ``problem``, ``fps``) plus capture times, so ``uad-avoid`` takes them
where it takes the pairs of two files (the runtime does not import the avoidance package for that).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from uadlib.runtime.live.reader import LiveFrame, LiveSource


@dataclass
class LiveStereoPair:
    """A stereo frame of a live source; ``left``/``right`` are None when unusable (``problem`` says why).

    Attributes:
        seq: the pair's number (the side-by-side frame's ``seq``; for paired sources, counts pairs).
        capture_time, capture_monotonic: the older of the two frames' stamps (the pair is as old as that).
        skew_s: right minus left capture time (0 for a side-by-side frame).
    """

    name: str
    left: np.ndarray | None
    right: np.ndarray | None
    problem: str = ""
    fps: float | None = None
    seq: int = 0
    capture_time: float = math.nan
    capture_monotonic: float = math.nan
    skew_s: float = 0.0


def split_side_by_side(frame: LiveFrame) -> LiveStereoPair:
    """Left and right halves of a side-by-side frame (an odd last column is dropped)."""
    image = frame.image
    name = f"{frame.path.stem}_{frame.seq:06d}"
    if image is None or image.shape[1] < 2:
        return LiveStereoPair(name, None, None, "no side-by-side image", frame.fps, seq=frame.seq)
    half = image.shape[1] // 2
    return LiveStereoPair(
        name,
        image[:, :half],
        image[:, half : 2 * half],
        fps=frame.fps,
        seq=frame.seq,
        capture_time=frame.capture_time,
        capture_monotonic=frame.capture_monotonic,
    )


class SideBySideSource:
    """Stereo pairs from one live source whose frames hold the left image beside the right one."""

    def __init__(self, source: LiveSource):
        self.source = source

    def __iter__(self) -> Iterator[LiveStereoPair]:
        for frame in self.source:
            yield split_side_by_side(frame)

    def read(self, timeout: float | None = None) -> LiveStereoPair | None:
        frame = self.source.read(timeout)
        return None if frame is None else split_side_by_side(frame)

    def wait_first(self, timeout: float) -> None:
        """Raise :class:`~uadlib.runtime.RuntimeInputError` (one line) when no frame comes within ``timeout`` s."""
        self.source.wait_first(timeout)

    def stats(self) -> dict:
        return {"side_by_side": self.source.stats()}

    def close(self) -> None:
        self.source.close()

    def __enter__(self) -> SideBySideSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class PairedLiveSources:
    """Stereo pairs from two live sources, each left frame matched with the right frame nearest in time.

    The frames of both sources are merged in capture order (``capture_monotonic``): heads within
    ``tolerance_s`` of each other make a pair, else the older head can match nothing later and is
    dropped (counted in ``unpaired_left`` / ``unpaired_right``). When several pairs are ready at once
    only the newest is returned (the older ones count in ``stale_pairs``): latency, not backlog. At most
    ``backlog`` frames of one side wait for a partner (the oldest beyond are unpaired).
    Give each source ``keep`` > 1 (the default of :func:`open_live_stereo`) so that a frame can wait
    for its partner.
    """

    def __init__(self, left: LiveSource, right: LiveSource, tolerance_s: float = 0.02, backlog: int = 8):
        if not tolerance_s >= 0:
            raise ValueError(f"tolerance_s must be >= 0, got {tolerance_s}")
        self.left, self.right, self.tolerance_s = left, right, float(tolerance_s)
        self.backlog = max(int(backlog), 1)
        self._event = threading.Event()
        left.add_listener(self._event)
        right.add_listener(self._event)
        self._lefts: deque[LiveFrame] = deque()
        self._rights: deque[LiveFrame] = deque()
        self.pairs = 0
        self.unpaired_left = 0
        self.unpaired_right = 0
        self.stale_pairs = 0

    def _newest_pair(self) -> tuple[LiveFrame, LiveFrame] | None:
        self._lefts.extend(self.left.drain())
        self._rights.extend(self.right.drain())
        # a side that stopped delivering must not make the other pile up: keep as many as one source buffers
        for frames, side in ((self._lefts, "unpaired_left"), (self._rights, "unpaired_right")):
            while len(frames) > self.backlog:
                frames.popleft()
                setattr(self, side, getattr(self, side) + 1)
        found = None
        while self._lefts and self._rights:
            a, b = self._lefts[0], self._rights[0]
            gap = b.capture_monotonic - a.capture_monotonic
            if abs(gap) <= self.tolerance_s:
                self.stale_pairs += found is not None
                found = (self._lefts.popleft(), self._rights.popleft())
            elif gap > 0:  # the left head is older than every right frame still to come
                self._lefts.popleft()
                self.unpaired_left += 1
            else:
                self._rights.popleft()
                self.unpaired_right += 1
        return found

    def read(self, timeout: float | None = None) -> LiveStereoPair | None:
        """The newest pair not yet returned (waiting up to ``timeout`` s); None when the wait ran out or a
        source ended."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            self._event.clear()
            found = self._newest_pair()
            if found is not None:
                return self._pair(*found)
            if self.left.ended or self.right.ended:
                return None
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return None
            self._event.wait(0.25 if left is None else min(left, 0.25))

    def _pair(self, a: LiveFrame, b: LiveFrame) -> LiveStereoPair:
        self.pairs += 1
        first = a if a.capture_monotonic <= b.capture_monotonic else b
        problem = ""
        if a.image is not None and b.image is not None and a.image.shape[:2] != b.image.shape[:2]:
            (ha, wa), (hb, wb) = a.image.shape[:2], b.image.shape[:2]
            problem = f"{self.left.spec.shown} is {wa}x{ha} but {self.right.spec.shown} is {wb}x{hb}"
        return LiveStereoPair(
            f"{self.left.name}_{self.pairs:06d}",
            None if problem else a.image,
            None if problem else b.image,
            problem,
            a.fps,
            seq=self.pairs,
            capture_time=first.capture_time,
            capture_monotonic=first.capture_monotonic,
            skew_s=b.capture_monotonic - a.capture_monotonic,
        )

    def __iter__(self) -> Iterator[LiveStereoPair]:
        while True:
            pair = self.read()
            if pair is None:
                return
            yield pair

    def wait_first(self, timeout: float) -> None:
        """Raise :class:`~uadlib.runtime.RuntimeInputError` (one line) when either source gives no frame within
        ``timeout`` s (the frames stay buffered for pairing)."""
        deadline = time.monotonic() + timeout
        self.left.wait_first(timeout)
        self.right.wait_first(max(deadline - time.monotonic(), 0.0))

    def stats(self) -> dict:
        return {
            "pairs": self.pairs,
            "unpaired_left": self.unpaired_left,
            "unpaired_right": self.unpaired_right,
            "stale_pairs": self.stale_pairs,
            "left": self.left.stats(),
            "right": self.right.stats(),
        }

    def close(self) -> None:
        self.left.close()
        self.right.close()

    def __enter__(self) -> PairedLiveSources:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_live_stereo(
    left: str | int,
    right: str | int | None = None,
    tolerance_s: float = 0.02,
    keep: int = 8,
    **source_options,
) -> SideBySideSource | PairedLiveSources:
    """Live stereo pairs: ``right`` None reads ``left`` as one side-by-side stream; else the two sources are
    paired by capture time within ``tolerance_s``. ``source_options`` go to each :class:`LiveSource`."""
    if right is None:
        return SideBySideSource(LiveSource(left, **source_options))
    a = LiveSource(left, keep=keep, **source_options)
    try:
        b = LiveSource(right, keep=keep, **source_options)
    except Exception:
        a.close()
        raise
    return PairedLiveSources(a, b, tolerance_s, backlog=keep)
