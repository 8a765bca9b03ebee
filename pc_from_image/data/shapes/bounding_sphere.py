"""Normalisation of a mesh to its unit bounding sphere (the exact minimum ball, geometry.bounding_sphere)."""

from __future__ import annotations

import numpy as np

from pc_from_image.geometry.bounding_sphere import minimum_ball


def normalise_vertices(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Move the minimum-ball centre to the origin and scale its radius to 1.

    vertices: (V, 3) -> (normalised (V, 3), centre (3,), radius). After the division by the exact
    largest vertex norm the farthest vertex lies at norm 1 to float precision.
    """
    centre, _ = minimum_ball(vertices)
    shifted = np.asarray(vertices, dtype=np.float64) - centre
    radius = float(np.linalg.norm(shifted, axis=1).max())
    if radius <= 0:
        raise ValueError("all vertices coincide; cannot normalise")
    return shifted / radius, centre, radius
