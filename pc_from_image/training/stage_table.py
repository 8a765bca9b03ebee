"""The training stages as data: one ``Stage`` row per stage (paper §4 "Training Details").

Everything that differs between stages is a field of its row: the network it trains, which of
its sub-networks the optimizer updates, the default loss weights and the terms it cannot have,
what the network computes for the losses (a ``training.stages.FORWARDS`` name), what
`pcfi evaluate` runs for its checkpoints, and the validation number that picks best.pt. The code
reads the row; nowhere else compares stage names. A new stage is one row here (plus its forward
in training/stages.py FORWARDS when none of the existing ones fits); docs/extending.md.

This module imports no torch, so the CLI and training.config can list and check stages cheaply.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

# The terms on the predicted relative depth map (losses.joint); a stage without one has none of them.
DEPTH_TERMS = ("depth", "depth_l1", "depth_grad")
# Terms that need ground truth (depth, centre or the complete cloud); an unlabeled photo has none.
GT_TERMS = (*DEPTH_TERMS, "center", "chamfer", "keypoint_chamfer", "delta", "confidence")


@dataclass(frozen=True)
class Stage:
    """One training stage."""

    name: str  # the --stage value and the checkpoint's "stage"
    model_kind: str  # the network it trains: a models.build.MODELS kind ("pipeline" | "psgn")
    trains: tuple[str, ...]  # top-level sub-networks the optimizer updates (parameter-name prefixes; "" = all)
    loss_weights: Mapping[str, float]  # default term weights; every other term 0, the LossWeights settings their defaults
    forward: str  # training.stages.FORWARDS name: what the network computes for the losses
    eval_forward: str  # the FORWARDS name `pcfi evaluate` runs for its checkpoints
    score: str  # the val loss key that picks best.pt (lower is better)
    unsupported: tuple[str, ...] = ()  # loss terms that must stay 0 (the stage has no output or no target for them)
    unsupported_reason: str = ""  # the ValueError message when one of ``unsupported`` is not 0
    needs_one_of: tuple[str, ...] = ()  # at least one of these terms must be non-zero ("" = no such rule)
    completion_kind: str | None = None  # the completion the stage forces on the model config; None = the preset's
    cached_encodings: bool = False  # can train from training.completion_cache (precomputed GT-partial encodings)
    cli: bool = True  # a `pcfi train --stage` choice (finetune runs through `pcfi finetune`)


def _weights(**terms: float) -> Mapping[str, float]:
    # Read-only: a row is shared by every run of the process.
    return MappingProxyType(dict(terms))


_ROWS = (
    Stage(
        name="depth",
        model_kind="pipeline",
        trains=("depth_net",),
        loss_weights=_weights(depth=1.0, center=1.0),  # stage 1a: L2 on depth (paper) + our centre term
        forward="depth",
        eval_forward="depth",
        score="total",
        unsupported=("chamfer", "keypoint_chamfer", "delta", "confidence", "partial_to_full", "projection"),
        unsupported_reason="stage depth runs the depth network only: it supports the depth, depth_l1, depth_grad and center loss weights",
    ),
    Stage(
        name="completion",
        model_kind="pipeline",
        trains=("completion",),
        # stage 1b: completion of ground-truth partial clouds (paper: Chamfer to the GT cloud)
        loss_weights=_weights(chamfer=1.0, keypoint_chamfer=1.0, delta=1.0, confidence=1.0),
        forward="gt_partial",
        # From the image through the (frozen, init-from) depth network: the paper's "w/o 3D-2D refinement" row.
        eval_forward="full",
        score="chamfer",
        unsupported=(*DEPTH_TERMS, "center", "partial_to_full"),
        unsupported_reason="stage completion has no predicted depth: loss weights depth, depth_l1, depth_grad, center and partial_to_full must be 0",
        cached_encodings=True,
    ),
    Stage(
        name="joint",
        model_kind="pipeline",
        trains=("",),
        # stage 2: end to end, everything including the refinement terms L_d and L_p
        loss_weights=_weights(
            depth=1.0, center=1.0, chamfer=1.0, keypoint_chamfer=1.0, delta=1.0, confidence=1.0, partial_to_full=1.0, projection=1.0
        ),
        forward="full",
        eval_forward="full",
        score="chamfer",
    ),
    Stage(
        name="psgn",
        model_kind="psgn",
        trains=("",),
        loss_weights=_weights(chamfer=1.0),
        forward="points",
        eval_forward="points",
        score="chamfer",
        unsupported=(*DEPTH_TERMS, "center", "keypoint_chamfer", "delta", "confidence", "partial_to_full"),
        unsupported_reason="stage psgn predicts points only: it supports the chamfer and projection loss weights",
    ),
    Stage(
        name="pcn",
        model_kind="pipeline",
        trains=("completion",),
        loss_weights=_weights(chamfer=1.0, keypoint_chamfer=1.0, delta=1.0, confidence=1.0),  # as completion; the grid terms drop (no grid)
        forward="gt_partial",
        eval_forward="full",
        score="chamfer",
        unsupported=(*DEPTH_TERMS, "center", "partial_to_full"),
        unsupported_reason="stage pcn has no predicted depth: loss weights depth, depth_l1, depth_grad, center and partial_to_full must be 0",
        completion_kind="pcn",
    ),
    Stage(
        name="center",
        model_kind="pipeline",
        trains=("depth_net.center_head",),
        # The centre head alone, on the pool5 map of the frozen encoder (no decoder, no backward through
        # the encoder: several times cheaper than a depth step), so that a new head (depth.center_pool=grid)
        # can be fitted to a trained network; `pcfi evaluate` runs the whole pipeline of its checkpoints.
        loss_weights=_weights(center=1.0),
        forward="center",
        eval_forward="full",
        score="total",
        unsupported=(*DEPTH_TERMS, "chamfer", "keypoint_chamfer", "delta", "confidence", "partial_to_full", "projection", "coverage"),
        unsupported_reason="stage center trains the centre head only: it supports the center loss weight",
    ),
    Stage(
        name="finetune",
        model_kind="pipeline",
        trains=("",),  # `pcfi finetune --train` picks what adapts (finetune.TRAIN_CHOICES); as an init_from source every part counts as trained
        # No ground truth. Measured on a viewpoint + appearance shift (docs/results.md section 6): the
        # paper's L_d + L_p made the Chamfer distance much worse whatever adapted; L_p with its reverse,
        # silhouette coverage, on the completion alone was the least harmful (CD slightly worse on
        # held-out objects, IoU slightly better). L_d stays available (--weight partial_to_full=1).
        loss_weights=_weights(partial_to_full=0.0, projection=1.0, coverage=1.0),
        forward="full",
        eval_forward="full",
        score="total",  # no GT: its own loss
        unsupported=GT_TERMS,
        unsupported_reason="stage finetune has no ground truth: it supports the partial_to_full, projection and coverage loss weights only",
        needs_one_of=("partial_to_full", "projection", "coverage"),
        cli=False,
    ),
)

STAGES: dict[str, Stage] = {row.name: row for row in _ROWS}
TRAIN_STAGES: tuple[str, ...] = tuple(name for name, row in STAGES.items() if row.cli)  # the `pcfi train --stage` choices


def get_stage(name: str) -> Stage:
    """The row of stage ``name``; ValueError naming the known stages."""
    if name not in STAGES:
        raise ValueError(f"unknown stage {name!r}; known: {tuple(STAGES)}")
    return STAGES[name]
