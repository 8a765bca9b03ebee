"""Closed mesh primitives that the category generators assemble into objects.

Every function returns a `trimesh.Trimesh` with outward-facing triangles (positive
signed volume). Coordinates follow the canonical mesh frame: +y up, front facing +z.
Polygons are triangulated here by ear clipping because shapely (which trimesh's own
polygon helpers need) is not a dependency of the project.
"""

from __future__ import annotations

import numpy as np
import trimesh

_EPS = 1e-12


def rotation(axis: str | np.ndarray, angle: float) -> np.ndarray:
    """Right-handed rotation matrix (3, 3) by `angle` radians about `axis` ('x', 'y', 'z' or a (3,) vector)."""
    if isinstance(axis, str):
        if axis not in ("x", "y", "z"):
            raise ValueError(f"axis must be 'x', 'y', 'z' or a 3-vector, got {axis!r}")
        axis = np.eye(3)[("x", "y", "z").index(axis)]
    axis = np.asarray(axis, dtype=float)
    if axis.shape != (3,) or np.linalg.norm(axis) < _EPS:
        raise ValueError(f"axis must be a non-zero 3-vector, got {axis!r}")
    return trimesh.transformations.rotation_matrix(float(angle), axis)[:3, :3]


def place(mesh: trimesh.Trimesh, rot: np.ndarray | None = None, offset=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """Copy of `mesh` with vertices v -> rot @ v + offset. rot: (3, 3) or None; offset: (3,)."""
    v = np.asarray(mesh.vertices, dtype=float)
    if rot is not None:
        v = v @ np.asarray(rot, dtype=float).T
    v = v + np.asarray(offset, dtype=float)
    return trimesh.Trimesh(v, np.asarray(mesh.faces).copy(), process=False)


def _outward(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Flip the winding when the signed volume is negative, so normals point outwards."""
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def box(size, center=(0.0, 0.0, 0.0), rot: np.ndarray | None = None) -> trimesh.Trimesh:
    """Axis-aligned box of extents size (3,) rotated by rot (3, 3) about its centre, then moved to center (3,)."""
    size = np.asarray(size, dtype=float)
    if size.shape != (3,) or np.any(size <= 0):
        raise ValueError(f"box size must be three positive extents, got {size!r}")
    return place(trimesh.creation.box(extents=size), rot, center)


def align_y(direction) -> np.ndarray:
    """Rotation (3, 3) taking +y onto the unit vector along direction (3,) by the shortest arc."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    y = np.array([0.0, 1.0, 0.0])
    if np.allclose(d, y):
        return np.eye(3)
    if np.allclose(d, -y):
        return rotation("x", np.pi)
    return rotation(np.cross(y, d), float(np.arccos(np.clip(d @ y, -1.0, 1.0))))


def box_between(p0, p1, width: float, depth: float) -> trimesh.Trimesh:
    """Bar from p0 (3,) to p1 (3,) with cross-section width (along x before rotation) x depth (along z)."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    length = float(np.linalg.norm(p1 - p0))
    if length < 1e-9:
        raise ValueError(f"bar end points coincide: {p0} and {p1}")
    return box((width, length, depth), (p0 + p1) / 2, align_y(p1 - p0))


def cylinder_between(p0, p1, radius: float, sections: int = 16) -> trimesh.Trimesh:
    """Solid cylinder of `radius` whose axis runs from p0 (3,) to p1 (3,)."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    if np.linalg.norm(p1 - p0) < 1e-9:
        raise ValueError(f"cylinder end points coincide: {p0} and {p1}")
    if radius <= 0:
        raise ValueError(f"cylinder radius must be positive, got {radius}")
    return _outward(trimesh.creation.cylinder(radius=float(radius), segment=np.stack([p0, p1]), sections=sections))


def frustum_between(p0, p1, r0: float, r1: float, sections: int = 16) -> trimesh.Trimesh:
    """Truncated cone from p0 (3,) with radius r0 to p1 (3,) with radius r1 (either radius may be 0: a cone)."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    axis = p1 - p0
    length = np.linalg.norm(axis)
    if length < 1e-9:
        raise ValueError(f"frustum end points coincide: {p0} and {p1}")
    if r0 < 0 or r1 < 0 or r0 + r1 <= 0:
        raise ValueError(f"frustum radii must be >= 0 and not both 0, got {r0}, {r1}")
    u, w = perpendicular_basis(axis / length)
    t = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    circle = np.cos(t)[:, None] * u + np.sin(t)[:, None] * w
    rings, start, end = [], None, None
    if r0 > 0:
        rings.append(p0 + r0 * circle)
    else:
        start = p0
    if r1 > 0:
        rings.append(p1 + r1 * circle)
    else:
        end = p1
    if len(rings) == 1:
        return _outward(_fan_cone(rings[0], start if start is not None else end))
    return loft(np.stack(rings))


def _fan_cone(ring: np.ndarray, tip: np.ndarray) -> trimesh.Trimesh:
    """Cone from a planar ring (K, 3) to a tip point (3,), base capped."""
    k = len(ring)
    verts = np.vstack([ring, tip[None]])
    side = [[i, (i + 1) % k, k] for i in range(k)]
    cap = _cap_faces(ring, 0, reverse=True)
    return trimesh.Trimesh(verts, np.array(side + cap), process=False)


def perpendicular_basis(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,), (3,) orthogonal to the unit `direction` (3,) and to each other."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(direction[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(direction, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(direction, u)


def sphere(center, radius: float, subdivisions: int = 1) -> trimesh.Trimesh:
    """Icosphere of `radius` at center (3,); subdivisions 1 = 80 faces, 2 = 320 faces."""
    if radius <= 0:
        raise ValueError(f"sphere radius must be positive, got {radius}")
    return place(trimesh.creation.icosphere(subdivisions=subdivisions, radius=float(radius)), None, center)


def ellipsoid(center, radii, subdivisions: int = 2) -> trimesh.Trimesh:
    """Axis-aligned ellipsoid with semi-axes radii (3,) at center (3,)."""
    radii = np.asarray(radii, dtype=float)
    if radii.shape != (3,) or np.any(radii <= 0):
        raise ValueError(f"ellipsoid radii must be three positive numbers, got {radii!r}")
    unit = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    return place(unit, np.diag(radii), center)


def capsule_between(p0, p1, radius: float, count: int = 10) -> trimesh.Trimesh:
    """Capsule (cylinder with hemispherical ends) of `radius` from p0 (3,) to p1 (3,)."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    axis = p1 - p0
    length = np.linalg.norm(axis)
    if length < 1e-9:
        raise ValueError(f"capsule end points coincide: {p0} and {p1}")
    caps = trimesh.creation.capsule(height=float(length), radius=float(radius), count=[count, count])
    # trimesh builds it along +z centred at the origin: rotate +z onto the axis, move to the midpoint.
    d = axis / length
    z = np.array([0.0, 0.0, 1.0])
    if np.allclose(d, z):
        rot = np.eye(3)
    elif np.allclose(d, -z):
        rot = rotation("x", np.pi)
    else:
        rot = rotation(np.cross(z, d), float(np.arccos(np.clip(d @ z, -1.0, 1.0))))
    return place(caps, rot, (p0 + p1) / 2)


def polygon_area(points: np.ndarray) -> float:
    """Signed shoelace area of a 2D polygon points (N, 2); positive when counter-clockwise."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def triangulate_polygon(points) -> np.ndarray:
    """Ear-clipping triangulation of a simple polygon points (N, 2) -> triangles (N-2, 3) of indices.

    Triangles are counter-clockwise in the (x, y) plane whatever the input orientation.
    O(N^3) in the worst case, which is fine for the few dozen vertices of a profile.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise ValueError(f"polygon must be (N>=3, 2), got shape {pts.shape}")
    if _self_intersects(pts):
        raise ValueError("polygon is not simple (edges cross); profiles must not self-intersect")
    area = polygon_area(pts)
    if abs(area) < _EPS:
        raise ValueError("polygon has zero area")
    order = list(range(len(pts))) if area > 0 else list(range(len(pts)))[::-1]
    scale = max(float(np.ptp(pts[:, 0])), float(np.ptp(pts[:, 1])))
    tol = 1e-12 * scale * scale
    triangles: list[tuple[int, int, int]] = []
    while len(order) > 3:
        m = len(order)
        for i in range(m):
            a, b, c = order[i - 1], order[i], order[(i + 1) % m]
            if _cross(pts[a], pts[b], pts[c]) <= tol:
                continue
            others = [j for j in order if j not in (a, b, c)]
            if any(_in_triangle(pts[j], pts[a], pts[b], pts[c]) for j in others):
                continue
            triangles.append((a, b, c))
            order.pop(i)
            break
        else:
            raise ValueError("polygon is not simple (no ear found); profiles must not self-intersect")
    triangles.append((order[0], order[1], order[2]))
    return np.array(triangles, dtype=np.int64)


def _self_intersects(pts: np.ndarray) -> bool:
    """Whether two non-adjacent edges of the closed polygon pts (N, 2) properly cross (O(N^2))."""
    n = len(pts)
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue  # adjacent through the closing edge
            c, d = pts[j], pts[(j + 1) % n]
            d1, d2 = _cross(a, b, c), _cross(a, b, d)
            d3, d4 = _cross(c, d, a), _cross(c, d, b)
            if d1 * d2 < 0 and d3 * d4 < 0:
                return True
    return False


def _cross(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """z of (b - a) x (c - b) for 2D points (2,): > 0 when a, b, c turn left."""
    return float((b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]))


def _in_triangle(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> bool:
    """Whether 2D point p (2,) lies inside or on the counter-clockwise triangle a, b, c."""
    return _cross(a, b, p) >= 0 and _cross(b, c, p) >= 0 and _cross(c, a, p) >= 0


def _plane_coords(ring: np.ndarray) -> np.ndarray:
    """Project a near-planar 3D ring (K, 3) onto its best-fit plane -> (K, 2)."""
    centred = ring - ring.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return centred @ vt[:2].T


def _cap_faces(ring: np.ndarray, offset: int, reverse: bool) -> list[list[int]]:
    """Triangles (as index lists) closing a planar ring (K, 3) stored at vertex `offset`."""
    flat = _plane_coords(ring)
    tris = triangulate_polygon(flat)
    if polygon_area(flat) < 0:
        # Make the triangles run the same way round as the ring, so they match the side quads.
        tris = tris[:, ::-1]
    tris = tris + offset
    return [list(t[::-1]) if reverse else list(t) for t in tris]


def loft(rings, start_tip=None, end_tip=None, closed: bool = False) -> trimesh.Trimesh:
    """Closed surface through R rings of K points each: rings (R, K, 3).

    Consecutive rings are joined by quads; the first and last rings are closed by flat caps
    (ear-clipped in their best-fit planes) or, when start_tip / end_tip (3,) is given, by a fan
    to that point. Rings must be near-planar where capped and have the same vertex order.
    closed=True joins the last ring back to the first instead (a ring-shaped solid such as a
    lamp shade with wall thickness: outer and inner profiles in one loop); no caps then.
    """
    rings = np.asarray(rings, dtype=float)
    if rings.ndim != 3 or rings.shape[2] != 3 or rings.shape[1] < 3 or rings.shape[0] < 1:
        raise ValueError(f"rings must be (R>=1, K>=3, 3), got shape {rings.shape}")
    if rings.shape[0] == 1 and (start_tip is None or end_tip is None):
        raise ValueError("a single ring needs both tips")
    r, k, _ = rings.shape
    verts = [rings.reshape(-1, 3)]
    faces: list[list[int]] = []
    for i in range(r if closed else r - 1):
        for j in range(k):
            a, b = i * k + j, i * k + (j + 1) % k
            c, d = ((i + 1) % r) * k + j, ((i + 1) % r) * k + (j + 1) % k
            faces += [[a, b, d], [a, d, c]]
    if closed:
        if r < 3 or start_tip is not None or end_tip is not None:
            raise ValueError("a closed loft needs >= 3 rings and no tips")
        return _outward(trimesh.Trimesh(rings.reshape(-1, 3), np.array(faces), process=False))
    n = r * k
    if start_tip is None:
        faces += _cap_faces(rings[0], 0, reverse=True)
    else:
        verts.append(np.asarray(start_tip, dtype=float)[None])
        faces += [[(j + 1) % k, j, n] for j in range(k)]
        n += 1
    last = (r - 1) * k
    if end_tip is None:
        faces += _cap_faces(rings[-1], last, reverse=False)
    else:
        verts.append(np.asarray(end_tip, dtype=float)[None])
        faces += [[last + j, last + (j + 1) % k, n] for j in range(k)]
    mesh = trimesh.Trimesh(np.vstack(verts), np.array(faces), process=False)
    return _outward(mesh)


_AXES = {"x": 0, "y": 1, "z": 2}


def extrude_profile(profile, depth: float, plane: str = "zy", center=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """Prism from a simple 2D polygon profile (N, 2), extruded by `depth` symmetrically about center (3,).

    plane names the 3D axes of the profile's two coordinates, e.g. 'zy' = a side profile
    (length along z, height along y) extruded along x.
    """
    prof = np.asarray(profile, dtype=float)
    if prof.ndim != 2 or prof.shape[1] != 2:
        raise ValueError(f"profile must be (N, 2), got shape {prof.shape}")
    if len(plane) != 2 or set(plane) - set(_AXES) or plane[0] == plane[1]:
        raise ValueError(f"plane must be two distinct letters of 'xyz', got {plane!r}")
    if depth <= 0:
        raise ValueError(f"extrusion depth must be positive, got {depth}")
    if polygon_area(prof) < 0:
        prof = prof[::-1]
    a, b = _AXES[plane[0]], _AXES[plane[1]]
    e = 3 - a - b
    n = len(prof)
    tris = triangulate_polygon(prof)
    verts = np.zeros((2 * n, 3))
    verts[:, a] = np.tile(prof[:, 0], 2)
    verts[:, b] = np.tile(prof[:, 1], 2)
    verts[:n, e] = -depth / 2.0
    verts[n:, e] = depth / 2.0
    faces = [t[::-1] for t in tris] + [t + n for t in tris]
    for j in range(n):
        i0, i1 = j, (j + 1) % n
        faces += [np.array([i0, i1, i1 + n]), np.array([i0, i1 + n, i0 + n])]
    mesh = trimesh.Trimesh(verts + np.asarray(center, dtype=float), np.array(faces), process=False)
    return _outward(mesh)


def rounded_rectangle(width: float, height: float, radius: float, corner_points: int = 4) -> np.ndarray:
    """Counter-clockwise outline (4 * corner_points, 2) of a width x height rectangle centred at 0 with rounded corners."""
    radius = float(min(radius, 0.499 * width, 0.499 * height))
    if radius <= 0:
        raise ValueError(f"corner radius must be positive, got {radius}")
    centres = [(width / 2 - radius, height / 2 - radius), (-width / 2 + radius, height / 2 - radius),
               (-width / 2 + radius, -height / 2 + radius), (width / 2 - radius, -height / 2 + radius)]
    out = []
    for q, (cx, cy) in enumerate(centres):
        t = np.linspace(q * np.pi / 2, (q + 1) * np.pi / 2, corner_points)
        out.append(np.stack([cx + radius * np.cos(t), cy + radius * np.sin(t)], axis=1))
    return np.vstack(out)


def ellipse(a: float, b: float, count: int = 16) -> np.ndarray:
    """Counter-clockwise ellipse outline (count, 2) with semi-axes a (first coordinate) and b."""
    t = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    return np.stack([a * np.cos(t), b * np.sin(t)], axis=1)
