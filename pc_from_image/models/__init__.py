"""Networks: the depth-intermediation pipeline (``pipeline``), its parts and the baselines.

Import the submodules directly (``from pc_from_image.models.pipeline import DepthIntermediationNet``).
"""
