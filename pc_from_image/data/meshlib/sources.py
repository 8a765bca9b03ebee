"""The model candidates of each source package, and how one becomes an OBJ in a work folder.

    sweethome3d  usr/share/sweethome3d/furniture/*.sh3f: zips of OBJ + MTL + textures with
                 PluginFurnitureCatalog.properties (name, category, model, creator, modelRotation)
    torcs        usr/share/games/torcs/cars/<car>/<car>.acc (AC3D; <car>-lodN.acc are LOD variants)
    flightgear   usr/share/games/flightgear/AI/Aircraft/<type>/**/*.ac (AC3D), without lights,
                 effects and loose parts (drop tanks, bombs, propellers...)

Frames: Sweet Home 3D models are +y up, front +z once modelRotation is applied; the AC3D files
of both games are +y up with the length along x (TORCS cars front +x, FlightGear noses at -x),
turned about y so that the front is +z.
"""

from __future__ import annotations

import json
import re
import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pc_from_image.data.meshlib.assimp import Assimp
from pc_from_image.data.meshlib.categories import OTHER_PREFIX, map_catalog_name, slug
from pc_from_image.data.meshlib.licences import licence_for
from pc_from_image.data.meshlib.packages import PackageTree
from pc_from_image.data.meshlib.properties import indexed_entries, parse_properties

SOURCES = ("sweethome3d", "torcs", "flightgear")
CATALOG_NAME = "PluginFurnitureCatalog.properties"
SH3D_FURNITURE = "usr/share/sweethome3d/furniture"
TORCS_CARS = "usr/share/games/torcs/cars"
FG_AIRCRAFT = "usr/share/games/flightgear/AI/Aircraft"
_LOD = re.compile(r"-lod\d+$", re.IGNORECASE)
# FlightGear AI folders ship lights, effects and separate parts beside the aircraft model
_FG_SKIP_DIRS = re.compile(r"^(lights?|effects?|shadows?|sounds?)$", re.IGNORECASE)
_FG_SKIP_NAMES = re.compile(
    r"light|shadow|droptank|drop-tank|tank|bomb|missile|rocket|toggle|prop(eller)?\b|prop-|wheel|gear|pilot|crew|pods?\b|fuel|disc|blur|strobe|beacon|flame|smoke|canopy|exhaust|ssme|probe|banner",
    re.IGNORECASE,
)
# y up, front +x -> front +z: -90 degrees about y; front -x -> +z: +90 degrees about y
_FRONT_X_TO_Z = ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0))
_FRONT_MINUS_X_TO_Z = ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0))


@dataclass(frozen=True)
class ModelCandidate:
    """One model of a package, before conversion. rotation: 3x3 rows (canonical = rotation @ v)."""

    model_id: str  # library id: <source>-<library>-<model>, lower-case ASCII
    source: str  # sweethome3d | torcs | flightgear
    package: str  # Debian package name
    library: str  # Sweet Home 3D catalog file stem, "cars", or the aircraft folder
    name: str  # the model's own name (catalog name, car or file name)
    catalog_category: str  # the catalog's category ("Living room"), "" without a catalog
    creator: str  # catalog creator, else the copyright file's holders
    licence: str  # catalog licence / copyright file's licence short name
    category: str  # mapped: one of the 13 ShapeNet categories or other:<name>
    origin: str  # the model file inside the package (zip path after '!')
    rotation: tuple[tuple[float, float, float], ...]
    texture_dirs: tuple[str, ...] = field(default=())  # where AC3D textures are looked for, in order

    def prepare(self, work: Path, assimp: Assimp | None) -> Path:
        """Write the model as OBJ + MTL + textures into the empty folder `work`; return the OBJ."""
        if "!" in self.origin:
            archive, member = self.origin.split("!", 1)
            return _extract_sh3f_model(Path(archive), member, work)
        if assimp is None:
            raise ValueError(f"{self.origin}: AC3D needs the assimp command (assimp-utils), which was not found")
        # glTF, not OBJ: AC3D material names repeat ("ac3dmat1" for every object), and an MTL keyed
        # by name would give all objects the last one's texture; glTF refers to materials by index
        out = work / (slug(Path(self.origin).stem) + ".gltf")
        assimp.convert(Path(self.origin), out)
        _resolve_gltf_textures(out, [Path(d) for d in self.texture_dirs])
        return out


def _extract_sh3f_model(archive: Path, member: str, work: Path) -> Path:
    """Extract the model's folder (OBJ, MTL, textures) from the .sh3f zip."""
    folder = member.rsplit("/", 1)[0] + "/" if "/" in member else ""
    with zipfile.ZipFile(archive) as zf:
        names = [n for n in zf.namelist() if n.startswith(folder) and not n.endswith("/")] if folder else [member]
        if member not in zf.namelist():
            raise ValueError(f"{archive}!{member}: the catalog names a model the archive does not hold")
        for name in names:
            target = work / name
            # zip member names are untrusted: never write outside the work folder
            if not target.resolve().is_relative_to(work.resolve()):
                raise ValueError(f"{archive}!{name}: member path leaves the archive folder")
            target.parent.mkdir(parents=True, exist_ok=True)
            with zf.open(name) as src, open(target, "wb") as dst:
                shutil.copyfileobj(src, dst)
    return work / member


def _resolve_gltf_textures(gltf: Path, search: list[Path]) -> None:
    """Copy each image the glTF names (often a bare name, or a path on the author's machine) next
    to it from the first search folder holding a file of that name, and point the image at the
    copy; an image found nowhere is dropped with its texture references (the material's colour
    is used), since trimesh cannot load a missing file."""
    doc = json.loads(gltf.read_text())
    images = doc.get("images", [])
    missing = set()
    for i, image in enumerate(images):
        uri = image.get("uri", "")
        if not uri or uri.startswith("data:"):
            continue
        base = re.split(r"[\\/]", uri)[-1]
        hit = next((folder / base for folder in search if (folder / base).is_file()), None)
        if hit is None:
            missing.add(i)
            continue
        if not (gltf.parent / base).exists():
            shutil.copyfile(hit, gltf.parent / base)
        image["uri"] = base
    # assimp also writes the diffuse map as a KHR_materials_pbrSpecularGlossiness material;
    # trimesh turns that into a washed-out grey base colour, while baseColorTexture already is
    # the diffuse map: drop the extension
    for material in doc.get("materials", []):
        material.get("extensions", {}).pop("KHR_materials_pbrSpecularGlossiness", None)
    for key in ("extensionsUsed", "extensionsRequired"):
        if key in doc:
            doc[key] = [e for e in doc[key] if e != "KHR_materials_pbrSpecularGlossiness"]
    if missing:
        dead = {t for t, tex in enumerate(doc.get("textures", [])) if tex.get("source") in missing}
        for material in doc.get("materials", []):
            pbr = material.get("pbrMetallicRoughness", {})
            if pbr.get("baseColorTexture", {}).get("index") in dead:
                del pbr["baseColorTexture"]
    gltf.write_text(json.dumps(doc))


def _rotation_from_catalog(text: str | None) -> np.ndarray:
    if not text:
        return np.eye(3)
    values = [float(v) for v in text.split()]
    if len(values) != 9:
        raise ValueError(f"modelRotation must hold 9 numbers, got {text!r}")
    return np.array(values).reshape(3, 3)


def _sh3d_model_key(model: str) -> str:
    """The model's file stem, prefixed by its folder when the two differ (the catalogs keep each
    model in a folder of its own name; one that does not must not collide with another)."""
    path = Path(model)
    folder = path.parent.name
    return slug(path.stem) if folder in ("", path.stem) or len(path.parts) < 3 else slug(f"{folder}-{path.stem}")


def sweethome3d_candidates(tree: PackageTree) -> list[ModelCandidate]:
    """Every catalog entry of every .sh3f library in the package."""
    out = []
    for archive in sorted((tree.root / SH3D_FURNITURE).glob("*.sh3f")):
        with zipfile.ZipFile(archive) as zf:
            props = parse_properties(zf.read(CATALOG_NAME))
        licence, holders = licence_for(tree.copyright_file, [f"{archive.stem}/model"])
        for _, entry in indexed_entries(props).items():
            model = entry.get("model", "").lstrip("/")
            if not model:
                continue
            name = entry.get("name", Path(model).stem)
            rot = _rotation_from_catalog(entry.get("modelRotation"))
            out.append(ModelCandidate(
                model_id=f"sh3d-{slug(archive.stem)}-{_sh3d_model_key(model)}",
                source="sweethome3d",
                package=tree.name,
                library=archive.stem,
                name=name,
                catalog_category=entry.get("category", ""),
                creator=entry.get("creator", "") or holders,
                licence=licence,
                category=map_catalog_name(name, entry.get("category", "")),
                origin=f"{archive}!{model}",
                rotation=tuple(tuple(float(x) for x in row) for row in rot),
            ))
    return out


def _first_line(path: Path) -> str:
    if not path.is_file():
        return ""
    for line in path.read_text(errors="replace").splitlines():
        if line.strip():
            return " ".join(line.split())[:160]
    return ""


def torcs_candidates(tree: PackageTree) -> tuple[list[ModelCandidate], list[str]]:
    """The full-detail .acc of every car, and the LOD variants left out (paths)."""
    licence, holders = licence_for(tree.copyright_file, ["cars/model"])
    out, lods = [], []
    for car in sorted(p for p in (tree.root / TORCS_CARS).iterdir() if p.is_dir()):
        models = sorted(car.glob("*.acc"))
        lods.extend(str(m) for m in models if _LOD.search(m.stem))
        full = [m for m in models if not _LOD.search(m.stem)]
        if not full:
            continue
        main = next((m for m in full if m.stem == car.name), full[0])
        out.append(ModelCandidate(
            model_id=f"torcs-cars-{slug(car.name)}",
            source="torcs",
            package=tree.name,
            library="cars",
            name=car.name,
            catalog_category="",
            creator=_first_line(car / "readme.txt") or holders,
            licence=licence,
            category="car",
            origin=str(main),
            rotation=_FRONT_X_TO_Z,
            texture_dirs=(str(car),),
        ))
    return out, lods


def _fg_category(aircraft: str) -> str:
    low = aircraft.lower()
    if low == "ferry":
        return "watercraft"
    if low in ("balloon", "spaceshuttle"):
        return OTHER_PREFIX + slug(aircraft)
    return "airplane"


def flightgear_candidates(tree: PackageTree) -> list[ModelCandidate]:
    """Every aircraft .ac of the AI package, without lights, effects and loose parts."""
    licence, holders = licence_for(tree.copyright_file, ["Aircraft/model"])
    out = []
    base = tree.root / FG_AIRCRAFT
    for aircraft in sorted(p for p in base.iterdir() if p.is_dir()):
        textures = aircraft / "Textures"
        dirs = [textures / "Default", textures, *sorted(p for p in textures.glob("*") if p.is_dir()), aircraft]
        for ac in sorted(aircraft.rglob("*.ac")):
            rel = ac.relative_to(aircraft)
            if any(_FG_SKIP_DIRS.match(part) for part in rel.parts[:-1]) or _FG_SKIP_NAMES.search(ac.stem):
                continue
            out.append(ModelCandidate(
                model_id=f"fg-{slug(aircraft.name)}-{slug(ac.stem)}",
                source="flightgear",
                package=tree.name,
                library=aircraft.name,
                name=ac.stem,
                catalog_category="",
                creator=holders,
                licence=licence,
                category=_fg_category(aircraft.name),
                origin=str(ac),
                rotation=_FRONT_MINUS_X_TO_Z,
                texture_dirs=tuple(str(d) for d in [ac.parent, *dirs]),
            ))
    return out
