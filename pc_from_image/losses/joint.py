"""The weighted sum of all training losses; the stage is chosen by which weights are non-zero.

``batch`` keys (tensors, object frame, crop intrinsics):
    mask (B, 1, S, S)        silhouette (input mask)             L_p
    K (B, 4)                 crop intrinsics                     centre, L_p
    gt_depth_rel (B, 1, S, S) relative depth, object units       depth
    gt_center (B, 3)         (u_c, v_c, z_c)                     centre; L_p when outputs have no centre
    gt_points (B, M, 3)      complete ground-truth cloud         chamfer, keypoint_chamfer, grid targets
    silhouette_dt (B, S, S)  optional precomputed silhouette_distance(mask)
Only the keys of losses with non-zero weight are needed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

import torch

from pc_from_image.losses.chamfer import chamfer_loss
from pc_from_image.losses.depth import center_loss, depth_grad_loss, depth_l1_loss, depth_loss
from pc_from_image.losses.grid_targets import confidence_loss, delta_loss, grid_targets
from pc_from_image.losses.refinement import coverage_loss, partial_to_full_loss, projection_loss


@dataclass
class LossWeights:
    """Weight of every loss term; 0 switches a term off (and skips computing it)."""

    depth: float = 1.0  # masked L2 on relative depth (stage 1, joint)
    depth_l1: float = 0.0  # masked L1 on relative depth (the reported MAE); an alternative to the L2 term
    depth_grad: float = 0.0  # multi-scale gradient matching on relative depth: slope errors (losses.depth.depth_grad_loss)
    center: float = 1.0  # centre placement (stage 1, joint)
    chamfer: float = 1.0  # Chamfer of the final N points to the GT cloud
    keypoint_chamfer: float = 1.0  # Chamfer of the m key points to the GT cloud (PCN-style coarse loss)
    delta: float = 1.0  # grid delta head vs the GT cloud's BPS encoding
    confidence: float = 1.0  # grid confidence head, BCE against the confidence target
    partial_to_full: float = 1.0  # L_d, eq. 2 (joint stage)
    projection: float = 1.0  # L_p, eq. 3 (joint stage)
    coverage: float = 0.0  # silhouette coverage, L_p's reverse (ours, not the paper's): every mask pixel near a projected point
    confidence_sigma: float | None = None  # width of the gaussian confidence target, object units; None = 2 / k
    confidence_target: str = "gaussian"  # gaussian (soft, distance) | surface (the cell holds GT surface); losses.grid_targets
    confidence_pos_weight: float = 1.0  # BCE weight of the positive class of the confidence target
    delta_far_weight: float = 1.0  # delta-loss weight of cells more than 2 cells from the GT surface (1 = uniform)

    # Fields that set how a term is computed rather than weigh one.
    SETTINGS = ("confidence_sigma", "confidence_target", "confidence_pos_weight", "delta_far_weight")

    @classmethod
    def term_names(cls) -> list[str]:
        """The loss terms (every field but the SETTINGS)."""
        return [f.name for f in fields(cls) if f.name not in cls.SETTINGS]

    def active_terms(self) -> list[str]:
        """The terms with a non-zero weight."""
        return [n for n in self.term_names() if getattr(self, n)]

    def without_terms(self) -> "LossWeights":
        """A copy with every term weight 0 and the settings kept."""
        return replace(self, **{n: 0.0 for n in self.term_names()})

    @classmethod
    def depth_stage(cls) -> "LossWeights":
        """Stage 1a: the depth network alone (paper: L2 on depth)."""
        return cls(chamfer=0, keypoint_chamfer=0, delta=0, confidence=0, partial_to_full=0, projection=0)

    @classmethod
    def completion_stage(cls) -> "LossWeights":
        """Stage 1b: completion on ground-truth partial clouds (paper: Chamfer to the GT cloud)."""
        return cls(depth=0, center=0, partial_to_full=0, projection=0)

    @classmethod
    def joint(cls) -> "LossWeights":
        """Stage 2: end to end, everything including the refinement terms L_d and L_p."""
        return cls()

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "LossWeights":
        """Inverse of to_dict; unknown names are a ValueError naming them."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown loss weights {unknown}; known: {sorted(names)}")
        return cls(**d)


# The per-pixel terms on relative depth: (predicted depth_rel, gt_depth_rel, mask) -> scalar.
_DEPTH_TERMS = {"depth": depth_loss, "depth_l1": depth_l1_loss, "depth_grad": depth_grad_loss}


def _need(d: dict, key: str, term: str, where: str) -> torch.Tensor:
    if key not in d:
        raise ValueError(f"loss term {term!r} has a non-zero weight but {where} has no {key!r}")
    return d[key]


def joint_loss(
    outputs: dict[str, torch.Tensor], batch: dict[str, torch.Tensor], weights: LossWeights
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """(total scalar, {term: detached unweighted value}) for the terms with non-zero weight."""
    parts: dict[str, torch.Tensor] = {}
    w = weights
    for name, term in _DEPTH_TERMS.items():
        if getattr(w, name):
            parts[name] = term(
                _need(outputs, "depth_rel", name, "outputs"),
                _need(batch, "gt_depth_rel", name, "batch"),
                _need(batch, "mask", name, "batch"),
            )
    if w.center:
        parts["center"] = center_loss(
            _need(outputs, "center", "center", "outputs"),
            _need(batch, "gt_center", "center", "batch"),
            _need(batch, "K", "center", "batch"),
        )
    if w.chamfer:
        parts["chamfer"] = chamfer_loss(_need(outputs, "points", "chamfer", "outputs"), _need(batch, "gt_points", "chamfer", "batch"))
    if w.keypoint_chamfer:
        parts["keypoint_chamfer"] = chamfer_loss(
            _need(outputs, "keypoints", "keypoint_chamfer", "outputs"), _need(batch, "gt_points", "keypoint_chamfer", "batch")
        )
    if w.delta or w.confidence:
        gt = _need(batch, "gt_points", "delta/confidence", "batch")
        k = round(_need(outputs, "coarse", "delta/confidence", "outputs").shape[1] ** (1 / 3))
        delta_t, conf_t = grid_targets(gt, k, w.confidence_sigma, w.confidence_target)
        if w.delta:
            parts["delta"] = delta_loss(_need(outputs, "delta", "delta", "outputs"), delta_t, w.delta_far_weight)
        if w.confidence:
            parts["confidence"] = confidence_loss(_need(outputs, "confidence", "confidence", "outputs"), conf_t, w.confidence_pos_weight)
    if w.partial_to_full:
        parts["partial_to_full"] = partial_to_full_loss(
            _need(outputs, "partial", "partial_to_full", "outputs"),
            _need(outputs, "partial_valid", "partial_to_full", "outputs"),
            _need(outputs, "points", "partial_to_full", "outputs"),
        )
    if w.projection or w.coverage:
        # The predicted centre places the cloud; stages without one (completion) use the GT centre.
        term = "projection" if w.projection else "coverage"
        center = outputs["center"] if "center" in outputs else _need(batch, "gt_center", term, "batch")
    if w.projection:
        parts["projection"] = projection_loss(
            _need(outputs, "points", "projection", "outputs"),
            center,
            _need(batch, "K", "projection", "batch"),
            _need(batch, "mask", "projection", "batch"),
            batch.get("silhouette_dt"),
        )
    if w.coverage:
        parts["coverage"] = coverage_loss(
            _need(outputs, "points", "coverage", "outputs"), center, _need(batch, "K", "coverage", "batch"), _need(batch, "mask", "coverage", "batch")
        )
    if not parts:
        raise ValueError("all loss weights are zero")
    total = sum(getattr(w, name) * value for name, value in parts.items())
    return total, {name: value.detach() for name, value in parts.items()}
