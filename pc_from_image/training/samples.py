"""Data set items -> network inputs and training targets (the object-frame parametrisation).

For every view of ``SynthDataset`` (S_data x S_data) this yields, at the network's input size S:

    image (3, S, S) float32        normalised with the model config's mean / std
    mask (1, S, S) bool            silhouette (also the network's mask input)
    K (4,) float32                 [fx, fy, cx, cy] of the S x S image
    gt_center (3,) float32         (u_c, v_c, z_c) of the object centre (geometry.projection)
    gt_depth_rel (1, S, S) float32 camera z minus z_c inside the mask, 0 outside (object units)
    gt_points (N, 3) float32       ground-truth surface samples, view object frame
    silhouette_dt (S, S) float32   pixel distance to the silhouette (only when L_p is on)
    grid_delta (k^3, 3), grid_confidence (k^3,) float32
                                   the grid-head targets of gt_points (losses.grid_targets; only
                                   when asked for, so DataLoader workers compute them)
    category, object (int64)

With ``mirror`` the set holds every view twice, the second time mirrored left-right
(``mirror_sample``): an epoch is twice as long and every view is seen both ways, in an order
the seeded sampler fixes (so a resumed run goes on exactly). With ``color_jitter`` > 0 every
image gets a random photometric change first (training.augment; the pixels only, never the
geometry), drawn from the global torch generator that checkpoints capture.

When S_data != S the image is resized with OpenCV "area"/"linear", mask and depth with exact
nearest neighbour (so a depth value always comes with its own mask bit), and K and the centre
are carried exactly through the resize by pc_from_image.geometry. Render the data at the
model's input size to avoid the resize altogether.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch.utils.data import Dataset

from pc_from_image.config import ModelConfig
from pc_from_image.data.sources import RENDERED, DataSpec, bare_kind
from pc_from_image.geometry.camera import CenterParams, Intrinsics
from pc_from_image.geometry.crop import crop_and_resize
from pc_from_image.training.augment import photometric_jitter

if TYPE_CHECKING:  # an annotation only: the items need no loss code
    from pc_from_image.losses.joint import LossWeights


def relative_depth(depth: torch.Tensor, mask: torch.Tensor, z_c: torch.Tensor | float) -> torch.Tensor:
    """depth - z_c inside the mask, exactly 0 outside: depth, mask (..., H, W); z_c scalar -> (..., H, W)."""
    if depth.shape != mask.shape:
        raise ValueError(f"depth and mask must share a shape, got {tuple(depth.shape)} and {tuple(mask.shape)}")
    return torch.where(mask, depth - z_c, torch.zeros((), dtype=depth.dtype))


def resize_view(
    image: np.ndarray, mask: np.ndarray, depth: np.ndarray, K: np.ndarray, center: np.ndarray, size: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One view resized from S_data to ``size``: image (S, S, 3) float, mask (S, S) bool, depth (S, S),
    K (4,), center (3,) (u_c, v_c, z_c) -> the same at ``size`` (K and centre exact)."""
    s = image.shape[0]
    if image.shape[:2] != (s, s) or mask.shape != (s, s) or depth.shape != (s, s):
        raise ValueError(f"image, mask and depth must be square and equal-sized, got {image.shape}, {mask.shape}, {depth.shape}")
    k_old = Intrinsics(float(K[0]), float(K[1]), float(K[2]), float(K[3]), s, s)
    box = (0, 0, s)
    img, k_new = crop_and_resize(image.astype(np.float32), k_old, box, size)
    msk, _ = crop_and_resize(mask.astype(bool), k_old, box, size, "nearest")
    dep, _ = crop_and_resize(depth.astype(np.float32), k_old, box, size, "nearest")
    c = CenterParams(float(center[0]), float(center[1]), float(center[2])).to_image(k_old, k_new)
    k_vec = np.array([k_new.fx, k_new.fy, k_new.cx, k_new.cy])
    return img, msk, dep, k_vec, c.as_vector()


def mirror_sample(sample: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The sample of the view's left-right mirror image, geometry carried exactly.

    Mirroring the S x S image maps the continuous coordinate u to S - u (pixel column j to
    S - 1 - j), so cx -> S - cx and u_c -> S - u_c, and a camera point (x, y, z) to (-x, y, z):
    the object-frame GT points (camera-oriented, models.depth) get x negated. Depth relative to
    the centre is the same value at the mirrored pixel. Reads and returns the keys image (3, S, S),
    mask (1, S, S), K (4,), gt_center (3,), gt_depth_rel (1, S, S), gt_points (N, 3); others pass.
    """
    s = sample["image"].shape[-1]
    out = dict(sample)
    for key in ("image", "mask", "gt_depth_rel"):
        out[key] = sample[key].flip(-1)
    K = sample["K"].clone()
    K[2] = s - K[2]
    center = sample["gt_center"].clone()
    center[0] = s - center[0]
    points = sample["gt_points"].clone()
    points[:, 0] = -points[:, 0]
    out["K"], out["gt_center"], out["gt_points"] = K, center, points
    return out


class TrainingSamples(Dataset):
    """A view data set (SynthDataset or a Subset of it) as network inputs + targets (module docstring).

    model_cfg decides S and the normalisation; with_silhouette_dt adds the distance field L_p needs
    and grid_targets_k > 0 the grid-head targets on a k^3 grid (both computed here, so DataLoader
    workers do it off the training process). mirror: every view also as its mirror image (items
    len(views) + i = ``mirror_sample`` of item i). color_jitter: strength of the random photometric
    change of every image (training.augment.photometric_jitter; 0 = none).
    """

    def __init__(
        self,
        views: Dataset,
        model_cfg: ModelConfig,
        with_silhouette_dt: bool = False,
        grid_targets_k: int = 0,
        confidence_sigma: float | None = None,
        confidence_rule: str = "gaussian",
        mirror: bool = False,
        color_jitter: float = 0.0,
    ) -> None:
        self.views = views
        self.mirror = mirror
        self.color_jitter = color_jitter
        self.grid_targets_k = grid_targets_k
        self.confidence_sigma = confidence_sigma
        self.confidence_rule = confidence_rule
        self.size = model_cfg.depth.input_size
        self.mean = torch.tensor(model_cfg.depth.mean, dtype=torch.float32).reshape(3, 1, 1)
        self.std = torch.tensor(model_cfg.depth.std, dtype=torch.float32).reshape(3, 1, 1)
        self.with_silhouette_dt = with_silhouette_dt

    def __len__(self) -> int:
        return len(self.views) * (2 if self.mirror else 1)

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        n = len(self.views)
        if not -len(self) <= index < len(self):
            raise IndexError(f"sample {index} of {len(self)}")
        index %= len(self)
        mirrored = index >= n
        item = self.views[index - n if mirrored else index]
        image, mask, depth = item["image"], item["mask"], item["depth"]
        K, center = item["K"], item["center_uvz"]
        if image.shape[-1] != self.size:
            img, msk, dep, k_vec, c = resize_view(
                image.permute(1, 2, 0).numpy(), mask[0].numpy(), depth[0].numpy(), K.numpy(), center.numpy(), self.size
            )
            image = torch.from_numpy(np.ascontiguousarray(img)).permute(2, 0, 1)
            mask = torch.from_numpy(msk)[None]
            depth = torch.from_numpy(dep)[None]
            K = torch.from_numpy(k_vec.astype(np.float32))
            center = torch.from_numpy(c.astype(np.float32))
        if self.color_jitter:
            image = photometric_jitter(image, self.color_jitter)
        out = {
            "image": (image - self.mean) / self.std,
            "mask": mask,
            "K": K,
            "gt_center": center,
            "gt_depth_rel": relative_depth(depth, mask, center[2]),
            "gt_points": item["points"],
            "category": item["category"],
            "object": item["object"],
        }
        if mirrored:
            out = mirror_sample(out)
        if self.with_silhouette_dt:
            from pc_from_image.losses.refinement import silhouette_distance

            out["silhouette_dt"] = silhouette_distance(out["mask"])[0]
        if self.grid_targets_k:
            from pc_from_image.losses.grid_targets import grid_targets

            delta, conf = grid_targets(out["gt_points"][None], self.grid_targets_k, self.confidence_sigma, self.confidence_rule)
            out["grid_delta"], out["grid_confidence"] = delta[0], conf[0]
        return out


# TrainConfig.preload -> SynthDataset's preload argument.
PRELOAD = {"memory": True, "memmap": "memmap", "lazy": False}


def labelled_samples(
    data: DataSpec | str | Path, split: str, model_cfg: ModelConfig, weights: LossWeights, categories: list[str] | None, preload: Any, gt_points: int,
    mirror: bool = False, color_jitter: float = 0.0,
) -> TrainingSamples:
    """One split of a labelled data set (its kind's ``rendered`` opener, data.sources; a bare path is a
    `pcfi synth` set) as network inputs + the targets ``weights`` need (the silhouette distance for
    L_p, the grid-head targets for delta / confidence); mirror: each view also mirrored, color_jitter: the
    photometric augmentation's strength (TrainingSamples)."""
    spec = data if isinstance(data, DataSpec) else DataSpec(bare_kind(), Path(data))
    views = spec.open(RENDERED, split, categories=categories, preload=preload, n_points=gt_points)
    return TrainingSamples(
        views,
        model_cfg,
        with_silhouette_dt=bool(weights.projection),
        grid_targets_k=model_cfg.completion.grid_k if (weights.delta or weights.confidence) else 0,
        confidence_sigma=weights.confidence_sigma,
        confidence_rule=weights.confidence_target,
        mirror=mirror,
        color_jitter=color_jitter,
    )


def stored_points(data: str | Path) -> int:
    """GT surface samples stored per object in a `pcfi synth` data set (its manifest's gt_points)."""
    return int(json.loads((Path(data) / "manifest.json").read_text())["gt_points"])
