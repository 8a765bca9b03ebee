"""Training losses: depth/centre (stage 1), Chamfer and grid targets (completion), L_d / L_p (joint).

Import the submodules directly (``from pc_from_image.losses.joint import joint_loss, LossWeights``).
"""
