"""pc_from_image: one RGB photo + mask -> a full 3D point cloud, by depth intermediation.

This module stays import-light on purpose: ``pcfi --help`` and ``pcfi --version`` must not
import torch. Import the submodules (``pc_from_image.geometry``, ``.metrics``, ...) directly.
"""

__version__ = "0.1.0"
