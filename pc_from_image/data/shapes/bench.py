"""Benches: solid or slatted seats on legs, end panels or a tube frame; with or without a back and arms."""

from __future__ import annotations

import numpy as np

from .assembly import Assembly
from .params import Params
from .primitives import box, cylinder_between, extrude_profile, place, rotation

VARIANTS = {
    "back": (False, True),
    "seat": ("solid", "slats"),
    "support": ("four_legs", "panel_ends", "frame"),
}


def build(p: Params) -> Assembly:
    back = p.choice("back", VARIANTS["back"])
    seat = p.choice("seat", VARIANTS["seat"])
    support = p.choice("support", VARIANTS["support"])
    length = p.uniform("length", 1.0, 2.0)
    depth = p.uniform("depth", 0.30, 0.50)
    h = p.uniform("seat_height", 0.38, 0.50)
    t = p.uniform("seat_thickness", 0.03, 0.07)
    a = Assembly()
    if seat == "solid":
        a.add("seat", box((length, t, depth), (0, h - t / 2, 0)))
    else:
        n = p.integer("slats", 3, 6)
        gap = p.uniform("slat_gap", 0.01, 0.03)
        sw = (depth - (n - 1) * gap) / n
        for z in np.linspace(-depth / 2 + sw / 2, depth / 2 - sw / 2, n):
            a.add("seat", box((length, t, sw), (0, h - t / 2, z)))
    under = h - t
    inset = p.uniform("end_inset", 0.03, 0.2)
    ends = (-(length / 2 - inset), length / 2 - inset)
    if support == "four_legs":
        lt = p.uniform("leg_thickness", 0.04, 0.08)
        xs = list(ends) + ([0.0] if length > 1.6 else [])
        legs = [box((lt, under, lt), (x, under / 2, sz * (depth / 2 - lt / 2 - 0.01)))
                for x in xs for sz in (-1, 1)]
        a.add("legs", *legs)
    elif support == "panel_ends":
        pt = p.uniform("panel_thickness", 0.03, 0.07)
        notch = p.uniform("notch_height", 0.0, 0.6) * under
        hz = depth / 2 - 0.01
        k = 7
        zs = np.linspace(-hz * 0.7, hz * 0.7, k)
        arch = np.stack([zs, notch * np.sqrt(np.clip(1 - (zs / (hz * 0.7)) ** 2, 0, 1)) + 1e-3], axis=1)
        profile = np.vstack([[[-hz, 0.0]], arch, [[hz, 0.0], [hz, under], [-hz, under]]])
        a.add("legs", *[extrude_profile(profile, pt, "zy", (x, 0, 0)) for x in ends])
    else:
        r = p.uniform("tube_radius", 0.012, 0.025)
        parts = []
        for x in ends:
            fz, bz = depth / 2 - 0.02, -depth / 2 + 0.02
            parts += [cylinder_between((x, r, fz + 0.04), (x, r, bz - 0.04), r, 10),
                      cylinder_between((x, r, fz + 0.04), (x, under, fz), r, 10),
                      cylinder_between((x, r, bz - 0.04), (x, under, bz), r, 10)]
        parts.append(cylinder_between((ends[0], under - r, 0), (ends[1], under - r, 0), r, 10))
        a.add("legs", *parts)
    if back:
        bh = p.uniform("back_height", 0.25, 0.45)
        tilt = p.uniform("back_tilt", 0.05, 0.3)
        style = p.choice("back_style", ("panel", "rails"))
        rot = rotation("x", -tilt)
        origin = np.array([0.0, h, -depth / 2 + 0.02])
        parts = [box((0.04, bh, 0.04), (x, bh / 2, 0)) for x in ends]
        if style == "panel":
            parts.append(box((length, bh * 0.6, 0.03), (0, bh * 0.65, 0)))
        else:
            n = p.integer("back_rails", 2, 4)
            for y in np.linspace(bh * 0.3, bh - 0.03, n):
                parts.append(box((length, 0.05, 0.025), (0, y, 0)))
        a.add("back", *[place(m, rot, origin) for m in parts])
        if p.flag("arms", 0.5):
            ah = p.uniform("arm_height", 0.18, 0.28)
            arms = []
            for x in ends:
                arms += [box((0.05, 0.03, depth), (x, h + ah, 0)),
                         box((0.04, ah, 0.04), (x, h + ah / 2, depth / 2 - 0.03))]
            a.add("arms", *arms)
    return a
