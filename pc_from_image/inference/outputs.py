"""What `pcfi reconstruct` writes per photo, and the names it writes them under.

For an output stem X (from the photo's path relative to its input root, see ``safe_stem``):

    X.ply | X.obj | X.npz | X.glb  the completed cloud, coloured (one file per --format: X + the
                                 format's suffix, io.cloud_formats.output_formats())
    X.partial.ply ...            the visible surface back-projected from the predicted depth (crop colours)
    X.depth.png                  16-bit z-depth of the S x S crop in object units (io.depth encoding)
    X.depth_full.png             the same depth at the upright photo's size, aligned with it
    X.mask.png                   with save_mask: the mask used, at the upright photo's size
    X.depth_preview.png          colour-mapped depth, for people
    X.preview.png                the input crop and the cloud from three viewpoints (io.preview)
    X.json                       sidecar: intrinsics and their source, crop box, frame, colours, timings, weights

Every file is written atomically; the sidecar is written last, so its presence means the photo
is complete (``--skip-existing``). If any write fails, the files already written for that photo
are removed again.
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass
from pathlib import Path, PurePath, PurePosixPath

import numpy as np

from pc_from_image import __version__
from pc_from_image.geometry.crop import DEFAULT_CROP_MARGIN
from pc_from_image.inference.resample import METHODS, resample_indices
from pc_from_image.inference.result import Result
from pc_from_image.io.cloud_formats import CLOUD_FORMATS, output_formats
from pc_from_image.preprocess.prepare import Prepared

FRAMES = ("object", "camera")
SIDECAR_VERSION = 1
_ODD = re.compile(r"[^\w .,+=@()\[\]-]")  # \w is Unicode-aware: letters of any script stay
_MAX_PART = 120

FRAME_DOC = {
    "object": "view object frame: camera axes (x right, y down, z forward), origin at the predicted bounding-sphere "
    "centre, unit = the object's bounding-sphere radius",
    "camera": "camera frame of the input photo: OpenCV axes, origin at the camera centre, in units of the object's "
    "bounding-sphere radius (a single photo fixes shape and placement only up to this scale: multiply by the true "
    "radius for metric coordinates)",
}


class OutputWriteError(Exception):
    """An output file could not be written; str() is one line naming the file."""


@dataclass(frozen=True)
class OutputOptions:
    """What to write for each photo."""

    formats: tuple[str, ...] = ("ply",)  # cloud formats, any of io.cloud_formats.output_formats()
    frame: str = "object"  # "object" (view object frame) or "camera" (the photo's camera frame)
    points: int | None = None  # resample the completed cloud to this many points (None = as predicted)
    sampling: str = "fps"  # "fps" (farthest point) or "random"
    seed: int | None = None  # fps: None = start farthest from the centroid; random: None = seed 0
    preview_size: int = 256  # side of each preview panel in pixels
    fsync: bool = False  # flush every output to disk before its rename (survives a power loss; ~12 ms more per photo)
    save_mask: bool = False  # also write X.mask.png: the mask used, at the upright photo's size

    def __post_init__(self) -> None:
        offered = output_formats()
        known = ", ".join(offered)
        if not self.formats:
            raise ValueError(f"--format: give at least one cloud format; formats: {known}")
        unknown = [f for f in self.formats if f not in offered]
        if unknown:
            raise ValueError(f"--format: unknown format {unknown[0]!r}; formats: {known} (comma-separated, e.g. --format ply,glb)")
        twice = sorted({f for f in self.formats if self.formats.count(f) > 1})
        if twice:
            raise ValueError(f"--format: {twice[0]!r} is listed twice; list each format once")
        if self.frame not in FRAMES:
            raise ValueError(f"frame must be one of {FRAMES}, got {self.frame!r}")
        if self.points is not None and (isinstance(self.points, bool) or int(self.points) != self.points or self.points < 1):
            raise ValueError(f"points must be a positive integer, got {self.points!r}")
        if self.sampling not in METHODS:
            raise ValueError(f"sampling must be one of {METHODS}, got {self.sampling!r}")
        if self.preview_size < 32:
            raise ValueError(f"preview_size must be >= 32, got {self.preview_size}")


def safe_part(name: str, keep_dots: bool = True) -> str:
    """One path component made harmless: odd characters -> '_', no leading dot, never '' / '.' / '..'.

    keep_dots False also turns '.' into '_' (file stems: no suffix of one output can mimic another's).
    """
    text = _ODD.sub("_", "".join(ch if ch.isprintable() else "_" for ch in str(name)))
    if not keep_dots:
        text = text.replace(".", "_")
    text = text.strip()
    if text.startswith("."):
        text = "_" + text[1:]
    text = text[:_MAX_PART].strip()
    return text or "_"


def safe_stem(rel: PurePath | str) -> PurePosixPath:
    """The output stem (relative, inside the output folder) for a photo at rel (relative to its root).

    Anchors, '.', '..' and empty components are dropped; every component goes through safe_part;
    the file's suffix is dropped and the remaining dots of its stem become '_'.
    """
    rel = PurePath(rel)
    parts = [p for p in rel.parts if p not in ("", ".", "..") and p != rel.anchor and "/" not in p and "\\" not in p]
    if not parts:
        return PurePosixPath("_")
    *dirs, name = parts
    stem = PurePath(name).stem if PurePath(name).suffix else name
    return PurePosixPath(*[safe_part(d) for d in dirs], safe_part(stem, keep_dots=False))


def output_paths(out_dir: Path, stem: PurePosixPath, formats: tuple[str, ...], save_mask: bool = False) -> dict[str, Path | dict[str, Path]]:
    """{"cloud": {fmt: path}, "partial": {fmt: path}, "depth", "depth_full", "depth_preview", "preview",
    ["mask",] "sidecar"} (the sidecar last: it is written last)."""
    base = Path(out_dir) / Path(*stem.parts)
    name = base.name
    d = base.parent
    paths: dict[str, Path | dict[str, Path]] = {
        "cloud": {f: d / f"{name}{CLOUD_FORMATS[f].suffix}" for f in formats},
        "partial": {f: d / f"{name}.partial{CLOUD_FORMATS[f].suffix}" for f in formats},
        "depth": d / f"{name}.depth.png",
        "depth_full": d / f"{name}.depth_full.png",
        "depth_preview": d / f"{name}.depth_preview.png",
        "preview": d / f"{name}.preview.png",
    }
    if save_mask:
        paths["mask"] = d / f"{name}.mask.png"
    paths["sidecar"] = d / f"{name}.json"
    return paths


def all_paths(paths: dict) -> list[Path]:
    out: list[Path] = []
    for value in paths.values():
        out.extend(value.values() if isinstance(value, dict) else [value])
    return out


def is_complete(out_dir: Path, stem: PurePosixPath, formats: tuple[str, ...], save_mask: bool = False) -> bool:
    """Every output of this stem exists (the sidecar last of all)."""
    return all(p.is_file() for p in all_paths(output_paths(out_dir, stem, formats, save_mask)))


def _inside(path: Path, root: Path) -> None:
    try:
        path.resolve().relative_to(root.resolve())
    except ValueError:
        raise OutputWriteError(f"{path}: refusing to write outside the output folder {root}") from None


def write_outputs(
    out_dir: Path,
    stem: PurePosixPath,
    prepared: Prepared,
    result: Result,
    options: OutputOptions,
    weights: dict,
    device: str,
    input_label: str | None = None,
) -> dict:
    """Write every output of one photo (module docstring); returns the sidecar dict.

    weights: Reconstructor.info. Raises OutputWriteError (files of this photo removed again) or
    ValueError for --points larger than the predicted cloud.
    """
    from pc_from_image.io.atomic import atomic_write_text, durability

    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    paths = output_paths(out_dir, stem, options.formats, options.save_mask)
    for p in all_paths(paths):
        _inside(p, out_dir)

    full, partial = result.in_frame(options.frame)
    colors = result.colors
    resample = "none"
    if options.points is not None:
        if options.points > len(full):
            raise ValueError(f"--points {options.points} exceeds the {len(full)} points the model predicts; choose N <= {len(full)}")
        keep = resample_indices(result.points, options.points, options.sampling, options.seed)
        full, colors = full[keep], colors[keep]
        resample = options.sampling
    offset = result.center
    depth = result.camera_depth()

    written: list[Path] = []

    def _track(p: Path) -> None:
        written.append(p)

    try:
        with durability(options.fsync):
            _write_files(paths, options, prepared, result, full, colors, partial, depth, _track)
            seconds_write = time.perf_counter() - t0
            sidecar = _sidecar(prepared, result, options, weights, device, paths, out_dir, resample, offset, full, partial, seconds_write, input_label)
            _track(atomic_write_text(paths["sidecar"], json.dumps(sidecar, indent=2, ensure_ascii=False, allow_nan=False) + "\n"))
    except BaseException as exc:
        for p in written:
            p.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            target = exc.filename or paths["sidecar"].parent
            raise OutputWriteError(f"{target}: cannot write ({exc.strerror or exc}); check --out is a writable folder") from None
        raise
    return sidecar


def _write_files(paths: dict, options: OutputOptions, prepared: Prepared, result: Result, full, colors, partial, depth, track) -> None:
    """The clouds, the depth PNGs, the mask and the preview of one photo; track(path) after each file."""
    from pc_from_image.io.clouds import save_cloud
    from pc_from_image.io.depth import save_depth_png, save_depth_preview
    from pc_from_image.io.images import save_mask_png
    from pc_from_image.io.preview import save_preview

    paths["sidecar"].parent.mkdir(parents=True, exist_ok=True)
    for fmt, p in paths["cloud"].items():
        track(save_cloud(p, full, colors, format=fmt))
    for fmt, p in paths["partial"].items():
        track(save_cloud(p, partial, result.partial_colors, format=fmt))
    track(save_depth_png(paths["depth"], depth, result.mask))
    photo_depth = result.depth
    track(save_depth_png(paths["depth_full"], photo_depth, photo_depth > 0))
    track(save_depth_preview(paths["depth_preview"], depth, result.mask))
    if "mask" in paths:
        track(save_mask_png(paths["mask"], prepared.photo_mask()))
    inset = prepared.rgb.copy()
    inset[~prepared.mask] = (inset[~prepared.mask] * 0.35).astype(np.uint8)
    track(save_preview(paths["preview"], full, colors, inset=inset, size=options.preview_size))


def _rel(p: Path, root: Path) -> str:
    return p.relative_to(root).as_posix()


def _sidecar(prepared, result, options, weights, device, paths, out_dir, resample, offset, full, partial, seconds_write, input_label) -> dict:
    info = prepared.info
    center_full = result.center_params.to_image(prepared.K, prepared.K_full)
    return {
        "format": "pcfi-reconstruction",
        "format_version": SIDECAR_VERSION,
        "package_version": __version__,
        "input": {
            "image": input_label or str(prepared.path),
            "format": info.format,
            "mode": info.mode,
            "stored_size": list(info.stored_size),
            "exif_orientation": info.orientation,
            "size": list(info.size),
            "decoded_at_scale": f"1/{prepared.working_scale}",
        },
        "mask": {
            "source": prepared.mask_source,
            "file": None if prepared.mask_file is None else str(prepared.mask_file),
            "rule": prepared.mask_rule,
            "bbox": list(prepared.mask_bbox),
            "crop_pixels": int(prepared.mask.sum()),
        },
        "intrinsics": {
            "focal_px": prepared.focal.focal_px,
            "focal_source": prepared.focal.source,
            "image": prepared.K_full.to_dict(),
            "crop": prepared.K.to_dict(),
            "convention": "pixels of the image they belong to; pixel (u, v) has its centre at (u + 0.5, v + 0.5)",
        },
        "crop": {
            "box": list(prepared.crop_box),
            "box_convention": "(x0, y0, size): square [x0, x0 + size) x [y0, y0 + size) of the upright photo, may leave it (black padding)",
            "margin": prepared.margin,
            "default_margin": DEFAULT_CROP_MARGIN,
            "input_size": int(prepared.mask.shape[0]),
        },
        "center": {
            "crop_uv": [result.center_params.u_c, result.center_params.v_c],
            "image_uv": [center_full.u_c, center_full.v_c],
            "z_c": result.center_params.z_c,
            "camera_position": [float(v) for v in offset],
            "units": "object radius",
        },
        "frame": options.frame,
        "frame_description": FRAME_DOC[options.frame],
        "points": {
            "count": int(len(full)),
            "predicted": int(len(result.points)),
            "resample": resample,
            "seed": options.seed,
            "partial_count": int(len(partial)),
        },
        "colors": {
            "rule": "visible points (projecting into the mask, at most depth_tolerance behind the predicted depth there) take "
            "their crop pixel's colour; hidden points the colour of the nearest partial-cloud point",
            "depth_tolerance": result.color_rule.depth_tolerance,
            "visible_points": int(result.visible.sum()),
        },
        "depth": {
            "encoding": "z-depth in object units (camera z / radius) = z_c + depth_rel; 0 = background",
            "grid": "depth: the S x S crop (intrinsics.crop); depth_full: the upright photo (intrinsics.image), "
            "the crop depth resampled bilinearly inside the photo's mask",
        },
        "outputs": {
            key: ({f: _rel(p, out_dir) for f, p in value.items()} if isinstance(value, dict) else _rel(value, out_dir))
            for key, value in paths.items()
        },
        "weights": dict(weights),
        "device": device,
        "timings_s": {
            "prepare": round(prepared.seconds, 6),
            "inference": round(result.seconds, 6),
            "write": round(seconds_write, 6),
        },
        "warnings": list(prepared.warnings),
    }
