"""matplotlib, when it is installed: the one place the training side imports it.

matplotlib is an optional dependency (extra ``[plots]``) while ``plots: true`` is the trainer's and
``uad-val``'s default, so a missing matplotlib must skip the figures, not end a run. Every plotting
function asks :func:`matplotlib_api` for the object API (``Figure`` and the Agg canvas: no pyplot
state, no GUI backend) and returns None, writing no file, when it gets None. The first miss logs one
warning line through the ``uadlib`` logger; later ones are silent for the rest of the process.
"""

from __future__ import annotations

import functools
import logging
from typing import Any, NamedTuple

logger = logging.getLogger(__name__)

MISSING_MESSAGE = "matplotlib is not installed: plots skipped (pip install 'uadlib[plots]')"


class Matplotlib(NamedTuple):
    """The two matplotlib classes the library draws with."""

    Figure: Any
    FigureCanvasAgg: Any


@functools.cache
def matplotlib_api() -> Matplotlib | None:
    """``(Figure, FigureCanvasAgg)``, or None after one warning when matplotlib cannot be imported.

    Cached: the import (slow) and the warning happen once per process; ``matplotlib_api.cache_clear()``
    makes the next call look again.
    """
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        logger.warning(MISSING_MESSAGE)
        return None
    return Matplotlib(Figure, FigureCanvasAgg)


def have_matplotlib() -> bool:
    """Whether plots can be drawn (warns once when they cannot, like :func:`matplotlib_api`)."""
    return matplotlib_api() is not None


def new_figure(figsize: tuple[float, float], **kwargs: Any) -> Any | None:
    """A ``Figure`` of ``figsize`` inches with an Agg canvas attached, or None without matplotlib."""
    mpl = matplotlib_api()
    if mpl is None:
        return None
    fig = mpl.Figure(figsize=figsize, **kwargs)
    mpl.FigureCanvasAgg(fig)
    return fig
