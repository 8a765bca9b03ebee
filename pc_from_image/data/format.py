"""On-disk format of a rendered data set (docs/data.md): one .npz per object + manifest.json.

    DIR/manifest.json                        seed, versions, config, counts, object list with splits
    DIR/objects/<category>/<category>-<index:05d>.npz

An object file is a zip of .npy members (readable with plain `np.load`, no pickle). It is written
with fixed zip timestamps (same config -> same bytes) to a temp file in the same folder and then
os.replace'd, so a file under its final name is always complete.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pc_from_image.data.config import SPLITS, SplitConfig
from pc_from_image.io.atomic import TEMP_MARKER, atomic_path
from pc_from_image.io.errors import InputFileError

FORMAT_NAME = "pcfi-synth"
FORMAT_VERSION = 1
MANIFEST_NAME = "manifest.json"
OBJECTS_DIR = "objects"
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)  # fixed member timestamps keep files byte-identical across runs


@dataclass
class ObjectRecord:
    """Everything stored for one object with V views of S x S pixels and N GT points.

    rgb (V, S, S, 3) uint8; depth (V, S, S) float32 camera z in object units, 0 off the mask;
    mask (V, S, S) bool; K (V, 4) float64 [fx, fy, cx, cy]; R (V, 3, 3) float64 and c (V, 3)
    float64 with X_cam = R @ X_canon + c; view_params (V, 4) float64 [azimuth_deg, elevation_deg,
    distance, fov_deg]; light (V, 3) float64 camera-frame light directions; backgrounds: V kinds;
    points (N, 3) float32 canonical surface samples in random order; point_parts (N,) int16.
    """

    object_id: str
    category: str
    index: int
    seed: int
    rgb: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    K: np.ndarray
    R: np.ndarray
    c: np.ndarray
    view_params: np.ndarray
    light: np.ndarray
    backgrounds: list[str]
    points: np.ndarray
    point_parts: np.ndarray
    part_names: list[str] = field(default_factory=list)
    variant: dict = field(default_factory=dict)

    def validate(self) -> None:
        """Raise ValueError unless shapes and dtypes match the documented layout."""
        if self.rgb.ndim != 4 or self.rgb.shape[-1] != 3 or self.rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be (V, S, S, 3) uint8, got {self.rgb.shape} {self.rgb.dtype}")
        v, h, w, _ = self.rgb.shape
        expect = {
            "depth": ((v, h, w), np.float32),
            "mask": ((v, h, w), np.bool_),
            "K": ((v, 4), np.float64),
            "R": ((v, 3, 3), np.float64),
            "c": ((v, 3), np.float64),
            "view_params": ((v, 4), np.float64),
            "light": ((v, 3), np.float64),
            "point_parts": ((len(self.points),), np.int16),
        }
        for name, (shape, dtype) in expect.items():
            arr = getattr(self, name)
            if arr.shape != shape or arr.dtype != dtype:
                raise ValueError(f"{name} must be {shape} {np.dtype(dtype)}, got {arr.shape} {arr.dtype}")
        if self.points.ndim != 2 or self.points.shape[1] != 3 or self.points.dtype != np.float32:
            raise ValueError(f"points must be (N, 3) float32, got {self.points.shape} {self.points.dtype}")
        if len(self.backgrounds) != v:
            raise ValueError(f"backgrounds must name one kind per view ({v}), got {len(self.backgrounds)}")

    @property
    def views(self) -> int:
        return int(self.rgb.shape[0])


def object_id(category: str, index: int) -> str:
    """'<category>-<index:05d>', e.g. 'chair-00042'."""
    if index < 0:
        raise ValueError(f"object index must be >= 0, got {index}")
    return f"{category}-{index:05d}"


def object_relpath(category: str, index: int) -> str:
    """Path of an object file relative to the data set root (POSIX separators)."""
    return f"{OBJECTS_DIR}/{category}/{object_id(category, index)}.npz"


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _npy_bytes(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    arr = np.asarray(arr)
    # not np.ascontiguousarray: it turns 0-d arrays (the JSON meta string) into 1-d ones
    np.lib.format.write_array(buf, arr if arr.flags.c_contiguous else arr.copy(order="C"), allow_pickle=False)
    return buf.getvalue()


def encode_object(rec: ObjectRecord, compress_level: int = 1) -> bytes:
    """The object file's bytes (deterministic): a zip of .npy members."""
    rec.validate()
    meta = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "object_id": rec.object_id,
        "category": rec.category,
        "index": int(rec.index),
        "seed": int(rec.seed),
        "mask_shape": list(rec.mask.shape),
        "backgrounds": list(rec.backgrounds),
        "part_names": list(rec.part_names),
        "variant": rec.variant,
    }
    members = {
        "meta": np.array(json.dumps(meta, sort_keys=True, default=_json_default)),
        "rgb": rec.rgb,
        "depth": rec.depth,
        "mask_bits": np.packbits(rec.mask, axis=-1),
        "K": rec.K,
        "R": rec.R,
        "c": rec.c,
        "view_params": rec.view_params,
        "light": rec.light,
        "points": rec.points,
        "point_parts": rec.point_parts,
    }
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=compress_level) as zf:
        for name, arr in members.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, _npy_bytes(arr), compresslevel=compress_level)
    return buf.getvalue()


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write `data` to `path` via a temp file in the same folder + os.replace (never a half file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def remove_stale_temps(root: Path) -> int:
    """Delete temp files an interrupted run left under root/objects; returns how many."""
    n = 0
    for tmp in Path(root, OBJECTS_DIR).glob(f"*/.*{TEMP_MARKER}.npz"):
        tmp.unlink(missing_ok=True)
        n += 1
    return n


def write_object(path: Path, rec: ObjectRecord, compress_level: int = 1) -> int:
    """Write one object file atomically; returns its size in bytes."""
    data = encode_object(rec, compress_level)
    atomic_write_bytes(path, data)
    return len(data)


class ObjectFileError(InputFileError):
    """An object file of a data set that is missing, truncated, corrupt or of another format version."""


_FIX_MISSING = "run the same `pcfi synth` / `pcfi render` command again (it renders missing objects), or restore the file"
_FIX_DAMAGED = "delete it and " + _FIX_MISSING
# What numpy, zipfile and zlib raise for a missing, cut-off or overwritten archive or member.
_DAMAGED = (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, zlib.error)


def read_object(path: Path) -> ObjectRecord:
    """Load an object file written by write_object (no pickle is ever loaded).

    ObjectFileError (one line: the file, the reason, the fix) when the file is missing, truncated,
    corrupt or of another format version: training and evaluation end on it without a traceback.
    """
    path = Path(path)
    try:
        return _read_object(path)
    except ObjectFileError:
        raise
    except FileNotFoundError:
        raise ObjectFileError(path, "no such object file (the data set's manifest lists it)", _FIX_MISSING) from None
    except _DAMAGED as exc:
        lines = str(exc).strip().splitlines()
        name = "zlib.error" if isinstance(exc, zlib.error) else type(exc).__name__
        detail = name + (f": {lines[0][:120]}" if lines else "")
        if "allow_pickle" in str(exc):  # numpy's advice to unpickle does not apply: the bytes are no .npz at all
            detail = "not an .npz archive of arrays"
        raise ObjectFileError(path, f"not a readable object file (truncated or corrupt: {detail})", _FIX_DAMAGED) from None


def _read_object(path: Path) -> ObjectRecord:
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"][()]))
        if meta.get("format") != FORMAT_NAME or meta.get("format_version") != FORMAT_VERSION:
            raise ObjectFileError(
                path,
                f"format {meta.get('format')!r} v{meta.get('format_version')} is not {FORMAT_NAME} v{FORMAT_VERSION}",
                "re-render it with this version of pcfi synth",
            )
        mask_shape = tuple(meta["mask_shape"])
        mask = np.unpackbits(z["mask_bits"], axis=-1, count=mask_shape[-1]).astype(bool)
        return ObjectRecord(
            object_id=meta["object_id"],
            category=meta["category"],
            index=int(meta["index"]),
            seed=int(meta["seed"]),
            rgb=z["rgb"],
            depth=z["depth"],
            mask=mask,
            K=z["K"],
            R=z["R"],
            c=z["c"],
            view_params=z["view_params"],
            light=z["light"],
            backgrounds=list(meta["backgrounds"]),
            points=z["points"],
            point_parts=z["point_parts"],
            part_names=list(meta["part_names"]),
            variant=meta["variant"],
        )


def hash_unit(seed: int, oid: str) -> float:
    """A uniform number in [0, 1) from sha256(seed, object id): stable across runs and machines."""
    digest = hashlib.sha256(f"{int(seed)}/{oid}".encode()).digest()
    return int.from_bytes(digest[:8], "big") / 2.0**64


def assign_splits(objects: list[tuple[str, int]], seed: int, cfg: SplitConfig) -> dict[str, str]:
    """Split name for every (category, index): whole objects only, never views.

    rule "hash": train if u < train, val if u < train + val, else test, u = hash_unit(seed, id)
    (cfg.seed in place of seed when it is set); an object keeps its split when more objects are added. rule "sorted": per category, objects
    sorted by index, the first round(train * n) train, the next round(val * n) val, the rest test.
    """
    out: dict[str, str] = {}
    if cfg.seed is not None:
        seed = cfg.seed
    if cfg.rule == "hash":
        for cat, idx in objects:
            oid = object_id(cat, idx)
            u = hash_unit(seed, oid)
            out[oid] = "train" if u < cfg.train else ("val" if u < cfg.train + cfg.val else "test")
        return out
    by_cat: dict[str, list[int]] = {}
    for cat, idx in objects:
        by_cat.setdefault(cat, []).append(idx)
    for cat, indices in by_cat.items():
        indices = sorted(set(indices))
        n = len(indices)
        n_train = int(round(cfg.train * n))
        n_val = min(n - n_train, int(round(cfg.val * n)))
        for rank, idx in enumerate(indices):
            out[object_id(cat, idx)] = "train" if rank < n_train else ("val" if rank < n_train + n_val else "test")
    return out


def relabel_objects(manifest: dict, labels: dict[tuple[str, int], dict], source: dict) -> dict:
    """Rewrite a data.synth manifest for objects that come from somewhere else (ShapeNet, a mesh library).

    labels: (category, index) -> {"split": ..., other fields copied into the object entry}.
    Objects without a label are dropped (a file whose index names no model); splits, counts and
    the `source` block are rebuilt.
    """
    categories = list(manifest["categories"])
    per_category = {c: {s: 0 for s in SPLITS} for c in categories}
    manifest["objects"] = [e for e in manifest["objects"] if (e["category"], e["index"]) in labels]
    for entry in manifest["objects"]:
        entry.update(labels[(entry["category"], entry["index"])])
        per_category[entry["category"]][entry["split"]] += 1
    manifest["counts"]["objects"] = len(manifest["objects"])
    manifest["counts"]["views"] = len(manifest["objects"]) * int(manifest["views_per_object"])
    manifest["counts"]["bytes"] = sum(int(e["bytes"]) for e in manifest["objects"])
    manifest["counts"]["per_category"] = per_category
    manifest["counts"]["per_split"] = {s: sum(per_category[c][s] for c in categories) for s in SPLITS}
    manifest["splits"] = {s: [e["id"] for e in manifest["objects"] if e["split"] == s] for s in SPLITS}
    manifest["source"] = source
    return manifest


def write_manifest(root: Path, manifest: dict) -> None:
    """Write DIR/manifest.json atomically."""
    text = json.dumps(manifest, indent=1, sort_keys=True, default=_json_default) + "\n"
    atomic_write_bytes(Path(root, MANIFEST_NAME), text.encode())


def read_manifest(root: Path) -> dict:
    """Load and check DIR/manifest.json."""
    path = Path(root, MANIFEST_NAME)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no manifest; is {root} a data set written by `pcfi synth`?")
    manifest = json.loads(path.read_text())
    if manifest.get("format") != FORMAT_NAME or manifest.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"{path}: format {manifest.get('format')!r} v{manifest.get('format_version')} is not {FORMAT_NAME} v{FORMAT_VERSION}"
        )
    for split in manifest.get("splits", {}):
        if split not in SPLITS:
            raise ValueError(f"{path}: unknown split {split!r}")
    return manifest
