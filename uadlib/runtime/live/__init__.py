"""Live input for the deployment commands: cameras, stream URLs and GStreamer pipelines, read by a thread.

:class:`LiveSource` yields :class:`LiveFrame` objects (a :class:`uadlib.runtime.sources.Frame` with
capture times and a sequence number), keeping only the newest frames; a dropped stream reconnects
with backoff. For stereo, :func:`open_live_stereo` reads a side-by-side stream or pairs two sources
by capture time. :func:`is_live_source` tells a live source from a file or folder; :func:`predict_live`
is ``uad-predict``'s run on a live source. See docs/live.md.
"""

from uadlib.runtime.live.predict import predict_live
from uadlib.runtime.live.reader import LiveFrame, LiveSource, ReconnectPolicy
from uadlib.runtime.live.spec import is_live_source
from uadlib.runtime.live.stereo import LiveStereoPair, open_live_stereo

__all__ = [
    "LiveFrame",
    "LiveSource",
    "LiveStereoPair",
    "ReconnectPolicy",
    "is_live_source",
    "open_live_stereo",
    "predict_live",
]
