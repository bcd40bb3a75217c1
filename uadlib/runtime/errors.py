"""The one exception type of the runtime: bad input named in a one-line message."""

from __future__ import annotations


class RuntimeInputError(ValueError):
    """A model file, an argument or an image the runtime cannot use; the message names which.

    It is a ``ValueError``, so callers that already catch those keep working. Messages are one
    line, fit for a command line's stderr.
    """
