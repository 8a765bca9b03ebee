"""Model configurations and named presets (data, not code paths).

A checkpoint stores ``ModelConfig.to_dict()``; ``ModelConfig.from_dict`` rebuilds it exactly,
including the preprocessing the network expects (input size, normalisation mean/std, whether
the mask is an extra input channel). See docs/model.md for what every field controls.

This module imports no torch, so the CLI can read presets cheaply.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)

_NORMS = ("batch", "group", "none")
_COMPLETION_KINDS = ("grid", "pcn")
CENTER_POOLS = ("mean", "grid")  # how the centre head reads the pool5 map (models.depth.center_features)


def scaled(channels: int, width: float) -> int:
    """Channel count after a width multiplier (at least 1, rounded to the nearest integer)."""
    return max(1, int(round(channels * width)))


@dataclass
class DepthNetConfig:
    """Depth intermediation network: VGG-16 encoder, deconvolution decoder, centre head."""

    input_size: int = 224  # S: the network sees S x S crops; must be divisible by 2**5 (five pools)
    width: float = 1.0  # channel multiplier on every VGG/decoder layer (1.0 = the paper's VGG-16)
    pretrained: str | None = None  # path of a local torchvision VGG-16(-BN) state dict for the encoder
    mean: tuple[float, float, float] = IMAGENET_MEAN  # per-channel RGB mean subtracted from [0, 1] images
    std: tuple[float, float, float] = IMAGENET_STD  # per-channel RGB std the centred image is divided by
    mask_channel: bool = True  # append the object mask as a 4th input channel (not in the paper)
    norm: str = "batch"  # normalisation after each conv: "batch", "group" (8 groups) or "none" (plain VGG)
    encoder_channels: tuple[int, ...] = (64, 64, 128, 128, 256, 256, 256, 512, 512, 512, 512, 512, 512)  # VGG-16 convs
    stage_sizes: tuple[int, ...] = (2, 2, 3, 3, 3)  # convs per VGG stage; each stage ends in a 2x2 max-pool
    decoder_channels: tuple[int, ...] = (256, 128, 64, 64, 64)  # the five 3x3 stride-2 deconvolutions
    head_channels: tuple[int, ...] = (64, 64, 64)  # hidden 1x1 convs before the final 1-channel depth conv
    center_hidden: int = 256  # hidden width of the centre-head MLP (not scaled by width)
    center_pool: str = "mean"  # centre-head input from the pool5 map: "mean" (global average) | "grid" (the map flattened: where the parts are)
    offset_head: bool = False  # add one depth offset per view, regressed (MLP) from the pool5 map flattened, to the whole depth map; zero at the start, so switching it on keeps a trained network's output
    offset_hidden: int = 256  # hidden width of the offset-head MLP (not scaled by width)
    encoder: str = "vgg"  # image encoder: a name in models/encoders.py ENCODERS ("vgg": the VGG-16 above; a checkpoint without the key reads as "vgg")
    center_depth_fit: tuple[float, float, float] = (1.0, 0.0, 0.0)  # (a, b, c): log z_c = a log z_head + b log(2 fx / S) + c, fitted on held-out views by `pcfi calibrate` (identity = the head alone)
    flip_test: bool = False  # in eval mode, average the prediction of the image and of its mirror image (2x the depth cost; no weight changes)

    def validate(self) -> None:
        # Whether the name is registered is checked where the encoder is built (models.encoders):
        # this module imports no torch.
        if not isinstance(self.encoder, str) or not self.encoder:
            raise ValueError(f"depth.encoder must be the name of a registered encoder (models/encoders.py), got {self.encoder!r}")
        if self.input_size <= 0 or self.input_size % (2 ** len(self.stage_sizes)) != 0:
            raise ValueError(
                f"depth.input_size must be a positive multiple of {2 ** len(self.stage_sizes)} "
                f"({len(self.stage_sizes)} max-pools), got {self.input_size}"
            )
        if not self.width > 0:
            raise ValueError(f"depth.width must be > 0, got {self.width}")
        if sum(self.stage_sizes) != len(self.encoder_channels):
            raise ValueError(
                f"depth.stage_sizes {self.stage_sizes} sum to {sum(self.stage_sizes)} but "
                f"encoder_channels has {len(self.encoder_channels)} entries"
            )
        if len(self.decoder_channels) != len(self.stage_sizes):
            raise ValueError(
                f"depth.decoder_channels needs one deconvolution per pool ({len(self.stage_sizes)}), "
                f"got {len(self.decoder_channels)}"
            )
        if self.center_pool not in CENTER_POOLS:
            raise ValueError(f"depth.center_pool must be one of {CENTER_POOLS}, got {self.center_pool!r}")
        if self.center_hidden < 1:
            raise ValueError(f"depth.center_hidden must be >= 1, got {self.center_hidden}")
        if not isinstance(self.offset_head, bool):
            raise ValueError(f"depth.offset_head must be true or false, got {self.offset_head!r}")
        if self.offset_hidden < 1:
            raise ValueError(f"depth.offset_hidden must be >= 1, got {self.offset_hidden}")
        fit = self.center_depth_fit
        if len(fit) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in fit) or not fit[0] > 0:
            raise ValueError(f"depth.center_depth_fit must be 3 finite numbers (a, b, c) with a > 0, got {fit}")
        if self.norm not in _NORMS:
            raise ValueError(f"depth.norm must be one of {_NORMS}, got {self.norm!r}")
        if len(self.mean) != 3 or len(self.std) != 3 or min(self.std) <= 0:
            raise ValueError(f"depth.mean/std must be 3 values with std > 0, got {self.mean}, {self.std}")


@dataclass
class CompletionConfig:
    """Grid (BPS) completion: 3D CNN on the k^3 delta field, key points, folding decoder."""

    grid_k: int = 32  # k: basis points on a k x k x k grid of cell centres in [-1, 1]^3 (paper: 32)
    width: float = 1.0  # channel multiplier on the 3D CNN, the FC layers and the folding MLPs
    conv_channels: tuple[int, ...] = (32, 64, 128, 256)  # 3x3x3 convs, each followed by a 2^3 max-pool
    fc_sizes: tuple[int, int] = (1024, 2048)  # the two FC layers; the 2nd is reshaped to (C, k/16, k/16, k/16)
    deconv_channels: tuple[int, ...] = (128, 64, 32, 32)  # transposed convs back to k^3, one per pool
    deconv_kernel: int = 4  # transposed-conv kernel (stride 2): 4 overlaps neighbours, 2 is 8x cheaper
    skip: bool = True  # concatenate encoder features of matching resolution into the decoder (not in paper)
    norm: str = "batch"  # normalisation after each 3D conv: "batch", "group" or "none"
    num_keypoints: int = 256  # m: key points taken from the coarse cloud by confidence
    patch_u: int = 2  # u: each key point unfolds a u x u patch
    num_points: int = 1024  # N = m * u^2 output points
    folding_hidden: tuple[int, ...] = (512, 512)  # hidden widths of each of the two folding MLPs
    patch_scale: float = 0.05  # half-extent of the fixed 2D patch grid, in object units
    keypoint_pool: float = 1.0  # > 1: farthest-point sampling of the m key points among the confident cells (logit > 0), at most pool*m; 1 = the m most confident
    fold: bool = True  # False: no folding decoder, the m key points (grid + delta) are the output (needs patch_u = 1)
    max_encoded_points: int = 0  # nearest-neighbour search of the encoding among at most this many evenly spaced partial points; 0 = all

    def validate(self) -> None:
        levels = len(self.conv_channels)
        if self.grid_k <= 0 or self.grid_k % (2**levels) != 0:
            raise ValueError(
                f"completion.grid_k must be a positive multiple of {2**levels} ({levels} max-pools), got {self.grid_k}"
            )
        if len(self.deconv_channels) != levels:
            raise ValueError(
                f"completion.deconv_channels needs one transposed conv per pool ({levels}), "
                f"got {len(self.deconv_channels)}"
            )
        if len(self.fc_sizes) != 2:
            raise ValueError(f"completion.fc_sizes must be two sizes, got {self.fc_sizes}")
        cells = (self.grid_k // 2**levels) ** 3
        fc2 = scaled(self.fc_sizes[1], self.width)
        if fc2 % cells != 0:
            raise ValueError(
                f"completion.fc_sizes[1] x width = {fc2} must be divisible by the bottleneck's "
                f"{cells} cells (k/{2**levels})^3 to reshape into a 3D tensor"
            )
        if self.deconv_kernel not in (2, 4):
            raise ValueError(f"completion.deconv_kernel must be 2 or 4, got {self.deconv_kernel}")
        if self.norm not in _NORMS:
            raise ValueError(f"completion.norm must be one of {_NORMS}, got {self.norm!r}")
        if self.num_keypoints <= 0 or self.num_keypoints > self.grid_k**3:
            raise ValueError(
                f"completion.num_keypoints must be in [1, k^3={self.grid_k**3}], got {self.num_keypoints}"
            )
        if self.max_encoded_points < 0:
            raise ValueError(f"completion.max_encoded_points must be >= 0 (0 = all points), got {self.max_encoded_points}")
        if self.patch_u <= 0:
            raise ValueError(f"completion.patch_u must be positive, got {self.patch_u}")
        if not self.keypoint_pool >= 1.0:
            raise ValueError(f"completion.keypoint_pool must be >= 1 (1 = the m most confident cells), got {self.keypoint_pool}")
        if not self.fold and self.patch_u != 1:
            raise ValueError(f"completion.fold=false outputs the key points themselves: patch_u must be 1, got {self.patch_u}")
        if self.num_points != self.num_keypoints * self.patch_u**2:
            raise ValueError(
                f"completion.num_points must equal num_keypoints * patch_u^2 = "
                f"{self.num_keypoints} * {self.patch_u}^2 = {self.num_keypoints * self.patch_u**2}, "
                f"got {self.num_points}"
            )


@dataclass
class PCNConfig:
    """PCN-style completion baseline (Yuan et al. 2018): PointNet encoder, FC coarse points, folding."""

    width: float = 1.0  # channel multiplier on every layer
    encoder1: tuple[int, ...] = (128, 256)  # first shared MLP; its max-pooled feature is tiled back per point
    encoder2: tuple[int, ...] = (512, 1024)  # second shared MLP on [point feature, global feature]
    coarse_hidden: tuple[int, ...] = (1024, 1024)  # FC layers before the m x 3 coarse points
    max_input_points: int = 2048  # partial points fed to PointNet (evenly spaced among valid points)

    def validate(self) -> None:
        if not self.width > 0:
            raise ValueError(f"pcn.width must be > 0, got {self.width}")
        if self.max_input_points <= 0:
            raise ValueError(f"pcn.max_input_points must be positive, got {self.max_input_points}")


@dataclass
class PSGNConfig:
    """PSGN-style baseline (Fan et al. 2017): image -> points by an FC branch plus a deconv branch."""

    width: float = 1.0  # channel multiplier on the VGG encoder and both branches
    fc_hidden: tuple[int, ...] = (2048, 1024)  # FC layers of the FC branch (scaled by width)
    deconv_grid: int = 16  # the deconv branch predicts a g x g map of points (0: FC branch only); g % 4 == 0
    num_points: int = 1024  # N output points: N - g^2 from the FC branch, g^2 from the deconv branch

    def validate(self) -> None:
        if self.deconv_grid < 0 or self.deconv_grid % 4 != 0:
            raise ValueError(f"psgn.deconv_grid must be 0 or a positive multiple of 4, got {self.deconv_grid}")
        if self.num_points <= self.deconv_grid**2:
            raise ValueError(
                f"psgn.num_points ({self.num_points}) must exceed deconv_grid^2 ({self.deconv_grid**2}) "
                f"so that the FC branch predicts at least one point"
            )


@dataclass
class ModelConfig:
    """Everything needed to rebuild a network and feed it: sub-configs plus the completion choice."""

    depth: DepthNetConfig = field(default_factory=DepthNetConfig)  # depth network and preprocessing
    completion: CompletionConfig = field(default_factory=CompletionConfig)  # grid completion (and m, u, N)
    completion_kind: str = "grid"  # "grid" (paper: BPS + 3D CNN) or "pcn" (ablation baseline)
    pcn: PCNConfig = field(default_factory=PCNConfig)  # used when completion_kind == "pcn"
    psgn: PSGNConfig = field(default_factory=PSGNConfig)  # used only by the PSGN baseline model

    def validate(self) -> "ModelConfig":
        self.depth.validate()
        self.completion.validate()
        self.pcn.validate()
        self.psgn.validate()
        if self.completion_kind not in _COMPLETION_KINDS:
            raise ValueError(f"completion_kind must be one of {_COMPLETION_KINDS}, got {self.completion_kind!r}")
        return self

    def preprocessing(self) -> dict[str, Any]:
        """What an image must go through before the network: size, normalisation, mask channel."""
        return {
            "input_size": self.depth.input_size,
            "mean": list(self.depth.mean),
            "std": list(self.depth.std),
            "mask_channel": self.depth.mask_channel,
        }

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (tuples become lists) plus a copy of ``preprocessing()``."""
        d = _to_plain(dataclasses.asdict(self))
        d["preprocessing"] = self.preprocessing()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "ModelConfig":
        """Inverse of ``to_dict``; unknown keys are an error so that a stale checkpoint is noticed."""
        if not isinstance(d, dict):
            raise ValueError(f"model config must be a dict, got {type(d).__name__}")
        d = dict(d)
        pre = d.pop("preprocessing", None)
        cfg = _from_plain(cls, d, "model")
        if pre is not None and pre != cfg.preprocessing():
            raise ValueError(f"stored preprocessing {pre} disagrees with the stored depth config {cfg.preprocessing()}")
        return cfg.validate()


def _to_plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _to_plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_to_plain(v) for v in x]
    return x


def _from_plain(cls: type, d: dict[str, Any], where: str) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - set(fields))
    if unknown:
        raise ValueError(f"unknown {where} config keys {unknown}; known: {sorted(fields)}")
    kwargs = {}
    defaults = cls()
    for name, value in d.items():
        current = getattr(defaults, name)
        if dataclasses.is_dataclass(current):
            if not isinstance(value, dict):
                raise ValueError(f"{where}.{name} must be a dict, got {type(value).__name__}")
            kwargs[name] = _from_plain(type(current), value, f"{where}.{name}")
        elif isinstance(current, tuple):
            if not isinstance(value, (list, tuple)):
                raise ValueError(f"{where}.{name} must be a list, got {type(value).__name__}")
            kwargs[name] = tuple(value)
        else:
            kwargs[name] = value
    return cls(**kwargs)


PRESETS: dict[str, ModelConfig] = {
    # The paper's network: VGG-16 on 224 x 224 crops, 32^3 grid, full-width 3D CNN, N = 1024.
    "paper": ModelConfig(
        depth=DepthNetConfig(input_size=224, width=1.0),
        completion=CompletionConfig(grid_k=32, width=1.0, num_keypoints=256, patch_u=2, num_points=1024),
    ),
    # Trains in hours on 2 CPU cores (docs/model.md, docs/training.md): 128 crops, half-width nets, same k and N.
    "cpu": ModelConfig(
        depth=DepthNetConfig(input_size=128, width=0.5),
        completion=CompletionConfig(grid_k=32, width=0.5, num_keypoints=256, patch_u=2, num_points=1024),
        pcn=PCNConfig(width=0.5),
        psgn=PSGNConfig(width=0.5),
    ),
    # The cpu preset with an output head that does not waste points: 1024 coarse points (grid +
    # delta) of confident cells, spread by farthest-point sampling, are the cloud (no folding), and
    # the confidence head learns "this cell holds surface" (PRESET_LOSS_SETTINGS). The depth network
    # is the cpu preset's, so a cpu checkpoint's depth network starts it (docs/model.md).
    "cpu-surface": ModelConfig(
        depth=DepthNetConfig(input_size=128, width=0.5),
        completion=CompletionConfig(grid_k=32, width=0.5, num_keypoints=1024, patch_u=1, num_points=1024, fold=False, keypoint_pool=2.0),
        pcn=PCNConfig(width=0.5),
        psgn=PSGNConfig(width=0.5),
    ),
}

# Loss settings and weights a preset trains with by default, over the stage's (training.stages);
# --weight overrides them. Data, like the presets: a preset whose head means something else
# names its targets here.
PRESET_LOSS_SETTINGS: dict[str, dict[str, Any]] = {
    "cpu-surface": {"confidence_target": "surface", "confidence_pos_weight": 5.0, "delta_far_weight": 0.1},
}


def get_preset(name: str) -> ModelConfig:
    """A fresh (deep-copied, validated) config of the named preset."""
    if name not in PRESETS:
        raise ValueError(f"unknown model preset {name!r}; available: {sorted(PRESETS)}")
    return copy.deepcopy(PRESETS[name]).validate()
