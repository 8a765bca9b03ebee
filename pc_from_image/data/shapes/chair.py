"""Chairs: four legs / sled / pedestal / swivel star base; solid, slatted or spindle backs; optional arms."""

from __future__ import annotations

import numpy as np

from .assembly import Assembly
from .params import Params
from .primitives import box, box_between, cylinder_between, extrude_profile, frustum_between, place, rotation, sphere

VARIANTS = {
    "base": ("four_legs", "sled", "pedestal", "swivel"),
    "back": ("solid", "slatted", "spindles"),
    "arms": (False, True),
}


def build(p: Params) -> Assembly:
    base = p.choice("base", VARIANTS["base"])
    back = p.choice("back", VARIANTS["back"])
    arms = p.choice("arms", VARIANTS["arms"])
    w = p.uniform("seat_width", 0.40, 0.60)
    d = p.uniform("seat_depth", 0.38, 0.55)
    h = p.uniform("seat_height", 0.40, 0.52)
    t = p.uniform("seat_thickness", 0.03, 0.09)
    a = Assembly()
    a.add("seat", box((w, t, d), (0.0, h - t / 2, 0.0)))
    _base(a, p, base, w, d, h - t)
    _back(a, p, back, w, d, h)
    if arms:
        _arms(a, p, w, d, h)
    return a


def _base(a: Assembly, p: Params, base: str, w: float, d: float, top: float) -> None:
    """Support from the floor (y=0) up to the seat underside at y=top."""
    if base == "four_legs":
        shape = p.choice("leg_shape", ("square", "round", "tapered"))
        lt = p.uniform("leg_thickness", 0.025, 0.05)
        splay = p.uniform("leg_splay", 0.0, 0.06)
        inset = lt / 2 + 0.01
        legs = []
        for sx in (-1, 1):
            for sz in (-1, 1):
                top_pt = np.array([sx * (w / 2 - inset), top, sz * (d / 2 - inset)])
                foot = top_pt + np.array([sx * splay, -top, sz * splay])
                if shape == "square":
                    legs.append(box_between(foot, top_pt, lt, lt))
                elif shape == "round":
                    legs.append(cylinder_between(foot, top_pt, lt / 2, 12))
                else:
                    legs.append(frustum_between(foot, top_pt, lt * 0.25, lt * 0.6, 12))
        if p.flag("stretchers", 0.4):
            y = 0.3 * top
            for sx in (-1, 1):
                x = sx * (w / 2 - inset + splay * 0.7)
                legs.append(cylinder_between((x, y, -(d / 2 - inset + splay * 0.7)),
                                             (x, y, d / 2 - inset + splay * 0.7), lt * 0.3, 8))
        a.add("base", *legs)
    elif base == "sled":
        r = p.uniform("tube_radius", 0.008, 0.016)
        parts = []
        for sx in (-1, 1):
            x = sx * (w / 2 - 0.02)
            front, rear = np.array([x, r, d / 2]), np.array([x, r, -d / 2 - 0.02])
            parts.append(cylinder_between(front, rear, r, 10))
            parts.append(cylinder_between(front, (x, top, d / 2 - 0.04), r, 10))
            parts.append(cylinder_between(rear, (x, top, -d / 2 + 0.04), r, 10))
            parts.append(cylinder_between((x, top, d / 2 - 0.04), (x, top, -d / 2 + 0.04), r, 10))
        a.add("base", *parts)
    elif base == "pedestal":
        cr = p.uniform("column_radius", 0.025, 0.05)
        fr = p.uniform("foot_radius", 0.18, 0.28)
        fh = p.uniform("foot_height", 0.015, 0.05)
        a.add("base",
              cylinder_between((0, 0, 0), (0, fh, 0), fr, 24),
              frustum_between((0, fh, 0), (0, fh + 0.06, 0), fr * 0.6, cr, 16),
              cylinder_between((0, fh, 0), (0, top, 0), cr, 16),
              cylinder_between((0, top - 0.02, 0), (0, top, 0), min(w, d) * 0.3, 16))
    else:
        n_legs = p.integer("star_legs", 4, 5)
        reach = p.uniform("star_radius", 0.24, 0.34)
        caster = 0.025
        hub_y = 2 * caster + 0.04
        parts = [cylinder_between((0, hub_y - 0.03, 0), (0, hub_y + 0.03, 0), 0.04, 16),
                 cylinder_between((0, hub_y, 0), (0, top - 0.05, 0), 0.028, 16),
                 box((w * 0.5, 0.05, d * 0.5), (0, top - 0.025, 0))]
        for k in range(n_legs):
            ang = 2 * np.pi * k / n_legs
            tip = np.array([reach * np.sin(ang), 2 * caster + 0.005, reach * np.cos(ang)])
            parts.append(cylinder_between((0, hub_y, 0), tip, 0.016, 8))
            parts.append(sphere(tip - np.array([0, caster, 0]), caster, 1))
        a.add("base", *parts)


def _back(a: Assembly, p: Params, back: str, w: float, d: float, h: float) -> None:
    """Backrest built upright from y=0 in a local frame, then tilted back about the seat's rear edge."""
    bh = p.uniform("back_height", 0.30, 0.60)
    bt = p.uniform("back_thickness", 0.02, 0.06)
    tilt = p.uniform("back_tilt", 0.0, 0.3)
    rot = rotation("x", -tilt)
    origin = np.array([0.0, h, -d / 2 + bt / 2])
    parts = []
    if back == "solid":
        arch = p.uniform("back_arch", 0.0, 0.12)
        k = 9
        xs = np.linspace(w / 2, -w / 2, k)
        top = bh + arch * (1 - (2 * xs / w) ** 2)
        profile = np.vstack([[[-w / 2, -0.02], [w / 2, -0.02]], np.stack([xs, top], axis=1)])
        parts.append(extrude_profile(profile, bt, "xy"))
    else:
        post = max(bt, 0.025)
        for sx in (-1, 1):
            parts.append(box((post, bh + 0.02, post), (sx * (w / 2 - post / 2), bh / 2 - 0.01, 0)))
        if back == "slatted":
            n = p.integer("slats", 2, 5)
            sh = p.uniform("slat_height", 0.03, 0.08)
            for y in np.linspace(bh - sh / 2, bh * 0.35, n):
                parts.append(box((w - 2 * post + 0.01, sh, bt * 0.6), (0, y, 0)))
        else:
            n = p.integer("spindles", 3, 7)
            rail = 0.05
            parts.append(box((w, rail, post), (0, bh - rail / 2, 0)))
            for x in np.linspace(-(w / 2 - post), w / 2 - post, n + 2)[1:-1]:
                parts.append(cylinder_between((x, 0, 0), (x, bh - rail / 2, 0), 0.008, 8))
    a.add("back", *[place(m, rot, origin) for m in parts])


def _arms(a: Assembly, p: Params, w: float, d: float, h: float) -> None:
    ah = p.uniform("arm_height", 0.17, 0.28)
    aw = p.uniform("arm_width", 0.035, 0.07)
    solid = p.flag("arm_panels", 0.3)
    parts = []
    for sx in (-1, 1):
        x = sx * (w / 2 + aw / 2 - 0.01)
        parts.append(box((aw, 0.03, d * 0.9), (x, h + ah, -d * 0.03)))
        if solid:
            parts.append(box((aw * 0.6, ah, d * 0.8), (x, h + ah / 2 - 0.01, -d * 0.05)))
        else:
            parts.append(cylinder_between((x, h - 0.02, d / 2 - 0.06), (x, h + ah, d / 2 - 0.06), 0.012, 8))
    a.add("arms", *parts)
