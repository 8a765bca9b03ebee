"""The trained network as a reusable object: load a checkpoint once, reconstruct batches of photos.

    rec = Reconstructor("weights/pcfi-cpu-synth13.pt")          # device "auto": CUDA if present
    prepared = [prepare(p, mask, preprocessing=rec.preprocessing) for p, mask in pairs]
    results = rec.reconstruct(prepared)                           # batches of rec.batch_size

The checkpoint's own config rebuilds the network and its preprocessing (input size, mean,
std); it is read with torch.load(weights_only=True) by training.checkpoint (data, never code).
"""

from __future__ import annotations

import hashlib
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pc_from_image.geometry.camera import CenterParams, Intrinsics
from pc_from_image.inference.prepare import Preprocessing, Prepared

DEVICES = ("auto", "cpu", "cuda")


@dataclass
class Result:
    """The network's output for one Prepared photo, in the view object frame (object units).

    points (N, 3) float64 completed cloud; partial (P, 3) float64 back-projected visible surface
    (one point per mask pixel of the S x S crop, row-major); partial_colors (P, 3) uint8 (the crop's
    pixels); depth_rel (S, S) float32 depth relative to the centre, 0 outside the mask; mask (S, S)
    bool; center (u_c, v_c, z_c): projected centre in crop pixels and its depth in object units;
    seconds: this photo's share of its batch's inference time.
    """

    points: np.ndarray
    partial: np.ndarray
    partial_colors: np.ndarray
    depth_rel: np.ndarray
    mask: np.ndarray
    center: CenterParams
    seconds: float

    def camera_depth(self) -> np.ndarray:
        """(S, S) float64 z-depth in object units (camera z / radius) = z_c + depth_rel; 0 outside the mask."""
        return np.where(self.mask, self.center.z_c + self.depth_rel.astype(np.float64), 0.0)

    def camera_offset(self, K: Intrinsics) -> np.ndarray:
        """(3,) the object centre in the photo's camera frame (object units), for the crop K used."""
        return self.center.camera_position(K)


def resolve_device(device: str) -> str:
    """"auto" -> "cuda" when torch sees a GPU, else "cpu"; "cuda" without a GPU is a ValueError."""
    import torch

    if device not in DEVICES:
        raise ValueError(f"device must be one of {DEVICES}, got {device!r}")
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda: torch sees no CUDA GPU here; use --device cpu or auto")
    return device


def file_sha256(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


class Reconstructor:
    """A depth-intermediation checkpoint loaded once (module docstring).

    weights: checkpoint path (a "pipeline" checkpoint of `pcfi train`). device: "auto", "cpu"
    or "cuda". batch_size: photos per forward pass. Raises training.checkpoint.CheckpointError
    (one line naming the file) for missing, truncated, foreign or mismatched checkpoints, and
    ValueError for an unusable device.
    """

    def __init__(self, weights: str | os.PathLike[str], device: str = "auto", batch_size: int = 16) -> None:
        from pc_from_image.training.checkpoint import CheckpointError, load_model

        if isinstance(batch_size, bool) or int(batch_size) != batch_size or batch_size < 1:
            raise ValueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
        self.device = resolve_device(device)
        self.weights = Path(weights)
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
        train = ckpt["config"].get("train", {}) if isinstance(ckpt["config"].get("train"), dict) else {}
        self.info = {
            "file": str(self.weights.resolve()),
            "sha256": file_sha256(self.weights),
            "stage": ckpt["stage"],
            "step": int(ckpt["step"]),
            "preset": train.get("preset"),
            "package_version": ckpt.get("package_version"),
            "input_size": self.preprocessing.input_size,
            "num_points": self.num_points,
        }

    def reconstruct(self, items: list[Prepared]) -> list[Result]:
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
        share = (time.perf_counter() - t0) / len(items)
        results = []
        for i, item in enumerate(items):
            v = valid[i]
            results.append(
                Result(
                    points=points[i],
                    partial=partial[i][v],
                    partial_colors=item.rgb.reshape(-1, 3)[v],
                    depth_rel=np.where(item.mask, depth[i], 0.0).astype(np.float32),
                    mask=item.mask.copy(),
                    center=CenterParams(*(float(c) for c in center[i])),
                    seconds=share,
                )
            )
        return results
