"""Live input for the deployment commands: cameras, stream URLs and GStreamer pipelines, read by a thread.

:class:`LiveSource` yields :class:`LiveFrame` objects (a :class:`uadlib.runtime.sources.Frame` with
capture times and a sequence number), keeping only the newest frames; a dropped stream reconnects
with backoff. For stereo, :func:`open_live_stereo` reads a side-by-side stream or pairs two sources
by capture time. :func:`is_live_source` tells a live source from a file or folder; :func:`predict_live`
is ``uad-predict``'s run on a live source. See docs/live.md.
"""

from uadlib.runtime.live.predict import predict_live
from uadlib.runtime.live.reader import LiveFrame, LiveSource, ReconnectPolicy
from uadlib.runtime.live.spec import STREAM_SCHEMES, LiveSpec, has_gstreamer, is_live_source, parse_live_source
from uadlib.runtime.live.stereo import (
    LiveStereoPair,
    PairedLiveSources,
    SideBySideSource,
    open_live_stereo,
    split_side_by_side,
)

__all__ = [
    "STREAM_SCHEMES",
    "LiveFrame",
    "LiveSource",
    "LiveSpec",
    "LiveStereoPair",
    "PairedLiveSources",
    "ReconnectPolicy",
    "SideBySideSource",
    "has_gstreamer",
    "is_live_source",
    "open_live_stereo",
    "parse_live_source",
    "predict_live",
    "split_side_by_side",
]
