"""Resizing and letterboxing; the code lives in :mod:`uadlib.core.letterbox`, shared with the runtime."""

from uadlib.core.letterbox import PAD_VALUE, letterbox, rect_shapes, resize_long_side

__all__ = ["PAD_VALUE", "letterbox", "rect_shapes", "resize_long_side"]
