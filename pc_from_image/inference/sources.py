"""Moved to pc_from_image.preprocess.sources (below both inference and data, issue 14); this
module keeps the old import path working and re-exports the same objects."""

from pc_from_image.preprocess.sources import (  # noqa: F401
    ARRAY_LABEL,
    FLOAT_MASK_THRESHOLD,
    MASK_ARRAY_LABEL,
    PIL_LABEL,
    PhotoSource,
    is_path,
    mask_from_memory,
    open_photo,
)
