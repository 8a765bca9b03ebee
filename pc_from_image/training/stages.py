"""What each training stage runs, trains and minimises (paper §4 "Training Details").

    stage       network                 trains        forward                                   loss terms
    depth       DepthIntermediationNet  depth_net     image, mask -> depth_rel, centre          depth L2 + centre
    center      DepthIntermediationNet  its centre    image, mask -> centre (encoder + head)    centre
                                        head
    completion  DepthIntermediationNet  completion    GT partial cloud (GT depth, GT centre)    Chamfer, key-point Chamfer,
                                                      -> complete cloud                         BPS delta + confidence
    joint       DepthIntermediationNet  everything    image, mask, K -> everything              all of the above + L_d + L_p
    pcn         ... completion_kind=pcn completion    as completion (PointNet, no grid)          Chamfer, key-point Chamfer
    psgn        PSGN                    everything    image, mask -> points                     Chamfer
    finetune    DepthIntermediationNet  everything    as joint, on unlabeled photos             L_d + L_p only (no ground truth;
                                                                                                training/finetune.py)

The rows of this table are data in training/stage_table.py STAGES (network, trained parts,
default weights, forward, score); this module turns a row into what a run uses. The grid targets
(delta, confidence) are dropped whenever the completion is the PCN one: it has no grid. Frozen
parts get ``requires_grad = False`` so DistributedDataParallel only synchronises what the stage
trains.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import torch
from torch import nn

from pc_from_image.config import PRESET_LOSS_SETTINGS, ModelConfig, get_preset
from pc_from_image.geometry.projection import backproject_object
from pc_from_image.losses.grid_targets import confidence_loss, delta_loss
from pc_from_image.losses.joint import LossWeights, joint_loss
from pc_from_image.training.config import TrainConfig, apply_overrides
from pc_from_image.training.stage_table import STAGES, get_stage

_GRID_TERMS = ("delta", "confidence")
# Fine-tuning's default terms (no ground truth; why these: the finetune row of stage_table.STAGES).
FINETUNE_WEIGHTS = STAGES["finetune"].loss_weights


def model_kind(stage: str) -> str:
    """The models.build.MODELS kind the stage trains ("psgn" for the PSGN baseline, else "pipeline")."""
    return get_stage(stage).model_kind


def model_config_for(cfg: TrainConfig) -> ModelConfig:
    """Preset + overrides; a stage with its own completion (pcn: the PCN baseline) switches to it."""
    model_cfg = apply_overrides(get_preset(cfg.preset), cfg.overrides)
    forced = get_stage(cfg.stage).completion_kind
    if forced is not None:
        if "completion_kind" in cfg.overrides and cfg.overrides["completion_kind"] != forced:
            raise ValueError(
                f"stage {cfg.stage} trains the {forced.upper()} completion; drop completion_kind={cfg.overrides['completion_kind']!r}"
            )
        model_cfg.completion_kind = forced
    return model_cfg.validate()


def trained_components(stage: str) -> tuple[str, ...]:
    """Top-level sub-networks whose parameters the stage optimises ("" = all of them). A stage this
    version does not know (a checkpoint's) counts as having trained everything."""
    return STAGES[stage].trains if stage in STAGES else ("",)


def default_weights(stage: str) -> LossWeights:
    """The stage's row weights: its terms as listed, every other term 0, the settings LossWeights'."""
    return dataclasses.replace(LossWeights().without_terms(), **get_stage(stage).loss_weights)


def stage_weights(stage: str, model_cfg: ModelConfig, overrides: dict[str, float], preset: str | None = None) -> LossWeights:
    """The stage's default LossWeights, minus grid terms for a PCN completion and the key-point
    Chamfer where the key points are the output (fold=false: it would repeat the Chamfer), plus the
    preset's PRESET_LOSS_SETTINGS, plus ``overrides``. ValueError when a term the stage cannot
    have is not 0 (the row's ``unsupported``) or when none of its ``needs_one_of`` is."""
    row = get_stage(stage)
    w = default_weights(stage)
    pipeline = row.model_kind == "pipeline"
    if pipeline and model_cfg.completion_kind == "pcn":
        for name in _GRID_TERMS:
            setattr(w, name, 0.0)
    if pipeline and model_cfg.completion_kind == "grid" and not model_cfg.completion.fold:
        w.keypoint_chamfer = 0.0
    w = dataclasses.replace(w, **{**PRESET_LOSS_SETTINGS.get(preset or "", {}), **overrides})
    # Only a pipeline network has a completion; the PSGN row forbids the grid terms itself.
    if pipeline and model_cfg.completion_kind == "pcn" and any(getattr(w, n) for n in _GRID_TERMS):
        raise ValueError("the PCN completion has no grid: loss weights delta and confidence must be 0")
    if any(getattr(w, n) for n in row.unsupported):
        raise ValueError(row.unsupported_reason)
    if row.needs_one_of and not any(getattr(w, n) for n in row.needs_one_of):
        names = ", ".join(row.needs_one_of[:-1]) + " and " + row.needs_one_of[-1]
        raise ValueError(f"stage {stage}: loss weights {names} are all 0; nothing to minimise")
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
    """The validation number that picks best.pt (lower is better): the row's ``score``."""
    return get_stage(stage).score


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


def _points_forward(model: nn.Module, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    # The PSGN baseline: image, mask -> points.
    return model(batch["image"], batch["mask"])


def _depth_forward(model: nn.Module, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    # The depth network alone: relative depth and the centre it places.
    from pc_from_image.models.depth import center_from_code

    depth, code = model.depth_net(batch["image"], batch["mask"])
    center = center_from_code(code, batch["K"].to(depth.dtype), model.config.depth.input_size, model.config.depth.center_depth_fit)
    return {"depth_rel": depth, "center_code": code, "center": center}


def _center_forward(model: nn.Module, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    # The centre head on the encoder's pool5 map (no decoder).
    from pc_from_image.models.depth import center_from_code

    code = model.depth_net.center_code(batch["image"], batch["mask"])
    return {"center_code": code, "center": center_from_code(code, batch["K"].to(code.dtype), model.config.depth.input_size, model.config.depth.center_depth_fit)}


def _gt_partial_forward(model: nn.Module, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    # The completion of the ground-truth partial cloud (GT depth, GT centre); from its cached
    # encoding when the batch carries one (training.completion_cache).
    if "encoding" in batch:
        return model.completion(batch["encoding"])
    partial, valid = backproject_object(batch["gt_depth_rel"][:, 0], batch["mask"][:, 0], batch["K"], batch["gt_center"])
    return model.complete(partial, valid)


def _full_forward(model: nn.Module, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    # The whole pipeline: image, mask, K -> depth, partial cloud, completion.
    return model(batch["image"], batch["mask"], batch["K"])


# Stage.forward / Stage.eval_forward name -> (network, batch) -> the outputs the losses need.
FORWARDS: dict[str, Callable[[nn.Module, dict[str, torch.Tensor]], dict[str, torch.Tensor]]] = {
    "points": _points_forward,
    "depth": _depth_forward,
    "center": _center_forward,
    "gt_partial": _gt_partial_forward,
    "full": _full_forward,
}


class StageForward(nn.Module):
    """forward(batch) -> the outputs the stage's losses need; the module DDP wraps.

    batch: the collated TrainingSamples dict (see training/samples.py), on the model's device.
    forward: a FORWARDS name instead of the stage's own (`pcfi evaluate` runs a row's eval_forward).
    """

    def __init__(self, model: nn.Module, stage: str, forward: str | None = None) -> None:
        super().__init__()
        self.model = model
        self.stage = stage
        name = get_stage(stage).forward if forward is None else forward
        if name not in FORWARDS:
            raise ValueError(f"forward must be one of {tuple(FORWARDS)}, got {name!r}")
        self._run = FORWARDS[name]

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return self._run(self.model, batch)
