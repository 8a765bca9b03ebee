"""Moved to pc_from_image.preprocess.prepare (below both inference and data, issue 14); this
module keeps the old import path working and re-exports the same objects."""

from pc_from_image.preprocess.prepare import (  # noqa: F401
    AUTO,
    AUTO_MASK_SIDE,
    BORDER,
    MASK_SOURCES,
    SMALL,
    FocalOptions,
    Note,
    Prepared,
    Preprocessing,
    auto_mask,
    prepare,
    touches_border,
    working_scale,
)
