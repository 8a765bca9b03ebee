"""Basis point set encoding of partial clouds on the unit 3D grid (paper §3.2)."""

from pc_from_image.encoding.bps import (
    GRID_EXTENT,
    bps_encode,
    bps_nearest_indices,
    grid_coordinates,
    grid_points,
    grid_to_volume,
    volume_to_grid,
)

__all__ = [
    "GRID_EXTENT",
    "bps_encode",
    "bps_nearest_indices",
    "grid_coordinates",
    "grid_points",
    "grid_to_volume",
    "volume_to_grid",
]
