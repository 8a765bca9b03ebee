"""`--mask auto`: a best-effort object mask by OpenCV's GrabCut from a centred rectangle.

GrabCut (Rother et al. 2004, OpenCV's ``cv2.grabCut``) models the colours inside and outside
a rectangle with Gaussian mixtures and cuts the graph between them. Started from a centred
rectangle it finds a single object that stands out from a plain background near the image
border; it fails on cluttered scenes, objects touching the border and objects coloured like
their background. Use a real mask (``--mask FILE``, ``--masks DIR``, an alpha channel) for
anything that matters.
"""

from __future__ import annotations

import numpy as np

DEFAULT_RECT_MARGIN = 0.05  # the rectangle leaves this fraction of the width / height free on each side
DEFAULT_ITERATIONS = 5
DEFAULT_MAX_SIDE = 512  # GrabCut runs on a copy whose longer side is at most this many pixels


def grabcut_mask(
    rgb: np.ndarray,
    rect_margin: float = DEFAULT_RECT_MARGIN,
    iterations: int = DEFAULT_ITERATIONS,
    max_side: int = DEFAULT_MAX_SIDE,
    seed: int = 0,
) -> np.ndarray:
    """rgb (H, W, 3) uint8 -> (H, W) bool: the largest connected foreground region GrabCut finds.

    The image is shrunk (INTER_AREA) so its longer side is at most max_side, segmented from the
    rectangle [m W, (1 - m) W) x [m H, (1 - m) H) with m = rect_margin, and the result is resized
    back with exact nearest neighbour. OpenCV's GMM initialisation draws from cv2's RNG, seeded
    here so the mask is reproducible. May return an all-False mask (nothing found).
    """
    import cv2

    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    if not 0 <= rect_margin < 0.5:
        raise ValueError(f"rect_margin must be in [0, 0.5), got {rect_margin}")
    if iterations < 1 or max_side < 16:
        raise ValueError(f"iterations must be >= 1 and max_side >= 16, got {iterations}, {max_side}")
    h, w = rgb.shape[:2]
    f = min(1.0, max_side / max(h, w))
    sw, sh = max(2, int(round(w * f))), max(2, int(round(h * f)))
    small = cv2.resize(rgb, (sw, sh), interpolation=cv2.INTER_AREA) if (sw, sh) != (w, h) else rgb
    x0, y0 = int(round(rect_margin * sw)), int(round(rect_margin * sh))
    rect = (x0, y0, max(1, sw - 2 * x0), max(1, sh - 2 * y0))
    labels = np.zeros((sh, sw), dtype=np.uint8)
    bgd = np.zeros((1, 65), dtype=np.float64)
    fgd = np.zeros((1, 65), dtype=np.float64)
    cv2.setRNGSeed(int(seed))
    cv2.grabCut(np.ascontiguousarray(small[..., ::-1]), labels, rect, bgd, fgd, int(iterations), cv2.GC_INIT_WITH_RECT)
    fg = ((labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)).astype(np.uint8)
    count, comp, stats, _ = cv2.connectedComponentsWithStats(fg, connectivity=8)
    if count > 1:
        largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        fg = (comp == largest).astype(np.uint8)
    if (sw, sh) != (w, h):
        fg = cv2.resize(fg, (w, h), interpolation=cv2.INTER_NEAREST_EXACT)
    return fg.astype(bool)
