"""The trained network as a reusable object: load a checkpoint once, reconstruct photos.

    import pc_from_image as pcfi
    model = pcfi.load()                                   # shipped weights, CUDA if present
    result = model.reconstruct("chair.jpg", "chair_mask.png")
    result.points, result.colors                          # (N, 3) float64, (N, 3) uint8
    result.save("chair.ply")                              # format by suffix

``reconstruct`` also takes a PIL image or an (H, W, 3) uint8 array, with a mask file, PIL image,
array, None (the alpha channel) or "auto". ``run(prepared)`` is the one core path: the batched
forward pass, the colours and the results; ``reconstruct`` and `pcfi reconstruct` both call it.

The checkpoint's own config rebuilds the network and its preprocessing (input size, mean,
std); it is read with torch.load(weights_only=True) by models.build (data, never code).
"""

from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from pc_from_image.devices import resolve_device
from pc_from_image.geometry.camera import CenterParams
from pc_from_image.inference.colors import ColorRule, point_colors
from pc_from_image.inference.result import Result
from pc_from_image.preprocess.prepare import FocalOptions, Prepared, Preprocessing, prepare

__all__ = ["Reconstructor", "Result", "file_sha256"]


def file_sha256(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


class Reconstructor:
    """A depth-intermediation checkpoint loaded once (module docstring).

    weights: checkpoint path (a "pipeline" checkpoint of `pcfi train` / `finetune` / `export`);
    None = inference.weights.default_weights() ($PCFI_WEIGHTS, else the shipped file). device:
    "auto", "cpu" or "cuda". batch_size: photos per forward pass. colors: the colouring rule.
    Raises models.build.CheckpointError (one line naming the file) for missing, truncated,
    foreign or mismatched checkpoints, and ValueError for an unusable device.
    """

    def __init__(
        self,
        weights: str | os.PathLike[str] | None = None,
        device: str = "auto",
        batch_size: int = 16,
        colors: ColorRule = ColorRule(),
    ) -> None:
        from pc_from_image.models.build import CheckpointError, load_model, preset_of

        if isinstance(batch_size, bool) or int(batch_size) != batch_size or batch_size < 1:
            raise ValueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
        if weights is None:
            from pc_from_image.inference.weights import require_default_weights

            weights = require_default_weights()
        self.device = resolve_device(device).type  # "cpu" or "cuda" (the current GPU): the name summaries and sidecars show
        self.weights = Path(weights)
        self.color_rule = colors
        model, ckpt = load_model(self.weights, self.device)
        if ckpt["model_kind"] != "pipeline":
            raise CheckpointError(
                self.weights,
                f"is a {ckpt['model_kind']!r} checkpoint, not the depth-intermediation network",
                "give a checkpoint of `pcfi train --stage depth/completion/joint` (model kind 'pipeline')",
            )
        stored = ckpt.get("preprocessing")
        if stored != model.config.preprocessing():
            raise CheckpointError(
                self.weights,
                f"stored preprocessing {stored} disagrees with its model config {model.config.preprocessing()}",
                "the file is damaged or hand-edited; retrain",
            )
        self.model = model.for_inference()
        self.config = model.config
        self.preprocessing = Preprocessing.from_checkpoint(stored)
        self.batch_size = int(batch_size)
        self.num_points = int(self.config.completion.num_points)
        self.info = {
            "file": str(self.weights.resolve()),
            "sha256": file_sha256(self.weights),
            "stage": ckpt["stage"],
            "step": int(ckpt["step"]),
            "preset": preset_of(ckpt),
            "package_version": ckpt.get("package_version"),
            "input_size": self.preprocessing.input_size,
            "num_points": self.num_points,
        }

    def describe(self) -> str:
        """One line for people: file, stage, step, preset (or custom) and the device."""
        preset = self.info["preset"] or "custom config"
        return f"{self.info['file']} (stage {self.info['stage']}, step {self.info['step']}, preset {preset}; device {self.device})"

    def prepare(self, image: Any, mask: Any = None, focal: FocalOptions | None = None) -> Prepared:
        """preprocess.prepare.prepare with this network's preprocessing."""
        return prepare(image, mask, focal, self.preprocessing)

    def reconstruct(self, image: Any, mask: Any = None, focal_px: float | None = None, focal: FocalOptions | None = None) -> Any:
        """One photo -> its Result.

        image: a file path, a PIL image or an (H, W, 3|4) uint8 array. mask: a mask file, a PIL
        image, an (H, W) array, None (the photo's alpha channel) or "auto" (alpha, else GrabCut).
        focal_px: focal length in pixels of the upright photo (else EXIF, else the default rule);
        focal: the other focal options (mm + sensor, field of view) instead.
        A list of Prepared (what prepare() returns) gives a list of Results (the batch form).
        """
        if isinstance(image, list):
            return self.run(image)
        if focal is not None and focal_px is not None:
            raise ValueError("give focal_px or focal=FocalOptions(...), not both")
        options = focal if focal is not None else FocalOptions(focal_px=focal_px)
        return self.run([self.prepare(image, mask, options.validate())])[0]

    def run(self, items: list[Prepared]) -> list[Result]:
        """One Result per Prepared, in order; batches of self.batch_size under torch.inference_mode."""
        S = self.preprocessing.input_size
        for item in items:
            if item.image.shape != (3, S, S) or item.mask.shape != (S, S):
                raise ValueError(f"{item.path}: prepared for {item.image.shape[-1]} px but the network takes {S} px")
        results: list[Result] = []
        for start in range(0, len(items), self.batch_size):
            results.extend(self._batch(items[start : start + self.batch_size]))
        return results

    def _batch(self, items: list[Prepared]) -> list[Result]:
        import torch

        t0 = time.perf_counter()
        image = torch.from_numpy(np.stack([p.image for p in items])).to(self.device)
        mask = torch.from_numpy(np.stack([p.mask for p in items]))[:, None].to(self.device)
        K = torch.tensor(np.stack([p.K.as_vector() for p in items]), dtype=torch.float32, device=self.device)
        with torch.inference_mode():
            out = self.model(image, mask.to(image.dtype), K)
            points = out["points"].double().cpu().numpy()
            partial = out["partial"].double().cpu().numpy()
            valid = out["partial_valid"].cpu().numpy()
            depth = out["depth_rel"][:, 0].float().cpu().numpy()
            center = out["center"].double().cpu().numpy()
        results = []
        for i, item in enumerate(items):
            v = valid[i]
            center_params = CenterParams(*(float(c) for c in center[i]))
            depth_rel = np.where(item.mask, depth[i], 0.0).astype(np.float32)
            part, part_colors = partial[i][v], item.rgb.reshape(-1, 3)[v]
            offset = center_params.camera_position(item.K)
            camera_depth = np.where(item.mask, center_params.z_c + depth_rel.astype(np.float64), 0.0)
            colors, visible = point_colors(points[i] + offset, item.K, item.rgb, item.mask, camera_depth, part + offset, part_colors, self.color_rule)
            results.append(Result(points[i], colors, visible, part, part_colors, depth_rel, item.mask.copy(), center_params, item, self.color_rule))
        share = (time.perf_counter() - t0) / len(items)
        for r in results:
            r.seconds = share
        return results
