"""Catalog names -> one of the 13 ShapeNet categories, else `other:<name>`.

Sweet Home 3D catalogs group by room ("Living room", "Kitchen"), so the model's *name* decides;
the first rule whose pattern matches the lower-cased name wins, which is why the exclusions
("table tennis", "desk lamp", "television cabinet") come before the general words. TORCS models
are all cars; FlightGear AI aircraft are airplanes (its ferry is a watercraft).
"""

from __future__ import annotations

import re

SHAPENET_CATEGORIES = (
    "airplane", "bench", "cabinet", "car", "chair", "display", "lamp",
    "loudspeaker", "rifle", "sofa", "table", "telephone", "watercraft",
)
OTHER_PREFIX = "other:"

# (pattern on the lower-cased name, category or None = not one of the 13). Order matters.
_NAME_RULES: tuple[tuple[str, str | None], ...] = (
    (r"table tennis|tennis bat|table fan|tablet|timetable|football table|pool table|wheelchair|workbench|abdominal bench|intercom|xylophone", None),
    (r"\bdesk lamp\b|\blamp|lantern|chandelier|\blight\b|lights\b|spotlight|lamppost|fluorescent", "lamp"),
    (r"television cabinet|tv stand|sink cabinet|cabinet|wardrobe|drawers|dresser|cupboard|locker|\bchest\b(?! freezer)|sideboard|vanity", "cabinet"),
    (r"remote control|headphones|\bphone stand", None),
    # not "screen": Sweet Home 3D's "Screen" is a folding room divider
    (r"\btv\b|television|monitor|imac|\bdisplay\b|flat screen", "display"),
    (r"\bphone\b|iphone|telephone", "telephone"),
    (r"speaker", "loudspeaker"),
    (r"sofa|couch|settee|futon couch", "sofa"),
    (r"armchair|chair|\bstool\b|class seat", "chair"),
    (r"\bbench\b|\bbank\b", "bench"),
    (r"\btable\b", "table"),
    (r"rifle|shotgun|\bgun\b(?! )", "rifle"),
    (r"biplane|airplane|aeroplane|aircraft|\bplane\b|\bjet\b", "airplane"),
    (r"boat|\bship\b|ferry|yacht|canoe|kayak", "watercraft"),
)

# Road vehicles of the Vehicles catalog category that ShapeNet's car synset does not hold
# (its trucks and buses are separate synsets; two wheels are motorbikes / bicycles).
_NOT_CARS = r"truck|bus\b|bike|bicycle|tricycle|scooter|motor|fork lift|stroller|wheelchair|mower|wheelbarrow|skateboard|biplane|boat|container|trailer|yamaha"


def slug(text: str) -> str:
    """Lower-case ASCII words joined by '-' (ids, `other:<name>`): 'Bunk bed' -> 'bunk-bed'."""
    words = re.findall(r"[a-z0-9]+", text.lower().encode("ascii", "ignore").decode())
    return "-".join(words) or "unnamed"


def map_catalog_name(name: str, catalog_category: str = "") -> str:
    """The category of a catalog model: one of SHAPENET_CATEGORIES or 'other:<slug(name)>'."""
    low = name.lower()
    for pattern, category in _NAME_RULES:
        if re.search(pattern, low):
            return category if category is not None else OTHER_PREFIX + slug(name)
    if catalog_category.lower() == "vehicles" and not re.search(_NOT_CARS, low):
        return "car"
    return OTHER_PREFIX + slug(name)


def render_category(mapped: str) -> str:
    """Category of a library model in a rendered data set: its ShapeNet category, or 'other'."""
    return mapped if mapped in SHAPENET_CATEGORIES else "other"
