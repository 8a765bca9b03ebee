"""Procedural shapes: primitives against analytic / brute-force references, then every category's contract."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from pc_from_image.data.shapes import CATEGORIES, Shape, generate_shape, variant_options
from pc_from_image.data.shapes import primitives as P
from pc_from_image.data.shapes.assembly import Assembly
from pc_from_image.data.shapes.bounding_sphere import normalise_vertices
from pc_from_image.data.shapes.params import Params
from pc_from_image.geometry.bounding_sphere import minimum_ball

N_INDICES = 30


@lru_cache(maxsize=None)
def shape(category: str, index: int, seed: int = 0) -> Shape:
    return generate_shape(category, index, seed)


# ---------------------------------------------------------------- primitives


def _point_in_polygon(pt, poly) -> bool:
    """Naive even-odd ray casting."""
    x, y = pt
    inside = False
    for (x0, y0), (x1, y1) in zip(poly, np.roll(poly, -1, axis=0)):
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


def _star(rng, n):
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    rad = rng.uniform(0.3, 1.0, n)
    return np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)


@pytest.mark.parametrize("flip", [False, True])
def test_triangulation_covers_polygon_exactly(flip):
    rng = np.random.default_rng(3)
    for _ in range(25):
        poly = _star(rng, int(rng.integers(3, 25)))
        if flip:
            poly = poly[::-1]
        tris = P.triangulate_polygon(poly)
        assert tris.shape == (len(poly) - 2, 3)
        areas = [P.polygon_area(poly[t]) for t in tris]
        assert min(areas) > 0  # counter-clockwise whatever the input orientation
        assert np.isclose(sum(areas), abs(P.polygon_area(poly)), rtol=1e-10)
        for t in tris:
            assert _point_in_polygon(poly[t].mean(axis=0), poly)


def test_triangulation_rejects_bad_input():
    with pytest.raises(ValueError, match="zero area"):
        P.triangulate_polygon([(0, 0), (1, 1), (2, 2)])
    with pytest.raises(ValueError, match=r"\(N>=3, 2\)"):
        P.triangulate_polygon([(0, 0), (1, 1)])
    with pytest.raises(ValueError, match="not simple"):
        P.triangulate_polygon([(0, 0), (2, 2), (2, 0), (0, 2)])  # bow tie


def _closed(mesh):
    return mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0


def test_primitive_volumes_match_analytic_formulas():
    n = 16
    polygon = 0.5 * n * np.sin(2 * np.pi / n)  # area of a unit-radius regular n-gon
    box = P.box((1, 2, 3), (1, 1, 1), P.rotation("z", 0.3))
    assert _closed(box) and np.isclose(box.volume, 6.0)
    cyl = P.cylinder_between((0, 0, 0), (1, 2, 2), 0.5, n)
    assert _closed(cyl) and np.isclose(cyl.volume, polygon * 0.25 * 3.0)
    r0, r1, h = 0.3, 0.1, 2.0
    fru = P.frustum_between((1, 0, 0), (1, 0, h), r0, r1, n)
    assert _closed(fru) and np.isclose(fru.volume, polygon * h / 3 * (r0 ** 2 + r0 * r1 + r1 ** 2))
    cone = P.frustum_between((0, 0, 0), (0, h, 0), 0.0, r0, n)
    assert _closed(cone) and np.isclose(cone.volume, polygon * r0 ** 2 * h / 3)
    prof = _star(np.random.default_rng(0), 12)
    for p in (prof, prof[::-1]):
        ext = P.extrude_profile(p, 0.7, "zy", (1, 2, 3))
        assert _closed(ext) and np.isclose(ext.volume, abs(P.polygon_area(p)) * 0.7)
        assert np.allclose(ext.vertices[:, 0].min(), 1 - 0.35)
    assert _closed(P.capsule_between((0, 0, 0), (0, 0, -1), 0.2))
    assert _closed(P.sphere((0, 0, 0), 1.0)) and _closed(P.ellipsoid((0, 0, 0), (1, 2, 3)))


def test_capsule_and_bar_run_between_their_end_points():
    p0, p1 = np.array([0.1, 0.2, 0.3]), np.array([-0.5, 1.0, 0.7])
    caps = P.capsule_between(p0, p1, 0.1)
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    t = (caps.vertices - p0) @ axis
    assert np.isclose(t.min(), -0.1, atol=1e-6) and np.isclose(t.max(), np.linalg.norm(p1 - p0) + 0.1, atol=1e-6)
    bar = P.box_between(p0, p1, 0.02, 0.04)
    t = (bar.vertices - p0) @ axis
    assert np.allclose(sorted(set(np.round(t, 9))), [0.0, np.linalg.norm(p1 - p0)])


def test_loft_matches_prism_and_closed_loft_is_a_tube():
    sq = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], dtype=float)
    rings = [np.column_stack([sq, np.full(4, z)]) for z in (0.0, 0.5, 2.0)]
    prism = P.loft(np.array(rings))
    assert _closed(prism) and np.isclose(prism.volume, 2.0)
    pyramid = P.loft(np.array(rings[:2]), end_tip=(0.5, 0.5, 3.5))
    assert _closed(pyramid) and np.isclose(pyramid.volume, 0.5 + 3.0 / 3)
    t = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    circ = np.stack([np.cos(t), np.sin(t)], axis=1)
    ro, ri, h = 1.0, 0.8, 0.5
    loop = [np.column_stack([ro * circ, np.zeros(32)]), np.column_stack([ro * circ, np.full(32, h)]),
            np.column_stack([ri * circ, np.full(32, h)]), np.column_stack([ri * circ, np.zeros(32)])]
    tube = P.loft(np.array(loop), closed=True)
    poly = 0.5 * 32 * np.sin(2 * np.pi / 32)
    assert _closed(tube) and np.isclose(tube.volume, poly * (ro ** 2 - ri ** 2) * h)


def test_primitives_validate_inputs():
    with pytest.raises(ValueError, match="coincide"):
        P.cylinder_between((0, 0, 0), (0, 0, 0), 1.0)
    with pytest.raises(ValueError, match="positive"):
        P.box((1, 0, 1))
    with pytest.raises(ValueError, match="plane"):
        P.extrude_profile([(0, 0), (1, 0), (0, 1)], 1.0, "zz")
    with pytest.raises(ValueError, match="axis"):
        P.rotation("w", 1.0)


# ---------------------------------------------------------------- bounding sphere


def test_normalise_vertices_gives_unit_ball_at_origin():
    pts = np.random.default_rng(2).uniform(-3, 5, size=(300, 3)) * [1, 0.2, 2]
    v, centre, radius = normalise_vertices(pts)
    assert np.isclose(np.linalg.norm(v, axis=1).max(), 1.0)
    assert np.allclose(v * radius + centre, pts)
    c, r = minimum_ball(v)
    assert np.allclose(c, 0, atol=1e-9) and np.isclose(r, 1.0)


# ---------------------------------------------------------------- params and assembly


def test_params_record_every_draw_and_refuse_duplicates():
    p = Params(np.random.default_rng(0))
    assert p.choice("kind", ("a", "b")) in ("a", "b")
    assert 2 <= p.integer("n", 2, 4) <= 4
    x = p.uniform("x", 1.0, 2.0)
    assert 1.0 <= x < 2.0 and isinstance(p.values["kind"], str)
    assert set(p.values) == {"kind", "n", "x"} and p.specs["x"] == ("uniform", 1.0, 2.0)
    with pytest.raises(ValueError, match="drawn twice"):
        p.uniform("x", 0, 1)


def test_assembly_ids_follow_first_use():
    a = Assembly()
    a.add("legs", P.box((1, 1, 1)), P.box((1, 1, 1), (3, 0, 0)))
    a.add("top", P.sphere((0, 0, 0), 1.0))
    a.add("legs", P.box((1, 1, 1), (6, 0, 0)))
    mesh, ids, names = a.build()
    assert names == ("legs", "top")
    assert len(ids) == len(mesh.faces) == 12 * 3 + 80
    assert (ids == 0).sum() == 36 and (ids == 1).sum() == 80
    assert np.allclose(mesh.triangles_center[ids == 1].mean(axis=0), 0.0, atol=1e-9)


# ---------------------------------------------------------------- generate_shape contract


def test_unknown_category_lists_valid_ones():
    with pytest.raises(ValueError, match="unknown category 'chairs'.*airplane.*watercraft"):
        generate_shape("chairs", 0, 0)
    with pytest.raises(ValueError, match="index"):
        generate_shape("chair", -1, 0)
    with pytest.raises(ValueError, match="seed"):
        generate_shape("chair", 0, 1.5)
    assert CATEGORIES == ("airplane", "bench", "cabinet", "car", "chair", "display", "lamp", "loudspeaker",
                          "rifle", "sofa", "table", "telephone", "watercraft")


@pytest.mark.parametrize("category", CATEGORIES)
def test_deterministic_and_index_or_seed_changes_shape(category):
    a, b = shape(category, 4), generate_shape(category, 4, 0)
    assert np.array_equal(a.mesh.vertices, b.mesh.vertices) and np.array_equal(a.mesh.faces, b.mesh.faces)
    assert np.array_equal(a.part_ids, b.part_ids) and a.variant == b.variant and a.part_names == b.part_names
    assert (a.category, a.index, a.seed) == (category, 4, 0)
    other, reseeded = shape(category, 5), generate_shape(category, 4, 1)
    for c in (other, reseeded):
        assert c.variant != a.variant
        assert c.mesh.vertices.shape != a.mesh.vertices.shape or not np.allclose(c.mesh.vertices, a.mesh.vertices)


@pytest.mark.parametrize("category", CATEGORIES)
def test_mesh_contract(category):
    for i in range(N_INDICES):
        s = shape(category, i)
        v = s.mesh.vertices
        assert np.all(np.isfinite(v))
        norms = np.linalg.norm(v, axis=1)
        assert 0.999 <= norms.max() <= 1 + 1e-6
        c, r = minimum_ball(v)  # the origin really is the minimum bounding-sphere centre
        assert np.linalg.norm(c) < 1e-6 and abs(r - 1) < 1e-6
        assert 50 <= len(s.mesh.faces) <= 5000
        assert s.part_ids.shape == (len(s.mesh.faces),) and s.part_ids.dtype.kind == "i"
        assert len(s.part_names) >= 2 and len(set(s.part_names)) == len(s.part_names)
        assert set(np.unique(s.part_ids)) == set(range(len(s.part_names)))
        assert s.mesh.area_faces.min() > 1e-12 and s.mesh.area > 0.5
        for pid, name in enumerate(s.part_names):
            part = s.mesh.submesh([np.flatnonzero(s.part_ids == pid)], append=True)
            assert part.is_watertight and part.is_winding_consistent, (category, i, name)


def _mean(s: Shape, part: str, axis: int) -> float:
    """Area-weighted mean coordinate of one part's faces."""
    ids = np.flatnonzero(s.part_ids == s.part_names.index(part))
    w = s.mesh.area_faces[ids]
    return float(np.sum(s.mesh.triangles_center[ids, axis] * w) / w.sum())


def _up_pairs(category: str, v: dict) -> list[tuple[str, str]]:
    """(lower part, upper part) pairs that must hold in the +y-up frame."""
    by_type = {
        "telephone": {"smartphone": [("body", "camera")], "bar": [("keypad", "screen")],
                      "flip": [("keypad", "screen"), ("body", "lid")], "desk": [("body", "handset")]},
        "watercraft": {"sailboat": [("keel", "hull"), ("hull", "rig"), ("hull", "sails")],
                       "motorboat": [("hull", "superstructure")], "canoe": [("hull", "thwarts")],
                       "ship": [("hull", "superstructure"), ("hull", "mast")]},
    }
    if category in by_type:
        return by_type[category][v["type"]]
    fixed = {
        "airplane": [("fuselage", "vertical_tail")], "bench": [("legs", "seat")], "cabinet": [("body", "top")],
        "car": [("wheels", "cabin"), ("body", "cabin")], "chair": [("base", "seat"), ("seat", "back")],
        "display": [("stand", "panel")] if v.get("stand") != "wall" else [], "lamp": [("base", "shade")],
        "loudspeaker": [("feet", "cabinet")], "rifle": [("grip", "barrel")],
        "sofa": [("feet", "seat_cushions"), ("seat_cushions", "back")], "table": [("base", "top")],
    }
    return fixed[category]


def _front_pairs(category: str, v: dict) -> list[tuple[str, str]]:
    """(rear part, front part) pairs that must hold with the front facing +z."""
    pairs = {
        "airplane": [("vertical_tail", "wings"), ("horizontal_tail", "wings")], "chair": [("back", "seat")],
        "sofa": [("back", "seat_cushions")], "bench": [("back", "seat")] if v.get("back") else [],
        "display": [("panel", "screen")], "loudspeaker": [("cabinet", "drivers")],
        "rifle": [("grip", "barrel"), ("stock", "receiver")],
        "cabinet": [("body", "fronts")] if v.get("front") != "open" else [],
        "lamp": [("base", "shade")] if v.get("type") == "arm" else [],
        "telephone": [("camera", "screen")] if v.get("type") == "smartphone" else [],
    }
    return pairs.get(category, [])


def _part_vertices(s: Shape, part: str) -> np.ndarray:
    faces = s.mesh.faces[s.part_ids == s.part_names.index(part)]
    return s.mesh.vertices[np.unique(faces)]


def _front_feature(category: str, s: Shape) -> bool | None:
    """Shape-specific front (+z) evidence where no pair of parts shows it; None when not applicable."""
    if category == "car":
        # The hood (front of the lower body) sits lower than the rear deck.
        v = _part_vertices(s, "body")
        z0, z1 = v[:, 2].min(), v[:, 2].max()
        return v[v[:, 2] > z1 - 0.05, 1].max() < v[v[:, 2] < z0 + 0.05, 1].max()
    if category == "watercraft" and s.variant["type"] != "canoe":
        # Pointed bow, flat transom stern.
        v = _part_vertices(s, "hull")
        z0, z1 = v[:, 2].min(), v[:, 2].max()
        return np.abs(v[v[:, 2] > z1 - 0.05, 0]).max() < np.abs(v[v[:, 2] < z0 + 0.05, 0]).max()
    return None


@pytest.mark.parametrize("category", CATEGORIES)
def test_canonical_orientation(category):
    checked = 0
    for i in range(N_INDICES):
        s = shape(category, i)
        # Up: every shape rests on its lowest part; nothing hangs far below the floor part.
        for lo, hi in _up_pairs(category, s.variant):
            assert _mean(s, lo, 1) < _mean(s, hi, 1), (category, i, lo, hi)
            checked += 1
        for back, front in _front_pairs(category, s.variant):
            assert _mean(s, back, 2) < _mean(s, front, 2), (category, i, back, front)
            checked += 1
        feature = _front_feature(category, s)
        if feature is not None:
            assert feature, (category, i, "front feature")
            checked += 1
    assert checked >= N_INDICES


@pytest.mark.parametrize("category", CATEGORIES)
def test_variants_actually_vary(category):
    options = variant_options(category)
    assert options, category
    seen = {k: set() for k in options}
    for i in range(N_INDICES):
        v = shape(category, i).variant
        assert isinstance(v["scale"], float) and v["scale"] > 0
        for k, opts in options.items():
            assert v[k] in opts, (category, k, v[k])
            seen[k].add(v[k])
    primary = next(iter(options))
    assert seen[primary] == set(options[primary]), (category, primary, seen[primary])
    for k, values in seen.items():
        assert len(values) >= 2, (category, k, values)
    # Continuous proportions vary too: at least one float parameter spans a real range.
    floats = {k for k, x in shape(category, 0).variant.items() if isinstance(x, float) and k != "scale"}
    spans = []
    for k in floats:
        xs = [shape(category, i).variant.get(k) for i in range(N_INDICES)]
        xs = [x for x in xs if x is not None]
        spans.append((max(xs) - min(xs)) / max(abs(max(xs)), 1e-9))
    assert len(floats) >= 3 and max(spans) > 0.2
