"""Training: stages, loop, checkpoints, torchrun (docs/training.md).

Import the submodules directly (``from pc_from_image.training.loop import train``); this package
imports nothing heavy.
"""
