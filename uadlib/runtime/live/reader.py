"""A live source read by a background thread that keeps only the newest frames (latency, not backlog).

The thread grabs frames as fast as the source delivers them and stamps each at grab time
(``time.time()`` and ``time.monotonic()``) with a sequence number; a consumer that is slower than
the source gets the newest frame and the frames in between are dropped (counted, and visible as
gaps in ``seq``). A stream that stops delivering is reopened with exponential backoff, bounded in
attempts and total time; every drop, reconnect and give-up is said in one line.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from uadlib.runtime.errors import RuntimeInputError
from uadlib.runtime.live.spec import LiveSpec, open_capture, parse_live_source
from uadlib.runtime.sources import Frame

LOGGER = logging.getLogger("uadlib")


@dataclass
class LiveFrame(Frame):
    """A :class:`~uadlib.runtime.sources.Frame` of a live source: ``path`` is the source's name (no suffix),
    ``index`` equals ``seq``.

    Attributes:
        seq: the frame's number since the source opened (1, 2, ...; continues across reconnects), so a
            consumer counts what it missed from the gaps.
        capture_time: ``time.time()`` when the frame was grabbed.
        capture_monotonic: ``time.monotonic()`` at the same moment (for ages and pairing).
    """

    seq: int = 0
    capture_time: float = math.nan
    capture_monotonic: float = math.nan

    @property
    def age_s(self) -> float:
        """Seconds since the frame was grabbed."""
        return time.monotonic() - self.capture_monotonic


@dataclass(frozen=True)
class ReconnectPolicy:
    """How a lost (or not yet reachable) source is reopened.

    Attributes:
        initial_delay_s: the wait before the second attempt; each further wait is ``factor`` times the
            previous, at most ``max_delay_s``.
        max_attempts: attempts per outage before giving up (None: no bound).
        max_total_s: seconds per outage before giving up (None: no bound).
    """

    initial_delay_s: float = 0.25
    factor: float = 2.0
    max_delay_s: float = 5.0
    max_attempts: int | None = 10
    max_total_s: float | None = 60.0

    def __post_init__(self) -> None:
        if not (self.initial_delay_s >= 0 and self.max_delay_s >= self.initial_delay_s and self.factor >= 1):
            raise ValueError(
                "ReconnectPolicy needs 0 <= initial_delay_s <= max_delay_s and factor >= 1, "
                f"got {self.initial_delay_s}, {self.max_delay_s}, {self.factor}"
            )
        if self.max_attempts is not None and self.max_attempts < 1:
            raise ValueError(f"ReconnectPolicy.max_attempts must be >= 1 or None, got {self.max_attempts}")
        if self.max_total_s is not None and not self.max_total_s > 0:
            raise ValueError(f"ReconnectPolicy.max_total_s must be > 0 or None, got {self.max_total_s}")

    def delay(self, attempt: int) -> float:
        """The wait after failed attempt number ``attempt`` (1-based)."""
        return min(self.initial_delay_s * self.factor ** (attempt - 1), self.max_delay_s)

    def exhausted(self, attempts: int, elapsed_s: float) -> bool:
        over_count = self.max_attempts is not None and attempts >= self.max_attempts
        return over_count or (self.max_total_s is not None and elapsed_s >= self.max_total_s)


class LiveSource:
    """Frames of a camera, stream URL or GStreamer pipeline, read by a background thread.

    Iterating yields :class:`LiveFrame` objects, each newer than the last, until :meth:`close` is
    called or the source is given up (``gave_up`` then says why); iterating blocks while no new
    frame is there. ``keep`` frames are buffered (1: only the newest; :class:`PairedLiveSources`
    keeps a few to pair by time). Use it as a context manager, or call :meth:`close`.

    Args:
        source: what :func:`~uadlib.runtime.live.spec.parse_live_source` accepts.
        reconnect: the backoff for the first open and after a drop.
        open_timeout_s, read_timeout_s: OpenCV's FFmpeg timeouts for streams; a read that waits longer
            counts as a drop.
        on_event: gets each one-line message (drop, reconnect, give-up); default: a warning on the
            ``uadlib`` logger.
        keep: how many of the newest frames are held for the consumer.
        start: start the reader thread now (else call :meth:`start`).
    """

    def __init__(
        self,
        source: str | int | Path,
        reconnect: ReconnectPolicy | None = None,
        open_timeout_s: float = 5.0,
        read_timeout_s: float = 5.0,
        on_event: Callable[[str], None] | None = None,
        keep: int = 1,
        start: bool = True,
    ):
        if keep < 1:
            raise ValueError(f"LiveSource.keep must be >= 1, got {keep}")
        self.spec: LiveSpec = parse_live_source(source)
        self.reconnect = reconnect or ReconnectPolicy()
        self.open_timeout_s, self.read_timeout_s = float(open_timeout_s), float(read_timeout_s)
        self._say = on_event if on_event is not None else LOGGER.warning
        self._frames: deque[LiveFrame] = deque(maxlen=keep)
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._listeners: list[threading.Event] = []
        self._thread: threading.Thread | None = None
        self.fps: float | None = None
        self.grabbed = 0  # frames read from the source
        self.delivered = 0  # frames handed to the consumer
        self.dropped = 0  # frames replaced by newer ones before the consumer took them
        self.reconnects = 0
        self.gave_up = ""  # the reason, once the source is given up
        if start:
            self.start()

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> LiveSource:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=f"live:{self.name}", daemon=True)
            self._thread.start()
        return self

    # --- the reader thread ---

    def _open(self, outage_start: float, attempts: int) -> tuple[cv2.VideoCapture | None, int]:
        """Open the source, retrying with backoff; (capture, attempts) or (None, attempts) when stopped or
        given up."""
        while not self._stop.is_set():
            attempts += 1
            cap = open_capture(self.spec, self.open_timeout_s, self.read_timeout_s)
            if cap.isOpened():
                return cap, attempts
            cap.release()
            elapsed = time.monotonic() - outage_start
            if self.reconnect.exhausted(attempts, elapsed):
                self._give_up(f"{self.spec.shown}: gave up after {attempts} attempts over {elapsed:.1f} s")
                return None, attempts
            delay = self.reconnect.delay(attempts)
            LOGGER.debug("%s: cannot open (attempt %d), retrying in %.2f s", self.spec.shown, attempts, delay)
            self._stop.wait(delay)
        return None, attempts

    def _give_up(self, reason: str) -> None:
        self.gave_up = reason
        self._say(reason)

    def _push(self, image: np.ndarray, wall: float, mono: float) -> None:
        with self._cond:
            self.grabbed += 1
            if len(self._frames) == self._frames.maxlen:
                self.dropped += 1
            n = self.grabbed
            frame = LiveFrame(Path(self.name), image, n, self.fps, seq=n, capture_time=wall, capture_monotonic=mono)
            self._frames.append(frame)
            self._cond.notify_all()
        for event in self._listeners:
            event.set()

    def _read_until_dropped(self, cap: cv2.VideoCapture) -> bool:
        """Grab frames until the source stops delivering (True) or the source is closed (False)."""
        while not self._stop.is_set():
            if not cap.grab():
                return True
            wall, mono = time.time(), time.monotonic()  # the grab is the capture moment
            ok, image = cap.retrieve()
            if not ok or image is None:
                return True
            self._push(image, wall, mono)
        return False

    def _run(self) -> None:
        try:
            self._read_with_reconnects()
        except Exception as e:  # an OpenCV error must end the source with a reason, not kill the thread silently
            first = (str(e).strip().splitlines() or [type(e).__name__])[0]
            self._give_up(f"{self.spec.shown}: reading stopped: {first}")
        finally:
            with self._cond:
                self._cond.notify_all()
            for event in self._listeners:
                event.set()

    def _read_with_reconnects(self) -> None:
        attempts, outage_start, was_open = 0, time.monotonic(), False
        while not self._stop.is_set():
            cap, attempts = self._open(outage_start, attempts)
            if cap is None:
                return
            if was_open:
                self.reconnects += 1
                self._say(f"{self.spec.shown}: reconnected after {attempts} attempt(s)")
            fps = cap.get(cv2.CAP_PROP_FPS)
            self.fps = fps if fps and math.isfinite(fps) and 0 < fps < 1000 else self.fps
            was_open, attempts = True, 0
            try:
                dropped = self._read_until_dropped(cap)
            finally:
                cap.release()
            if dropped and not self._stop.is_set():
                self._say(f"{self.spec.shown}: stream dropped, reconnecting")
                outage_start = time.monotonic()

    # --- the consumer side ---

    @property
    def ended(self) -> bool:
        """Closed, given up or the thread gone: no new frame will come."""
        return self._stop.is_set() or bool(self.gave_up) or (self._thread is not None and not self._thread.is_alive())

    def read(self, timeout: float | None = None) -> LiveFrame | None:
        """The newest frame not yet taken (waiting up to ``timeout`` s for one; None: no bound); None when the
        wait ran out or the source ended (after :meth:`close`, always None). Older buffered frames are dropped."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._cond:
            while not self._frames or self._stop.is_set():
                if self.ended:
                    return None
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return None
                self._cond.wait(0.25 if left is None else min(left, 0.25))  # short waits: Ctrl-C and close get in
            frame = self._frames.pop()
            self.dropped += len(self._frames)
            self._frames.clear()
            self.delivered += 1
            return frame

    def drain(self) -> list[LiveFrame]:
        """Every buffered frame, oldest first, without waiting (for pairing)."""
        with self._cond:
            frames = list(self._frames)
            self._frames.clear()
            self.delivered += len(frames)
            return frames

    def add_listener(self, event: threading.Event) -> None:
        """``event`` is set on every new frame and when the thread ends."""
        self._listeners.append(event)

    def wait_first(self, timeout: float) -> LiveFrame:
        """Wait for the first frame and put it back; raises :class:`RuntimeInputError` (one line) when none comes
        within ``timeout`` s, so that a command fails on a dead source before it loads a model."""
        with self._cond:
            deadline = time.monotonic() + timeout
            while not self._frames and not self.ended and time.monotonic() < deadline:
                self._cond.wait(min(0.25, max(deadline - time.monotonic(), 0.0)))
            if self._frames:
                return self._frames[-1]
        why = self.gave_up or f"no frame within {timeout:g} s"
        raise RuntimeInputError(f"{self.spec.shown}: cannot read this live source ({why})")

    def __iter__(self) -> Iterator[LiveFrame]:
        while True:
            frame = self.read()
            if frame is None:
                return
            yield frame

    def close(self, timeout: float | None = None) -> None:
        """Stop the reader thread and wait for it (up to ``timeout`` s; default: the read timeout plus 1 s)."""
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(self.read_timeout_s + 1.0 if timeout is None else timeout)

    def stats(self) -> dict[str, Any]:
        """Counts for a run summary: frames grabbed, delivered, dropped, reconnects, and the give-up reason."""
        return {
            "source": self.spec.shown,
            "grabbed": self.grabbed,
            "delivered": self.delivered,
            "dropped": self.dropped,
            "reconnects": self.reconnects,
            "gave_up": self.gave_up or None,
        }

    def __enter__(self) -> LiveSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
