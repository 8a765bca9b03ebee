"""What each training stage runs, trains and minimises (paper §4 "Training Details").

    stage       network                 trains        forward                                   loss terms
    depth       DepthIntermediationNet  depth_net     image, mask -> depth_rel, centre          depth L2 + centre
    completion  DepthIntermediationNet  completion    GT partial cloud (GT depth, GT centre)    Chamfer, key-point Chamfer,
                                                      -> complete cloud                         BPS delta + confidence
    joint       DepthIntermediationNet  everything    image, mask, K -> everything              all of the above + L_d + L_p
    pcn         ... completion_kind=pcn completion    as completion (PointNet, no grid)          Chamfer, key-point Chamfer
    psgn        PSGN                    everything    image, mask -> points                     Chamfer
    finetune    DepthIntermediationNet  everything    as joint, on unlabeled photos             L_d + L_p only (no ground truth;
                                                                                                training/finetune.py)

The grid targets (delta, confidence) are dropped whenever the completion is the PCN one: it has
no grid. Frozen parts get ``requires_grad = False`` so DistributedDataParallel only synchronises
what the stage trains.
"""

from __future__ import annotations

import dataclasses

import torch
from torch import nn

from pc_from_image.config import PRESET_LOSS_SETTINGS, ModelConfig, get_preset
from pc_from_image.geometry.projection import backproject_object
from pc_from_image.losses.grid_targets import confidence_loss, delta_loss
from pc_from_image.losses.joint import LossWeights, joint_loss
from pc_from_image.training.config import TrainConfig, apply_overrides

_GRID_TERMS = ("delta", "confidence")
# Fine-tuning's default terms (no ground truth). Measured on a viewpoint + appearance shift
# (docs/results.md section 6): the paper's L_d + L_p made the Chamfer distance much worse whatever
# adapted; L_p with its reverse, silhouette coverage, on the completion alone was the least
# harmful (CD slightly worse on held-out objects, IoU slightly better). L_d stays available
# (--weight partial_to_full=1).
FINETUNE_WEIGHTS = {"partial_to_full": 0.0, "projection": 1.0, "coverage": 1.0}
_GT_TERMS = ("depth", "depth_l1", "center", "chamfer", "keypoint_chamfer", "delta", "confidence")  # need ground truth


def model_kind(stage: str) -> str:
    """"psgn" for the PSGN baseline stage, "pipeline" for the others."""
    return "psgn" if stage == "psgn" else "pipeline"


def model_config_for(cfg: TrainConfig) -> ModelConfig:
    """Preset + overrides; the pcn stage switches the completion to the PCN baseline."""
    model_cfg = apply_overrides(get_preset(cfg.preset), cfg.overrides)
    if cfg.stage == "pcn":
        if "completion_kind" in cfg.overrides and cfg.overrides["completion_kind"] != "pcn":
            raise ValueError(f"stage pcn trains the PCN completion; drop completion_kind={cfg.overrides['completion_kind']!r}")
        model_cfg.completion_kind = "pcn"
    return model_cfg.validate()


def trained_components(stage: str) -> tuple[str, ...]:
    """Top-level sub-networks whose parameters the stage optimises ("" = all of them)."""
    return {"depth": ("depth_net",), "completion": ("completion",), "pcn": ("completion",)}.get(stage, ("",))


def stage_weights(stage: str, model_cfg: ModelConfig, overrides: dict[str, float], preset: str | None = None) -> LossWeights:
    """The stage's default LossWeights, minus grid terms for a PCN completion and the key-point
    Chamfer where the key points are the output (fold=false: it would repeat the Chamfer), plus the
    preset's PRESET_LOSS_SETTINGS, plus ``overrides``."""
    if stage == "depth":
        w = LossWeights.depth_stage()
    elif stage in ("completion", "pcn"):
        w = LossWeights.completion_stage()
    elif stage == "joint":
        w = LossWeights.joint()
    elif stage == "psgn":
        w = LossWeights().without_terms()
        w.chamfer = 1.0
    elif stage == "finetune":
        w = LossWeights().without_terms()
        for name, value in FINETUNE_WEIGHTS.items():
            setattr(w, name, value)
    else:
        raise ValueError(f"unknown stage {stage!r}")
    if model_kind(stage) == "pipeline" and model_cfg.completion_kind == "pcn":
        for name in _GRID_TERMS:
            setattr(w, name, 0.0)
    if model_kind(stage) == "pipeline" and model_cfg.completion_kind == "grid" and not model_cfg.completion.fold:
        w.keypoint_chamfer = 0.0
    w = dataclasses.replace(w, **{**PRESET_LOSS_SETTINGS.get(preset or "", {}), **overrides})
    if stage == "psgn" and any(getattr(w, n) for n in ("depth", "depth_l1", "center", "keypoint_chamfer", "delta", "confidence", "partial_to_full")):
        raise ValueError("stage psgn predicts points only: it supports the chamfer and projection loss weights")
    if model_cfg.completion_kind == "pcn" and any(getattr(w, n) for n in _GRID_TERMS):
        raise ValueError("the PCN completion has no grid: loss weights delta and confidence must be 0")
    if stage == "depth" and any(getattr(w, n) for n in ("chamfer", "keypoint_chamfer", "delta", "confidence", "partial_to_full", "projection")):
        raise ValueError("stage depth runs the depth network only: it supports the depth, depth_l1 and center loss weights")
    if stage == "finetune":
        if any(getattr(w, n) for n in _GT_TERMS):
            raise ValueError("stage finetune has no ground truth: it supports the partial_to_full, projection and coverage loss weights only")
        if not (w.partial_to_full or w.projection or w.coverage):
            raise ValueError("stage finetune: loss weights partial_to_full, projection and coverage are all 0; nothing to minimise")
    if stage in ("completion", "pcn") and any(getattr(w, n) for n in ("depth", "depth_l1", "center", "partial_to_full")):
        raise ValueError(f"stage {stage} has no predicted depth: loss weights depth, depth_l1, center and partial_to_full must be 0")
    return w


def stage_loss(
    outputs: dict[str, torch.Tensor], batch: dict[str, torch.Tensor], weights: LossWeights
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """losses.joint.joint_loss, except that the grid-head targets come from the batch when it has them.

    TrainingSamples computes ``grid_delta`` / ``grid_confidence`` per item with
    losses.grid_targets.grid_targets (the same function joint_loss calls), so DataLoader workers do
    that KD-tree work in parallel with the training step. Returns (total, {term: detached value}).
    """
    w = weights
    if "grid_delta" not in batch or not (w.delta or w.confidence):
        return joint_loss(outputs, batch, w)
    rest = dataclasses.replace(w, delta=0.0, confidence=0.0)
    total: torch.Tensor | float = 0.0
    parts: dict[str, torch.Tensor] = {}
    if rest.active_terms():
        total, parts = joint_loss(outputs, batch, rest)
    if w.delta:
        d = delta_loss(outputs["delta"], batch["grid_delta"], w.delta_far_weight)
        total = total + w.delta * d
        parts["delta"] = d.detach()
    if w.confidence:
        c = confidence_loss(outputs["confidence"], batch["grid_confidence"], w.confidence_pos_weight)
        total = total + w.confidence * c
        parts["confidence"] = c.detach()
    return total, parts


def score_name(stage: str) -> str:
    """The validation number that picks best.pt (lower is better); finetune has no GT: its own loss."""
    return "total" if stage in ("depth", "finetune") else "chamfer"


def set_trainable(model: nn.Module, stage: str, components: tuple[str, ...] | None = None) -> list[nn.Parameter]:
    """requires_grad on exactly the stage's components (or ``components``, "" = all); returns their
    parameters (optimizer order)."""
    comps = trained_components(stage) if components is None else components
    params = []
    for name, p in model.named_parameters():
        on = any(c == "" or name.startswith(c + ".") for c in comps)
        p.requires_grad_(on)
        if on:
            params.append(p)
    if not params:
        raise ValueError(f"stage {stage} has nothing to train in {type(model).__name__}")
    return params


def set_mode(model: nn.Module, stage: str, training: bool, components: tuple[str, ...] | None = None) -> None:
    """Train mode on the trained components only (the stage's, or ``components``: module names,
    nested ones dotted, "" = all); the frozen rest, BatchNorm included, stays in eval mode."""
    model.eval()
    if not training:
        return
    comps = trained_components(stage) if components is None else components
    if "" in comps:
        model.train()
        return
    for name, module in model.named_modules():
        if name in comps:
            module.train()


class StageForward(nn.Module):
    """forward(batch) -> the outputs the stage's losses need; the module DDP wraps.

    batch: the collated TrainingSamples dict (see training/samples.py), on the model's device.
    """

    def __init__(self, model: nn.Module, stage: str) -> None:
        super().__init__()
        self.model = model
        self.stage = stage

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        m = self.model
        if self.stage == "psgn":
            return m(batch["image"], batch["mask"])
        if self.stage == "depth":
            from pc_from_image.models.depth import center_from_code

            depth, code = m.depth_net(batch["image"], batch["mask"])
            center = center_from_code(code, batch["K"].to(depth.dtype), m.config.depth.input_size)
            return {"depth_rel": depth, "center_code": code, "center": center}
        if self.stage == "completion" and "encoding" in batch:  # training.completion_cache
            return m.completion(batch["encoding"])
        if self.stage in ("completion", "pcn"):
            partial, valid = backproject_object(batch["gt_depth_rel"][:, 0], batch["mask"][:, 0], batch["K"], batch["gt_center"])
            return m.complete(partial, valid)
        return m(batch["image"], batch["mask"], batch["K"])
