"""Moved to pc_from_image.preprocess.grabcut (below both inference and data, issue 14); this
module keeps the old import path working and re-exports the same objects."""

from pc_from_image.preprocess.grabcut import DEFAULT_ITERATIONS, DEFAULT_MAX_SIDE, DEFAULT_RECT_MARGIN, grabcut_mask  # noqa: F401
