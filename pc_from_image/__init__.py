"""pc_from_image: one RGB photo + mask -> a full 3D point cloud, by depth intermediation.

    import pc_from_image as pcfi
    model = pcfi.load()                                        # shipped weights, device "auto"
    result = model.reconstruct("photo.jpg", mask="mask.png")   # path, PIL image or uint8 array
    result.save("cloud.ply")                                   # coloured; .ply .obj .npz .glb

This module stays import-light on purpose: ``import pc_from_image``, ``pcfi --help`` and
``pcfi --version`` do not import torch. ``load`` and the classes below are looked up on first
use (module ``__getattr__``); the submodules (``pc_from_image.geometry``, ``.metrics``, ...)
can be imported directly.
"""

from __future__ import annotations

__version__ = "0.1.0"

# name -> module that defines it; imported on first attribute access
_LAZY = {
    "load": "pc_from_image.inference.api",
    "Reconstructor": "pc_from_image.inference.reconstructor",
    "Result": "pc_from_image.inference.result",
    "FocalOptions": "pc_from_image.preprocess.prepare",
    "ColorRule": "pc_from_image.inference.colors",
}
__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module 'pc_from_image' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
