"""Renderer and cameras: pixel-centre convention, orientation, back-projection onto the mesh."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import trimesh

from pc_from_image.data.cameras import CameraConfig, ViewCamera, look_at, make_view, sample_views
from pc_from_image.data.render import (
    BACKGROUNDS,
    Appearance,
    MeshRenderer,
    RenderConfig,
    make_background,
    pixel_ray_directions,
    sample_appearance,
    sample_background,
    sample_light,
    shade_points,
)
from pc_from_image.geometry.camera import Intrinsics
from pc_from_image.geometry.projection import backproject


def toy_mesh(index: int = 0) -> tuple[trimesh.Trimesh, np.ndarray]:
    """Box + cylinder + sphere, scaled into the unit sphere; part ids (F,) 0/1/2."""
    rng = np.random.default_rng(index)
    parts = [
        trimesh.creation.box(extents=rng.uniform(0.4, 1.0, 3)),
        trimesh.creation.cylinder(radius=rng.uniform(0.1, 0.3), height=1.2).apply_translation([0.3, 0.4, 0.0]),
        trimesh.creation.icosphere(2, radius=0.3).apply_translation([-0.4, -0.3, 0.2]),
    ]
    ids = np.concatenate([np.full(len(p.faces), i) for i, p in enumerate(parts)])
    mesh = trimesh.util.concatenate(parts)
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    mesh.apply_scale(1.0 / np.linalg.norm(mesh.vertices, axis=1).max())
    return mesh, ids


def identity_view(intr: Intrinsics) -> ViewCamera:
    """Camera at the canonical origin looking down +z (R = I, c = 0)."""
    return ViewCamera(intr, np.eye(3), np.zeros(3), 0.0, 0.0, 0.0, intr.fov_x_deg())


def point_mesh_distance(points: np.ndarray, mesh: trimesh.Trimesh, reach: float = 1e-3) -> np.ndarray:
    """Exact distance of each point (P, 3) to the mesh, for points within `reach` of it (else inf).

    Brute force over every triangle whose bounding box, grown by `reach`, contains the point.
    """
    tri = mesh.triangles
    lo, hi = tri.min(axis=1) - reach, tri.max(axis=1) + reach
    inside = np.all((points[:, None, :] >= lo[None]) & (points[:, None, :] <= hi[None]), axis=2)
    pi, fi = np.nonzero(inside)
    out = np.full(len(points), np.inf)
    if len(pi):
        closest = trimesh.triangles.closest_point(tri[fi], points[pi])
        d = np.linalg.norm(closest - points[pi], axis=1)
        np.minimum.at(out, pi, d)
    return out


def procedural_shapes():
    """(name, mesh, part_ids) of object 0 of every procedural category."""
    from pc_from_image.data.shapes import CATEGORIES, generate_shape

    out = []
    for cat in CATEGORIES:
        s = generate_shape(cat, 0, 0)
        out.append((cat, s.mesh, s.part_ids))
    return out + [("toy", *toy_mesh(0))]


# --- cameras ---------------------------------------------------------------------------------------


def test_look_at_is_a_rotation_with_opencv_axes():
    R = look_at(np.array([0.0, 0.0, 3.0]), np.zeros(3))
    np.testing.assert_allclose(R, np.diag([1.0, -1.0, -1.0]), atol=1e-12)  # x right, y down, z towards -z
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = rng.normal(size=3) * 3
        R = look_at(p, rng.normal(size=3) * 0.1)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        assert R[1] @ np.array([0.0, 1.0, 0.0]) < 0  # image "down" points against world up
    with pytest.raises(ValueError, match="parallel"):
        look_at(np.array([0.0, 3.0, 0.0]), np.zeros(3))


def test_view_pose_maps_canonical_to_camera():
    cam = make_view(64, azimuth_deg=30.0, elevation_deg=20.0, distance=3.0, fov_deg=50.0, target=np.array([0.02, -0.01, 0.03]))
    P = cam.position
    assert np.linalg.norm(P) == pytest.approx(3.0)
    # spherical angles of the position: azimuth from +z towards +x, elevation above the xz plane
    assert math.degrees(math.atan2(P[0], P[2])) == pytest.approx(30.0)
    assert math.degrees(math.asin(P[1] / 3.0)) == pytest.approx(20.0)
    np.testing.assert_allclose(cam.R @ P + cam.c, 0.0, atol=1e-12)  # camera centre -> camera origin
    target_cam = cam.R @ np.array([0.02, -0.01, 0.03]) + cam.c
    np.testing.assert_allclose(target_cam[:2], 0.0, atol=1e-12)  # the look-at point is on the optical axis
    k = cam.intrinsics
    assert (k.cx, k.cy, k.width, k.height) == (32.0, 32.0, 64, 64)
    assert k.fov_x_deg() == pytest.approx(50.0)


def test_sample_views_ranges_stratification_and_determinism():
    cfg = CameraConfig(views=12)
    views = sample_views(cfg, 32, np.random.default_rng(5))
    again = sample_views(cfg, 32, np.random.default_rng(5))
    assert len(views) == 12
    for a, b in zip(views, again):
        np.testing.assert_array_equal(a.R, b.R)
        np.testing.assert_array_equal(a.c, b.c)
    az = np.array([v.azimuth_deg for v in views])
    np.testing.assert_array_equal(np.floor(az / 30.0), np.arange(12))  # one view per 30-degree sector
    for v in views:
        assert cfg.elevation_range_deg[0] <= v.elevation_deg <= cfg.elevation_range_deg[1]
        assert cfg.distance_range[0] <= v.distance <= cfg.distance_range[1]
        assert cfg.fov_range_deg[0] <= v.fov_deg <= cfg.fov_range_deg[1]
        assert np.linalg.norm(v.c) == pytest.approx(v.distance)  # camera-to-centre distance in radii


def test_bounding_sphere_stays_in_frame_for_sampled_views():
    cfg = CameraConfig(views=24, stratified_azimuth=False)
    sphere = trimesh.creation.icosphere(3).vertices  # unit sphere
    for v in sample_views(cfg, 64, np.random.default_rng(1)):
        x = sphere @ v.R.T + v.c
        k = v.intrinsics
        u = k.fx * x[:, 0] / x[:, 2] + k.cx
        w = k.fy * x[:, 1] / x[:, 2] + k.cy
        assert u.min() >= 0 and u.max() <= 64 and w.min() >= 0 and w.max() <= 64


def test_camera_config_rejects_ranges_that_clip_the_object():
    with pytest.raises(ValueError, match="leave the frame"):
        CameraConfig(distance_range=(2.0, 3.0), fov_range_deg=(30.0, 40.0))
    with pytest.raises(ValueError, match="elevation"):
        CameraConfig(elevation_range_deg=(-10.0, 89.0))
    with pytest.raises(ValueError, match="low <= high"):
        CameraConfig(distance_range=(3.0, 2.9))
    CameraConfig(distance_range=(2.0, 3.0), fov_range_deg=(30.0, 40.0), require_fit=False)


# --- ray casting ------------------------------------------------------------------------------------


def test_pixel_rays_match_geometry_backprojection_convention():
    k = Intrinsics(31.0, 27.0, 13.3, 9.1, 24, 16)
    d = pixel_ray_directions(k.fx, k.fy, k.cx, k.cy, k.width, k.height)
    pts, _ = backproject(torch.ones(1, 16, 24, dtype=torch.float64), torch.ones(1, 16, 24, dtype=torch.bool),
                         torch.tensor([[31.0, 27.0, 13.3, 9.1]], dtype=torch.float64))
    np.testing.assert_allclose(d.reshape(-1, 3), pts[0].numpy(), atol=1e-14)
    assert d[0, 0, 0] == pytest.approx((0.5 - 13.3) / 31.0) and d[2, 5, 1] == pytest.approx((2.5 - 9.1) / 27.0)


def test_tilted_plane_depth_is_analytic_at_every_pixel_centre():
    # plane z = 2 + 0.3 x + 0.2 y; a ray (a, b, 1) * z meets it at z = 2 / (1 - 0.3 a - 0.2 b)
    k = Intrinsics(31.0, 27.0, 13.3, 9.1, 24, 16)
    corners = np.array([[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]])
    verts = np.c_[corners, 2.0 + 0.3 * corners[:, 0] + 0.2 * corners[:, 1]]
    plane = trimesh.Trimesh(verts, [[0, 1, 2], [0, 2, 3]], process=False)
    out = MeshRenderer(plane).cast(identity_view(k))
    assert out.mask.all()
    a = (np.arange(24) + 0.5 - 13.3) / 31.0
    b = (np.arange(16) + 0.5 - 9.1) / 27.0
    expect = 2.0 / (1.0 - 0.3 * a[None, :] - 0.2 * b[:, None])
    np.testing.assert_allclose(out.depth, expect, rtol=2e-7)  # float32 storage
    # a spot check written out by hand: pixel (u=20, v=3)
    assert out.depth[3, 20] == pytest.approx(2.0 / (1 - 0.3 * (20.5 - 13.3) / 31.0 - 0.2 * (3.5 - 9.1) / 27.0), rel=1e-7)


def test_box_front_face_depth_silhouette_and_orientation():
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    # a marker on the +x side and one on the +y side, both on the front (+z) face
    marker_x = trimesh.creation.box(extents=(0.1, 0.1, 0.1)).apply_translation([0.35, 0.0, 0.55])
    marker_y = trimesh.creation.box(extents=(0.1, 0.1, 0.1)).apply_translation([0.0, 0.35, 0.55])
    cam = make_view(48, 0.0, 0.0, 3.0, 40.0)
    k = cam.intrinsics
    out = MeshRenderer(box).cast(cam)
    a = (np.arange(48) + 0.5 - k.cx) / k.fx  # ray slope; the front face is at camera depth 2.5
    inside = (np.abs(a * 2.5) < 0.5)[None, :] & (np.abs(a * 2.5) < 0.5)[:, None]
    np.testing.assert_array_equal(out.mask, inside)
    np.testing.assert_allclose(out.depth[inside], 2.5, rtol=1e-7)
    assert (out.depth[~inside] == 0).all()

    mx = MeshRenderer(trimesh.util.concatenate([box, marker_x])).cast(cam).depth
    my = MeshRenderer(trimesh.util.concatenate([box, marker_y])).cast(cam).depth
    cols = np.nonzero((mx > 0) & (mx < 2.49))[1]
    rows = np.nonzero((my > 0) & (my < 2.49))[0]
    assert len(cols) and (cols + 0.5 > k.cx).all()  # canonical +x appears on the right
    assert len(rows) and (rows + 0.5 < k.cy).all()  # canonical +y (up) appears at the top


CASES = procedural_shapes()


@pytest.mark.parametrize("name,mesh,part_ids", CASES, ids=[c[0] for c in CASES])
def test_backprojected_depth_lands_on_the_mesh(name, mesh, part_ids):
    views = sample_views(CameraConfig(views=2), 32, np.random.default_rng(3))
    renderer = MeshRenderer(mesh, part_ids)
    rng = np.random.default_rng(0)
    app = sample_appearance(int(part_ids.max()) + 1, RenderConfig(), rng)
    for cam in views:
        _, bg = sample_background(RenderConfig(), 32, rng)
        out = renderer.render(cam, app, sample_light(RenderConfig(), rng), bg)
        assert out.mask.sum() >= 5, f"{name}: almost nothing visible"
        K = torch.tensor(cam.intrinsics.as_vector()[None])
        pts, valid = backproject(torch.from_numpy(out.depth.astype(np.float64))[None], torch.from_numpy(out.mask)[None], K)
        x_cam = pts[0][valid[0]].numpy()
        x_canon = (x_cam - cam.c) @ cam.R  # R.T @ (X - c) per row
        dist = point_mesh_distance(x_canon, mesh)
        assert dist.mean() < 1e-4, f"{name}: mean distance {dist.mean()}"
        assert dist.max() < 1e-4, f"{name}: max distance {dist.max()}"
        # and the visible surface is inside the unit bounding sphere of the object frame
        assert np.linalg.norm(x_cam - cam.c, axis=1).max() <= 1.0 + 1e-5


def test_normals_are_unit_face_normals_facing_the_camera():
    mesh, ids = toy_mesh(1)
    cam = sample_views(CameraConfig(views=1), 32, np.random.default_rng(2))[0]
    r = MeshRenderer(mesh, ids)
    app = sample_appearance(3, RenderConfig(), np.random.default_rng(0))
    out = r.render(cam, app, np.array([0.0, 0.0, -1.0]), np.zeros((32, 32, 3), np.uint8))
    hits = r.cast(cam)
    n = out.normals[out.mask].astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)
    x_cam = hits.points @ cam.R.T + cam.c
    assert (np.einsum("ij,ij->i", n, x_cam) < 0).all()
    face_n = mesh.face_normals[hits.face[hits.mask]] @ cam.R.T
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", n, face_n)), 1.0, atol=1e-6)
    assert (out.normals[~out.mask] == 0).all()


def test_renderer_requires_embree():
    mesh, _ = toy_mesh(0)
    assert type(MeshRenderer(mesh).intersector).__module__ == "trimesh.ray.ray_pyembree"
    slow = trimesh.Trimesh(mesh.vertices, mesh.faces, use_embree=False)
    assert type(slow.ray).__module__ == "trimesh.ray.ray_triangle"
    with pytest.raises(RuntimeError, match="embree"):
        MeshRenderer(slow)
    with pytest.raises(ValueError, match="part_ids"):
        MeshRenderer(mesh, np.zeros(3))


# --- shading and backgrounds --------------------------------------------------------------------------


def test_shading_matches_a_per_point_reference():
    rng = np.random.default_rng(4)
    app = Appearance(
        part_colors=rng.uniform(size=(3, 3)), ambient=0.3, diffuse=0.7, specular=0.4, shininess=20.0,
        texture_amplitude=0.2, texture_freqs=rng.normal(size=(6, 3)) * 5, texture_phases=rng.uniform(0, 6, 6),
    )
    m = 50
    x_canon = rng.normal(size=(m, 3))
    x_cam = rng.normal(size=(m, 3)) + np.array([0, 0, 3.0])
    n = rng.normal(size=(m, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    parts = rng.integers(0, 3, m)
    light = np.array([0.3, -0.4, -0.8])
    light /= np.linalg.norm(light)
    got = shade_points(x_canon, x_cam, n, parts, app, light)
    for i in range(m):
        tex = 1.0 + 0.2 * sum(math.sin(float(app.texture_freqs[j] @ x_canon[i]) + app.texture_phases[j]) for j in range(6)) / 6
        albedo = app.part_colors[parts[i]] * tex
        ndl = float(n[i] @ light)
        v = -x_cam[i] / np.linalg.norm(x_cam[i])
        h = (v + light) / np.linalg.norm(v + light)
        spec = max(float(n[i] @ h), 0.0) ** 20.0 if ndl > 0 else 0.0
        expect = np.clip(albedo * (0.3 + 0.7 * max(ndl, 0.0)) + 0.4 * spec, 0, 1)
        np.testing.assert_allclose(got[i], expect, atol=1e-12)


def test_lights_lie_in_the_cone_towards_the_camera():
    cfg = RenderConfig(light_cone_deg=50.0)
    rng = np.random.default_rng(0)
    ls = np.array([sample_light(cfg, rng) for _ in range(200)])
    np.testing.assert_allclose(np.linalg.norm(ls, axis=1), 1.0, atol=1e-12)
    assert (-ls[:, 2] >= math.cos(math.radians(50.0)) - 1e-12).all()


@pytest.mark.parametrize("kind", BACKGROUNDS)
def test_backgrounds(kind):
    a = make_background(kind, 40, np.random.default_rng(7))
    b = make_background(kind, 40, np.random.default_rng(7))
    assert a.shape == (40, 40, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, b)
    distinct = len(np.unique(a.reshape(-1, 3), axis=0))
    assert distinct == 1 if kind == "plain" else distinct > 20


def test_background_and_render_config_validation():
    with pytest.raises(ValueError, match="unknown background"):
        make_background("sky", 8, np.random.default_rng(0))
    with pytest.raises(ValueError, match="background_weights"):
        RenderConfig(background_weights=(1.0,))
    only_plain = RenderConfig(background_kinds=("plain",), background_weights=(1.0,))
    assert sample_background(only_plain, 8, np.random.default_rng(0))[0] == "plain"


def test_render_composites_background_off_the_mask():
    mesh, ids = toy_mesh(2)
    cam = sample_views(CameraConfig(views=1), 24, np.random.default_rng(0))[0]
    bg = make_background("noise", 24, np.random.default_rng(1))
    app = sample_appearance(3, RenderConfig(), np.random.default_rng(2))
    out = MeshRenderer(mesh, ids).render(cam, app, np.array([0.0, 0.0, -1.0]), bg)
    np.testing.assert_array_equal(out.rgb[~out.mask], bg[~out.mask])
    assert out.mask.any() and not np.array_equal(out.rgb[out.mask], bg[out.mask])
    with pytest.raises(ValueError, match="background"):
        MeshRenderer(mesh).render(cam, app, np.array([0.0, 0.0, -1.0]), bg[:10])
