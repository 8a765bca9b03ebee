"""Telephones: smartphone slabs, candy-bar keypad phones, open flip phones and desk phones with a handset."""

from __future__ import annotations

import numpy as np

from .assembly import Assembly
from .params import Params
from .primitives import box, capsule_between, cylinder_between, extrude_profile, place, rotation, rounded_rectangle

VARIANTS = {
    "type": ("smartphone", "bar", "flip", "desk"),
}


def _slab(w: float, h: float, t: float, r: float, centre=(0.0, 0.0, 0.0)):
    """Rounded-corner slab, w (x) by h (y) by t (z)."""
    return extrude_profile(rounded_rectangle(w, h, r, 4), t, "xy", centre)


def _keypad(a: Assembly, w: float, y_lo: float, y_hi: float, z: float, rows: int = 4) -> None:
    kw, kh = w * 0.22, (y_hi - y_lo) / rows * 0.65
    for r in range(rows):
        for c in range(3):
            x = (c - 1) * w * 0.28
            y = y_lo + (r + 0.5) * (y_hi - y_lo) / rows
            a.add("keypad", box((kw, kh, 0.002), (x, y, z + 0.0005)))


def build(p: Params) -> Assembly:
    kind = p.choice("type", VARIANTS["type"])
    a = Assembly()
    if kind == "smartphone":
        w = p.uniform("width", 0.065, 0.08)
        h = w * p.uniform("aspect", 1.9, 2.3)
        t = p.uniform("thickness", 0.007, 0.011)
        r = p.uniform("corner_radius", 0.004, 0.012)
        bezel = p.uniform("bezel", 0.001, 0.006)
        a.add("body", _slab(w, h, t, r))
        a.add("screen", _slab(w - 2 * bezel, h - 2 * bezel, 0.001, max(r - bezel, 0.001), (0, 0, t / 2)))
        lenses = p.integer("camera_lenses", 1, 3)
        layout = p.choice("camera_layout", ("corner", "centre"))
        cx = -w / 2 + 0.015 if layout == "corner" else 0.0
        bump_h = 0.012 * lenses + 0.006
        a.add("camera", _slab(0.022, bump_h, 0.002, 0.004, (cx, h / 2 - 0.01 - bump_h / 2, -t / 2 - 0.0005)))
        for i in range(lenses):
            y = h / 2 - 0.016 - i * 0.012
            a.add("camera", cylinder_between((cx, y, -t / 2 - 0.001), (cx, y, -t / 2 - 0.003), 0.0045, 12))
        a.add("buttons", box((0.002, 0.02, 0.003), (w / 2, h * 0.2, 0)), box((0.002, 0.03, 0.003), (-w / 2, h * 0.22, 0)))
    elif kind == "bar":
        w = p.uniform("width", 0.044, 0.056)
        h = p.uniform("height", 0.1, 0.13)
        t = p.uniform("thickness", 0.012, 0.02)
        a.add("body", _slab(w, h, t, w * 0.2))
        sh = h * p.uniform("screen_share", 0.3, 0.4)
        a.add("screen", box((w * 0.8, sh, 0.001), (0, h / 2 - 0.012 - sh / 2, t / 2)))
        _keypad(a, w, -h / 2 + 0.008, h / 2 - 0.02 - sh - 0.012, t / 2)
        if p.flag("antenna", 0.4):
            a.add("antenna", cylinder_between((w * 0.3, h / 2 - 0.005, 0), (w * 0.3, h / 2 + 0.02, 0), 0.004, 10))
    elif kind == "flip":
        w = p.uniform("width", 0.045, 0.055)
        hh = p.uniform("half_height", 0.08, 0.1)
        t = p.uniform("half_thickness", 0.008, 0.012)
        opening = p.uniform("open_angle", 2.5, 3.0)
        # Built with the hinge at the origin: lower half below it, upper half folded open above it.
        a.add("body", _slab(w, hh, t, 0.008, (0, -hh / 2, 0)))
        _keypad(a, w, -hh + 0.01, -0.015, t / 2)
        a.add("hinge", cylinder_between((-w / 2, 0, 0), (w / 2, 0, 0), t * 0.6, 12))
        rot = rotation("x", -(np.pi - opening))  # lid leans back, screen towards +z
        upper = [_slab(w, hh, t, 0.008, (0, hh / 2, 0))]
        a.add("lid", *[place(m, rot) for m in upper])
        a.add("screen", place(box((w * 0.8, hh * 0.6, 0.001), (0, hh * 0.55, t / 2)), rot))
    else:
        w = p.uniform("width", 0.18, 0.25)
        d = p.uniform("depth", 0.16, 0.22)
        fh = p.uniform("front_height", 0.025, 0.045)
        bh = p.uniform("back_height", 0.06, 0.1)
        a.add("body", extrude_profile([(d / 2, 0), (d / 2, fh), (-d / 2, bh), (-d / 2, 0)], w, "zy"))
        slope = np.arctan2(bh - fh, d)

        def top_y(z: float) -> float:
            return fh + (bh - fh) * (d / 2 - z) / d

        tilt = rotation("x", -(np.pi / 2 - slope))  # keypad normal: +z -> the sloped top's normal
        pad_w = w * 0.35
        keys = Assembly()
        _keypad(keys, pad_w, -0.04, 0.04, 0.0)
        kmesh, _, _ = keys.build()
        pad_x = p.choice("keypad_side", (-1, 1)) * w * 0.2
        a.add("keypad", place(kmesh, tilt, (pad_x, (fh + bh) / 2 + 0.001, 0.0)))
        handset_r = p.uniform("handset_radius", 0.012, 0.02)
        hl = p.uniform("handset_length", 0.17, 0.22)
        hz = -d / 2 + 0.045
        hy = bh + handset_r + 0.01
        along_x = p.flag("handset_across", 0.7)
        if along_x:
            ends = [np.array([-hl / 2, hy, hz]), np.array([hl / 2, hy, hz])]
        else:
            hx = -pad_x
            z0, z1 = -d / 2 + 0.02, min(-d / 2 + hl, d / 2)
            ends = [np.array([hx, top_y(z0) + handset_r + 0.01, z0]), np.array([hx, top_y(z1) + handset_r + 0.01, z1])]
        a.add("handset", capsule_between(ends[0], ends[1], handset_r, 8))
        for e in ends:
            a.add("handset", cylinder_between(e - np.array([0, handset_r, 0]), e + np.array([0, handset_r * 0.5, 0]),
                                              handset_r * 1.9, 14))
        for e in (ends if along_x else ends[:1]):
            base_y = top_y(e[2]) - 0.01
            a.add("cradle", box((0.03, e[1] - base_y, 0.03), (e[0] * 0.8, (e[1] + base_y) / 2, e[2])))
    return a
