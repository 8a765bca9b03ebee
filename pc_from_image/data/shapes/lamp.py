"""Lamps: desk, floor (or torchiere) and articulated arm lamps; cone, drum or dome shades; disk, square or tripod bases."""

from __future__ import annotations

import numpy as np

from .assembly import Assembly
from .params import Params
from .primitives import box, cylinder_between, loft, perpendicular_basis, sphere

VARIANTS = {
    "type": ("desk", "floor", "arm"),
    "shade": ("cone", "drum", "dome"),
    "base": ("disk", "square", "tripod"),
}


def shade_shell(apex, axis, r_top: float, r_bottom: float, height: float, kind: str, wall: float = 0.006,
                sections: int = 20):
    """Open lamp shade with wall thickness, from `apex` (3,) (narrow end) along unit `axis` (3,) for `height`.

    cone/drum: straight wall from r_top to r_bottom; dome: quarter-circle-ish profile.
    """
    axis = np.asarray(axis, dtype=float)
    axis /= np.linalg.norm(axis)
    u, w = perpendicular_basis(axis)
    t = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    circle = np.cos(t)[:, None] * u + np.sin(t)[:, None] * w
    if kind == "dome":
        s = np.linspace(0.15, 1.0, 5)
        radii = r_bottom * np.sin(s * np.pi / 2)
        depth = height * (1 - np.cos(s * np.pi / 2))
    else:
        s = np.array([0.0, 1.0])
        radii = r_top + (r_bottom - r_top) * s
        depth = height * s
    apex = np.asarray(apex, dtype=float)
    outer = [apex + d * axis + r * circle for r, d in zip(radii, depth)]
    inner = [apex + d * axis + max(r - wall, wall) * circle for r, d in zip(radii, depth)][::-1]
    return loft(np.array(outer + inner), closed=True)


def build(p: Params) -> Assembly:
    kind = p.choice("type", VARIANTS["type"])
    shade = p.choice("shade", VARIANTS["shade"])
    base = p.choice("base", VARIANTS["base"])
    a = Assembly()
    big = kind == "floor"
    br = p.uniform("base_radius", 0.14, 0.22) if big else p.uniform("base_radius", 0.07, 0.12)
    bt = p.uniform("base_thickness", 0.015, 0.04)
    if base == "disk":
        a.add("base", cylinder_between((0, 0, 0), (0, bt, 0), br, 24))
        top_of_base = bt
    elif base == "square":
        a.add("base", box((1.6 * br, bt, 1.6 * br), (0, bt / 2, 0)))
        top_of_base = bt
    else:
        spread = br * 1.6
        hub = p.uniform("tripod_hub_height", 0.15, 0.35) if big else p.uniform("tripod_hub_height", 0.05, 0.1)
        for k in range(3):
            ang = 2 * np.pi * k / 3
            a.add("base", cylinder_between((0, hub, 0), (spread * np.sin(ang), 0.0, spread * np.cos(ang)), 0.008, 8))
        top_of_base = hub
    if kind == "arm":
        _arm(a, p, shade, top_of_base)
        return a
    sr = p.uniform("stem_radius", 0.008, 0.018)
    height = p.uniform("stem_height", 1.2, 1.7) if big else p.uniform("stem_height", 0.25, 0.5)
    top = top_of_base + height
    a.add("stem", cylinder_between((0, top_of_base - 0.005, 0), (0, top, 0), sr, 12))
    r_bottom = p.uniform("shade_radius", 0.15, 0.25) if big else p.uniform("shade_radius", 0.08, 0.16)
    sh = r_bottom * p.uniform("shade_height_ratio", 0.8, 1.5) if shade != "dome" else r_bottom * 0.9
    r_top = r_bottom * (p.uniform("shade_top_ratio", 0.45, 0.75) if shade == "cone" else 1.0)
    torchiere = big and shade == "dome" and p.flag("torchiere", 0.5)
    if torchiere:
        # Bowl opening upwards on top of the pole.
        a.add("shade", shade_shell((0, top, 0), (0, 1, 0), r_top, r_bottom, sh, shade))
        a.add("bulb", sphere((0, top + sh * 0.5, 0), r_bottom * 0.2, 1))
        return a
    # Shade hung around the stem top: apex (top rim) above the bulb, opening down.
    apex = np.array([0.0, top + sh * 0.6, 0.0])
    a.add("shade", shade_shell(apex, (0, -1, 0), r_top, r_bottom, sh, shade))
    a.add("bulb", sphere((0, top + 0.02, 0), min(r_top, r_bottom) * 0.35, 1))
    if shade != "dome":
        a.add("stem", *[cylinder_between((0, top, 0), apex + 0.95 * r_top * np.array([np.cos(g), 0, np.sin(g)]),
                                         0.003, 6) for g in (0.0, 2 * np.pi / 3, 4 * np.pi / 3)])
    return a


def _arm(a: Assembly, p: Params, shade: str, y0: float) -> None:
    """Two-segment articulated arm leaning forward (+z), head shade pointing down and forward."""
    l1 = p.uniform("lower_arm", 0.25, 0.42)
    l2 = p.uniform("upper_arm", 0.25, 0.42)
    a1 = p.uniform("lower_angle", 0.1, 0.6)  # from vertical, leaning back
    a2 = p.uniform("upper_angle", 0.9, 1.6)  # from vertical, reaching forward
    head_tilt = p.uniform("head_tilt", 0.4, 1.1)
    j0 = np.array([0.0, y0, 0.0])
    j1 = j0 + l1 * np.array([0.0, np.cos(a1), -np.sin(a1)])
    j2 = j1 + l2 * np.array([0.0, np.cos(a2), np.sin(a2)])
    a.add("arm", cylinder_between(j0, j1, 0.01, 10), cylinder_between(j1, j2, 0.009, 10),
          sphere(j0, 0.018, 1), sphere(j1, 0.016, 1), sphere(j2, 0.014, 1))
    r_bottom = p.uniform("shade_radius", 0.06, 0.11)
    r_top = r_bottom * (0.35 if shade == "cone" else (1.0 if shade == "drum" else 0.3))
    sh = r_bottom * (1.3 if shade != "dome" else 0.9)
    axis = np.array([0.0, -np.cos(head_tilt), np.sin(head_tilt)])
    a.add("shade", shade_shell(j2, axis, r_top, r_bottom, sh, shade))
    a.add("bulb", sphere(j2 + axis * sh * 0.45, r_bottom * 0.3, 1))
