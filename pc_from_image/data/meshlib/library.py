"""`pcfi meshes import`: Debian packages -> a mesh library of normalised, textured models.

    DIR/manifest.json          format, sources (package, .deb, licence), models, duplicates, LOD
                               variants, skipped models (one reason each), counts
    DIR/meshes/<id>.glb        one model: +y up, front +z, exact minimum bounding ball = unit sphere
    DIR/cache/                 downloaded .deb files and their unpacked trees (apt-get + dpkg -x)

Resumable: a model whose GLB is listed in the manifest and present is not converted again; the
manifest is rewritten (atomically) every `checkpoint_every` models and at the end, and GLBs
appear under their final name only when complete. A model that fails is skipped with one line
(source file + reason); the import goes on.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from pc_from_image.data.format import atomic_write_bytes
from pc_from_image.data.meshlib.assimp import Assimp, find_assimp
from pc_from_image.data.meshlib.categories import SHAPENET_CATEGORIES
from pc_from_image.data.meshlib.packages import ASSIMP_PACKAGES, SOURCE_PACKAGES, PackageTree, PackageUnavailable, locate_package
from pc_from_image.data.meshlib.sources import SOURCES, ModelCandidate, flightgear_candidates, sweethome3d_candidates, torcs_candidates
from pc_from_image.data.meshlib.textured import geometry_digest, glb_bytes, load_geometries, normalise, share_materials, shrink_textures, turn

LIBRARY_FORMAT = "pcfi-meshlib"
LIBRARY_VERSION = 1
MANIFEST_NAME = "manifest.json"
MESHES_DIR = "meshes"
CACHE_DIR = "cache"


@dataclass(frozen=True)
class ImportConfig:
    """What `pcfi meshes import` converts and how."""

    sources: tuple[str, ...] = SOURCES  # source packages to import, of sweethome3d, torcs, flightgear
    limit: int | None = None  # at most this many models per source (quick looks, tests); None = all
    max_texture_size: int = 512  # textures are downscaled to this longer side (pixels)
    min_faces: int = 12  # models with fewer triangles are skipped (placeholders, flat signs)
    checkpoint_every: int = 25  # rewrite the manifest after this many new models

    def __post_init__(self) -> None:
        unknown = [s for s in self.sources if s not in SOURCES]
        if unknown or not self.sources:
            raise ValueError(f"sources must be a non-empty subset of {', '.join(SOURCES)}, got {', '.join(self.sources) or 'none'}")
        if self.limit is not None and self.limit < 1:
            raise ValueError(f"limit must be >= 1 or None, got {self.limit}")
        if self.max_texture_size < 1 or self.min_faces < 1 or self.checkpoint_every < 1:
            raise ValueError("max_texture_size, min_faces and checkpoint_every must be >= 1")


@dataclass
class ImportSummary:
    """What one import_library call did."""

    root: Path
    planned: int = 0  # candidates after --limit
    converted: int = 0
    resumed: int = 0  # already in the library
    duplicates: int = 0  # identical to a model already kept
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (origin, reason)
    seconds: float = 0.0
    counts: dict = field(default_factory=dict)  # source -> category -> models


def _read_manifest(root: Path) -> dict | None:
    path = root / MANIFEST_NAME
    if not path.is_file():
        return None
    manifest = json.loads(path.read_text())
    if manifest.get("format") != LIBRARY_FORMAT:
        raise ValueError(f"{path}: not a mesh library (format {manifest.get('format')!r}); use a new --out folder")
    return manifest


def read_library(root: str | Path) -> dict:
    """The manifest of a finished (or partial) mesh library at root."""
    manifest = _read_manifest(Path(root))
    if manifest is None:
        raise FileNotFoundError(f"{Path(root) / MANIFEST_NAME}: no mesh library here; make one with `pcfi meshes import --out {root}`")
    return manifest


def _counts(models: list[dict]) -> dict:
    out: dict[str, dict[str, int]] = {}
    for m in models:
        key = m["category"] if m["category"] in SHAPENET_CATEGORIES else "other"
        out.setdefault(m["source"], {}).setdefault(key, 0)
        out[m["source"]][key] += 1
    return {s: dict(sorted(c.items())) for s, c in sorted(out.items())}


def _write(root: Path, state: dict) -> None:
    state["models"].sort(key=lambda m: m["id"])
    state["counts"] = _counts(state["models"])
    state["counts_total"] = len(state["models"])
    atomic_write_bytes(root / MANIFEST_NAME, (json.dumps(state, indent=1, sort_keys=True) + "\n").encode())


def _candidates(trees: dict[str, PackageTree], cfg: ImportConfig) -> tuple[list[ModelCandidate], list[str]]:
    out: list[ModelCandidate] = []
    lods: list[str] = []
    for source in cfg.sources:
        tree = trees[source]
        if source == "sweethome3d":
            found = sweethome3d_candidates(tree)
        elif source == "torcs":
            found, lod = torcs_candidates(tree)
            lods.extend(lod)
        else:
            found = flightgear_candidates(tree)
        seen: set[str] = set()
        unique = []
        for c in found:  # two catalog entries naming one model file are one model
            if c.model_id not in seen:
                seen.add(c.model_id)
                unique.append(c)
        out.extend(unique[: cfg.limit] if cfg.limit else unique)
    return out, lods


def _catalog_fields(cand: ModelCandidate, tree_root: Path) -> dict:
    """The manifest fields that come from the package and the rules, not from the conversion."""
    return {
        "id": cand.model_id,
        "source": cand.source,
        "package": cand.package,
        "library": cand.library,
        "name": cand.name,
        "catalog_category": cand.catalog_category,
        "creator": cand.creator,
        "licence": cand.licence,
        "category": cand.category,
        "origin": cand.origin.replace(str(tree_root), "").lstrip("/"),
    }


def convert_model(cand: ModelCandidate, assimp: Assimp | None, cfg: ImportConfig, work: Path) -> tuple[bytes, dict]:
    """One candidate -> (GLB bytes, manifest fields). ValueError with the reason when it cannot be used."""
    obj = cand.prepare(work, assimp)
    geoms = load_geometries(obj)
    faces = sum(len(g.faces) for g in geoms)
    if faces < cfg.min_faces:
        raise ValueError(f"{cand.origin}: only {faces} triangles (min_faces {cfg.min_faces})")
    share_materials(geoms)
    turn(geoms, np.array(cand.rotation))
    centre, radius = normalise(geoms)
    shrink_textures(geoms, cfg.max_texture_size)
    digest = geometry_digest(geoms)
    data = glb_bytes(geoms)
    textured = sum(1 for g in geoms if getattr(getattr(g.visual, "material", None), "baseColorTexture", None) is not None
                   or getattr(getattr(g.visual, "material", None), "image", None) is not None)
    fields = {
        "triangles": int(faces),
        "parts": len(geoms),
        "textured_parts": int(textured),
        "geometry_digest": digest,
        "normalisation": {"centre": [float(x) for x in centre], "radius": radius},
    }
    return data, fields


def import_library(
    out: str | Path,
    cfg: ImportConfig = ImportConfig(),
    sources_from: list[Path] | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    log: Callable[[str], None] = print,
) -> ImportSummary:
    """Build or extend the mesh library at `out` (see the module docstring).

    sources_from (--from): .deb files / unpacked trees to use instead of the cache + apt-get.
    Raises PackageUnavailable (one line with the fix) when a package can be neither found nor fetched.
    """
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    cache = root / CACHE_DIR
    t0 = time.perf_counter()
    trees = {s: locate_package(SOURCE_PACKAGES[s], cache, sources_from) for s in cfg.sources}
    assimp = None
    if any(s in cfg.sources for s in ("torcs", "flightgear")):
        assimp = find_assimp()
        if assimp is None:
            roots = []
            for name in ASSIMP_PACKAGES:
                try:
                    roots.append(locate_package(name, cache, sources_from).root)
                except PackageUnavailable:
                    if name == ASSIMP_PACKAGES[0]:
                        raise
                    # the libraries may be installed system-wide; assimp itself says if not
            assimp = find_assimp(roots)
    old = _read_manifest(root) or {}
    state = {
        "format": LIBRARY_FORMAT,
        "format_version": LIBRARY_VERSION,
        "status": "running",
        "config": asdict(cfg),
        "sources": {**old.get("sources", {}), **{
            s: {"package": t.name, "deb": t.deb.name if t.deb else None,
                "copyright": str(t.copyright_file.relative_to(t.root))}
            for s, t in trees.items()
        }},
        "models": list(old.get("models", [])),
        "duplicates": list(old.get("duplicates", [])),
        "lod_variants": [],
        "skipped": [],
    }
    candidates, lods = _candidates(trees, cfg)
    state["lod_variants"] = sorted(str(Path(p).name) for p in lods)
    kept = {m["id"]: m for m in state["models"] if (root / m["file"]).is_file()}
    if cfg.limit is None:
        # a full run of a source drops the models its rules no longer offer (e.g. a part now skipped)
        offered = {c.model_id for c in candidates}
        for mid, m in list(kept.items()):
            if m["source"] in cfg.sources and mid not in offered:
                log(f"dropped {mid}: no longer a model of {m['source']}")
                (root / m["file"]).unlink(missing_ok=True)
                del kept[mid]
        # duplicates of other sources are re-found (and re-converted once) when those run again
        state["duplicates"] = [d for d in state["duplicates"] if d["id"] in offered]
    state["models"] = list(kept.values())
    digests = {m["geometry_digest"]: m["id"] for m in state["models"]}
    duplicate_ids = {d["id"] for d in state["duplicates"]}
    summary = ImportSummary(root, planned=len(candidates))
    (root / MESHES_DIR).mkdir(exist_ok=True)
    since_checkpoint = 0
    for n, cand in enumerate(candidates, 1):
        if cand.model_id in kept or cand.model_id in duplicate_ids:
            if cand.model_id in kept:  # the catalog-derived fields follow the current rules (category map)
                kept[cand.model_id].update(_catalog_fields(cand, trees[cand.source].root))
            summary.resumed += 1
            if progress:
                progress(n, len(candidates), cand.model_id)
            continue
        work = Path(tempfile.mkdtemp(prefix="pcfi-meshes-"))
        try:
            data, fields = convert_model(cand, assimp, cfg, work)
        except Exception as exc:  # noqa: BLE001 - one broken model never stops the import
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            if cand.origin not in reason:
                reason = f"{cand.origin}: {type(exc).__name__}: {reason}"
            log(f"skipped {cand.model_id}: {reason}")
            state["skipped"].append({"id": cand.model_id, "origin": cand.origin, "reason": reason})
            summary.skipped.append((cand.origin, reason))
            continue
        finally:
            shutil.rmtree(work, ignore_errors=True)
        entry = {**_catalog_fields(cand, trees[cand.source].root), **fields}
        if fields["geometry_digest"] in digests:
            entry["duplicate_of"] = digests[fields["geometry_digest"]]
            state["duplicates"].append({k: entry[k] for k in ("id", "origin", "duplicate_of")})
            summary.duplicates += 1
        else:
            rel = f"{MESHES_DIR}/{cand.model_id}.glb"
            atomic_write_bytes(root / rel, data)
            entry["file"] = rel
            entry["bytes"] = len(data)
            entry["sha256"] = hashlib.sha256(data).hexdigest()
            state["models"].append(entry)
            digests[fields["geometry_digest"]] = cand.model_id
            summary.converted += 1
        since_checkpoint += 1
        if since_checkpoint >= cfg.checkpoint_every:
            _write(root, state)
            since_checkpoint = 0
        if progress:
            progress(n, len(candidates), cand.model_id)
    state["status"] = "complete" if not state["skipped"] else "complete-with-skips"
    _write(root, state)
    summary.seconds = time.perf_counter() - t0
    summary.counts = state["counts"]
    return summary
