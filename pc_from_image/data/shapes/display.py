"""Displays: flat or curved panels with a bezel and screen, on a pedestal, a desk arm or a wall mount."""

from __future__ import annotations

import numpy as np

from .assembly import Assembly
from .params import Params
from .primitives import box, cylinder_between, loft, sphere

VARIANTS = {
    "stand": ("pedestal", "arm", "wall"),
    "curved": (False, True),
    "aspect": ("16:9", "16:10", "4:3", "21:9"),
}

_RATIOS = {"16:9": 16 / 9, "16:10": 1.6, "4:3": 4 / 3, "21:9": 21 / 9}


def _slab(width: float, height: float, thick: float, bend: float, centre, z_shift: float = 0.0, segs: int = 12):
    """Box width x height x thick centred at centre (3,), bent about +y by `bend` radians total.

    The panel is swept along a circular arc (concave towards +z) with its thickness along the
    arc normal; bend == 0 gives a flat box. z_shift moves it along the local normal.
    """
    cx, cy, cz = centre
    if bend < 1e-3:
        return box((width, height, thick), (cx, cy, cz + z_shift))
    radius = width / bend
    rings = []
    for s in np.linspace(-width / 2, width / 2, segs + 1):
        th = s / radius
        mid = np.array([cx + radius * np.sin(th), cy, cz + radius * (1 - np.cos(th))])
        normal = np.array([-np.sin(th), 0.0, np.cos(th)])
        up = np.array([0.0, 1.0, 0.0])
        c = mid + normal * z_shift
        rings.append([c - up * height / 2 - normal * thick / 2, c - up * height / 2 + normal * thick / 2,
                      c + up * height / 2 + normal * thick / 2, c + up * height / 2 - normal * thick / 2])
    return loft(np.array(rings))


def build(p: Params) -> Assembly:
    stand = p.choice("stand", VARIANTS["stand"])
    curved = p.choice("curved", VARIANTS["curved"])
    aspect = p.choice("aspect", VARIANTS["aspect"])
    pw = p.uniform("panel_width", 0.45, 0.9)
    ph = pw / _RATIOS[aspect]
    pt = p.uniform("panel_thickness", 0.012, 0.05)
    bezel = p.uniform("bezel", 0.004, 0.04)
    bend = p.uniform("bend_angle", 0.35, 0.7) if curved else 0.0
    a = Assembly()
    if stand == "pedestal":
        lift = p.uniform("stand_height", 0.08, 0.2)
    elif stand == "arm":
        lift = p.uniform("stand_height", 0.15, 0.35)
    else:
        lift = p.uniform("mount_height", 0.0, 0.1)
    cy = lift + ph / 2
    a.add("panel", _slab(pw, ph, pt, bend, (0, cy, 0)))
    a.add("screen", _slab(pw - 2 * bezel, ph - 2 * bezel, 0.003, bend, (0, cy, 0), pt / 2 + 0.001))
    back_z = -pt / 2
    if p.flag("back_housing", 0.5):
        hd = p.uniform("housing_depth", 0.02, 0.08)
        hw, hh = pw * 0.55, ph * 0.6
        ring0 = [(-hw / 2, cy - hh / 2), (hw / 2, cy - hh / 2), (hw / 2, cy + hh / 2), (-hw / 2, cy + hh / 2)]
        ring1 = [(x * 0.6, cy + (y - cy) * 0.6) for x, y in ring0]
        a.add("housing", loft(np.array([[(x, y, back_z + 0.005) for x, y in ring0],
                                        [(x, y, back_z - hd) for x, y in ring1]])))
        back_z -= hd
    if stand == "pedestal":
        foot = p.choice("foot", ("rectangle", "disk", "v"))
        neck_z = back_z - 0.02
        a.add("stand", box((0.05, cy - 0.01, 0.025), (0, (cy - 0.01) / 2, neck_z)))
        if foot == "rectangle":
            a.add("stand", box((pw * 0.4, 0.015, 0.2), (0, 0.0075, neck_z + 0.04)))
        elif foot == "disk":
            a.add("stand", cylinder_between((0, 0, neck_z + 0.04), (0, 0.015, neck_z + 0.04), 0.12, 24))
        else:
            for sx in (-1, 1):
                a.add("stand", cylinder_between((0, 0.01, neck_z), (sx * pw * 0.25, 0.01, neck_z + 0.18), 0.012, 8))
    elif stand == "arm":
        pole_z = back_z - p.uniform("arm_reach", 0.15, 0.3)
        pole_top = cy + p.uniform("pole_extra", -0.05, 0.1)
        a.add("stand", box((0.12, 0.03, 0.12), (0, 0.015, pole_z)),
              cylinder_between((0, 0, pole_z), (0, pole_top, pole_z), 0.018, 12),
              sphere((0, pole_top, pole_z), 0.025, 1),
              cylinder_between((0, pole_top, pole_z), (0, cy, back_z - 0.02), 0.014, 10),
              box((0.1, 0.1, 0.02), (0, cy, back_z - 0.01)))
    else:
        a.add("stand", box((pw * 0.5, ph * 0.5, 0.01), (0, cy, back_z - 0.06)),
              *[box((0.02, 0.02, 0.06), (sx * pw * 0.15, cy + sy * ph * 0.15, back_z - 0.03))
                for sx in (-1, 1) for sy in (-1, 1)])
    return a
