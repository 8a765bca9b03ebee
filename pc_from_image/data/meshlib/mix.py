"""A data set mixing two rendered sets (procedural + real) in a stated ratio per category.

The mix is only a manifest (DIR/manifest.json in the `pcfi synth` format): its object entries
point at the two sets' object files by relative path, so nothing is copied and SynthDataset,
training and evaluation read it like any rendered folder. Per category and split, with r real
and p procedural objects available and real share s: all r real objects and round(r (1 - s) / s)
procedural ones are taken, or, when that many procedural objects are missing, all p procedural
and round(p s / (1 - s)) real ones; the objects taken are the first by the seeded hash of their
id within its set (ties, the same id in two sets, by prefix), so a larger set extends a smaller mix. Objects keep the split their own set gave them (so a
real model is still in one split only). A category and split that only one set has objects of
is taken whole from that set (no ratio can be met, and val / test stay non-empty; the manifest's
mix block shows the counts).

Each side may be several sets (e.g. the same mesh library rendered with two --seed values for
more views of every model): their objects pool per category and split, the second set's ids are
prefixed "real2:" (the first's "real:"), and a model found in two sets must be in the same split
in both (render with the same --split-seed), so no view of a test model reaches train.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from pc_from_image.data.config import SPLITS
from pc_from_image.data.format import FORMAT_NAME, FORMAT_VERSION, hash_unit, read_manifest, write_manifest

TAGS = ("synth", "real")


@dataclass(frozen=True)
class MixConfig:
    """How two rendered sets are mixed."""

    real_share: float = 0.5  # fraction of each category's objects (per split) that come from the real set
    seed: int = 0  # orders the objects picked from each set (hash of seed and object id)

    def __post_init__(self) -> None:
        if not 0.0 <= self.real_share <= 1.0:
            raise ValueError(f"real_share must be in [0, 1], got {self.real_share}")


def _take_counts(n_real: int, n_synth: int, share: float) -> tuple[int, int]:
    """(real, synth) objects to take from what is available for one category and split."""
    if n_real == 0 or n_synth == 0:
        return n_real, n_synth  # one set only: no ratio to meet
    if share >= 1.0:
        return n_real, 0
    if share <= 0.0:
        return 0, n_synth
    want_synth = round(n_real * (1.0 - share) / share)
    if want_synth <= n_synth:
        return n_real, want_synth
    return min(n_real, round(n_synth * share / (1.0 - share))), n_synth


def _tagged_roots(tag: str, roots: str | Path | Sequence[str | Path]) -> list[tuple[str, Path]]:
    """[(id prefix, root)] of one side: "real", "real2", ... in the order given."""
    paths = [roots] if isinstance(roots, (str, Path)) else list(roots)
    if not paths:
        raise ValueError(f"no {tag} set given")
    return [(tag if k == 0 else f"{tag}{k + 1}", Path(p)) for k, p in enumerate(paths)]


def _check_model_splits(manifests: dict[str, dict], roots: dict[str, Path]) -> None:
    """Refuse sets that put one library model in two splits (views of a test model in train)."""
    seen: dict[str, tuple[str, str]] = {}
    for prefix, manifest in manifests.items():
        for entry in manifest["objects"]:
            model = entry.get("model_id")
            if model is None:
                continue
            key = f"{entry.get('model_source', '')}/{model}"
            if key in seen and seen[key][0] != entry["split"]:
                split, other = seen[key]
                raise ValueError(
                    f"model {model} is in {split} in {roots[other]} but in {entry['split']} in {roots[prefix]}; "
                    f"render the second set with --split-seed {manifests[other]['seed']}"
                )
            seen.setdefault(key, (entry["split"], prefix))


def mix_datasets(
    synth: str | Path | Sequence[str | Path],
    real: str | Path | Sequence[str | Path],
    out: str | Path,
    cfg: MixConfig = MixConfig(),
) -> dict:
    """Write out/manifest.json mixing procedural and real rendered sets; returns the manifest.

    synth / real: one folder or several. All sets must have the same image size and views per
    object; gt_points is the smallest.
    """
    sides = {tag: _tagged_roots(tag, r) for tag, r in (("synth", synth), ("real", real))}
    roots = {prefix: root for side in sides.values() for prefix, root in side}
    tag_of = {prefix: tag for tag, side in sides.items() for prefix, _ in side}
    manifests = {prefix: read_manifest(root) for prefix, root in roots.items()}
    out = Path(out)
    if out.resolve() in {root.resolve() for root in roots.values()}:
        raise ValueError(f"{out}: the mix must go to its own folder, not into one of its sources")
    first = next(iter(roots))
    for key in ("size", "views_per_object"):
        for prefix in roots:
            a, b = manifests[first][key], manifests[prefix][key]
            if a != b:
                raise ValueError(f"{key} differs: {roots[first]} has {a}, {roots[prefix]} has {b}; render all with the same --size/--views")
    _check_model_splits(manifests, roots)
    names: list[str] = []
    categories: list[str] = []
    for manifest in manifests.values():
        names += [c for c in manifest["category_names"] if c not in names]
        categories += [c for c in manifest["categories"] if c not in categories]
    pools: dict[tuple[str, str, str], list[tuple[str, dict, str]]] = {}
    for prefix, manifest in manifests.items():
        for entry in manifest["objects"]:
            pools.setdefault((tag_of[prefix], entry["category"], entry["split"]), []).append((f"{prefix}:{entry['id']}", entry, prefix))
    out.mkdir(parents=True, exist_ok=True)
    objects = []
    per_category = {c: {s: 0 for s in SPLITS} for c in categories}
    by_source = {c: {tag: 0 for tag in TAGS} for c in categories}
    for category in categories:
        for split in SPLITS:
            avail = {tag: sorted(pools.get((tag, category, split), []), key=lambda item: (hash_unit(cfg.seed, item[1]["id"]), item[0])) for tag in TAGS}
            n_real, n_synth = _take_counts(len(avail["real"]), len(avail["synth"]), cfg.real_share)
            for tag, n in (("synth", n_synth), ("real", n_real)):
                for oid, entry, prefix in avail[tag][:n]:
                    rel = os.path.relpath(roots[prefix].resolve() / entry["file"], out.resolve())
                    objects.append({**entry, "id": oid, "file": Path(rel).as_posix(), "mix_source": tag})
                    per_category[category][split] += 1
                    by_source[category][tag] += 1
    objects.sort(key=lambda e: (categories.index(e["category"]), e["id"]))
    views = int(manifests[first]["views_per_object"])
    manifest = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "status": "complete",
        "seed": cfg.seed,
        "size": int(manifests[first]["size"]),
        "views_per_object": views,
        "gt_points": min(int(m["gt_points"]) for m in manifests.values()),
        "category_names": names,
        "categories": [c for c in categories if sum(per_category[c].values())],
        "counts": {
            "objects": len(objects),
            "views": len(objects) * views,
            "bytes": sum(int(e["bytes"]) for e in objects),
            "per_split": {s: sum(per_category[c][s] for c in categories) for s in SPLITS},
            "per_category": per_category,
        },
        "splits": {s: [e["id"] for e in objects if e["split"] == s] for s in SPLITS},
        "objects": objects,
        "mix": {
            "real_share": cfg.real_share,
            "seed": cfg.seed,
            "sources": {prefix: str(root.resolve()) for prefix, root in roots.items()},
            "per_category_source": by_source,
        },
    }
    write_manifest(out, manifest)
    return manifest
