"""What a live source string names: a camera, a stream URL or a GStreamer pipeline, and how OpenCV opens it."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import cv2

from uadlib.runtime.errors import RuntimeInputError

# URL schemes handed to OpenCV's FFmpeg backend; a path never starts with one of these
STREAM_SCHEMES = ("rtsp", "rtsps", "rtmp", "rtp", "srt", "http", "https", "udp", "tcp")
_SCHEME = re.compile(r"^([a-zA-Z][a-zA-Z0-9+.-]*)://")


@dataclass(frozen=True)
class LiveSpec:
    """A parsed live source.

    Attributes:
        kind: ``"camera"`` (an index or a ``/dev/video*`` device), ``"stream"`` (a URL) or ``"gstreamer"``.
        target: what ``cv2.VideoCapture`` opens: the camera index (int), the device path or URL, or the
            pipeline string.
        name: a file-name-safe label of the source for outputs (``camera0``, ``rtsp_host_cam`` ...).
        text: the source as given.
        shown: the source for messages: ``text`` with any ``user:password@`` of a URL masked.
    """

    kind: str
    target: int | str
    name: str
    text: str
    shown: str = ""


def _is_pipeline(text: str) -> bool:
    # gst-launch syntax: elements joined by " ! ", ending in appsink for OpenCV
    return " ! " in text or ("!" in text and text.rstrip().endswith("appsink"))


def _is_camera_index(text: str) -> bool:
    return text.strip().isdigit() and not Path(text).exists()


def is_live_source(source: str | int | Path) -> bool:
    """True when ``source`` names a live source rather than a file, folder or glob pattern.

    Live: an int or a string of digits (a camera index, unless a file or folder of that name
    exists), a ``/dev/video*`` device, a URL of a scheme in :data:`STREAM_SCHEMES` and a GStreamer
    pipeline (elements joined by ``" ! "``).
    """
    if isinstance(source, bool):
        return False
    if isinstance(source, int):
        return source >= 0
    text = str(source)
    if _is_camera_index(text) or text.startswith("/dev/video"):
        return True
    match = _SCHEME.match(text)
    if match:
        return match.group(1).lower() in STREAM_SCHEMES
    return _is_pipeline(text)


def has_gstreamer() -> bool:
    """Whether this OpenCV build reads GStreamer pipelines (``cv2.getBuildInformation()`` says so)."""
    for line in cv2.getBuildInformation().splitlines():
        if line.strip().startswith("GStreamer:"):
            return line.split(":", 1)[1].strip().upper().startswith("YES")
    return False


def _safe_name(text: str) -> str:
    name = re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_")
    return name[:60] or "stream"


def _stream_name(url: str) -> str:
    scheme, rest = url.split("://", 1)
    rest = rest.split("@", 1)[-1]  # never put credentials (user:password@) into file names
    rest = rest.split("?", 1)[0]
    return _safe_name(f"{scheme}_{rest}")


def _masked(url: str) -> str:
    scheme, rest = url.split("://", 1)
    head, sep, tail = rest.partition("@")
    if sep and "/" not in head:
        return f"{scheme}://***@{tail}"
    return url


def parse_live_source(source: str | int | Path) -> LiveSpec:
    """The :class:`LiveSpec` of ``source``; raises :class:`RuntimeInputError` (one line) when it names none,
    or names a GStreamer pipeline and this OpenCV build lacks GStreamer."""
    if not is_live_source(source):
        raise RuntimeInputError(
            f"{source}: not a live source (expected a camera index, /dev/video*, "
            f"a {'/'.join(STREAM_SCHEMES)} URL or a GStreamer pipeline)"
        )
    text = str(source)
    if isinstance(source, int) or _is_camera_index(text):
        index = int(text)
        return LiveSpec("camera", index, f"camera{index}", text, text)
    if text.startswith("/dev/video"):
        return LiveSpec("camera", text, _safe_name(Path(text).name), text, text)
    if _SCHEME.match(text):
        return LiveSpec("stream", text, _stream_name(text), text, _masked(text))
    if not has_gstreamer():
        raise RuntimeInputError(
            f"{text!r}: a GStreamer pipeline, but this OpenCV build has no GStreamer support "
            "(cv2.getBuildInformation() reports GStreamer: NO)"
        )
    return LiveSpec("gstreamer", text, "gstreamer", text, text)


def open_capture(spec: LiveSpec, open_timeout_s: float, read_timeout_s: float) -> cv2.VideoCapture:
    """A ``cv2.VideoCapture`` on ``spec`` (check ``isOpened()``); streams get OpenCV's open and read timeouts,
    so that a dead server ends a read within ``read_timeout_s`` instead of FFmpeg's default."""
    if spec.kind == "stream":
        params = [
            cv2.CAP_PROP_OPEN_TIMEOUT_MSEC,
            int(open_timeout_s * 1000),
            cv2.CAP_PROP_READ_TIMEOUT_MSEC,
            int(read_timeout_s * 1000),
        ]
        return cv2.VideoCapture(spec.target, cv2.CAP_FFMPEG, params)
    if spec.kind == "gstreamer":
        return cv2.VideoCapture(spec.target, cv2.CAP_GSTREAMER)
    return cv2.VideoCapture(spec.target)
